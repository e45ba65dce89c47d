//! What the numbers of the section-4 analysis do not say by themselves: the conditions of a
//! model and of a law, legal but extreme, under which the design is unreliable or the loop
//! is at best marginal. Each finding is a sentence that names the cause and its value;
//! `hil design` prints them (`warning` lines, `warnings` in `--json`).
//!
//! | finding | when |
//! |---|---|
//! | a pole on the unit circle | a closed-loop pole p with \|\|p\| − 1\| <= [`UNIT_CIRCLE_TOL`] |
//! | no static gain | \|B(1)\| <= [`ZERO_GAIN_REL`] · Σ\|b_i\| |
//! | a (nearly) common root of A and B | a zero of B within [`COMMON_ROOT_REL`] of a root of A (or ΔA) |
//! | an unstable zero cancelled | a zero of B outside the unit circle that is also a closed-loop pole |
//! | C near the unit circle | ρ(C) > 1 − [`C_NEAR_CIRCLE`] (UHPC, GMV, MV: their predictor divides by C) |
//! | poorly conditioned | max \|coefficient of R, S, T\| / \|r_0\| > [`MAX_COEFF_RATIO`] (refused beyond [`crate::design::MAX_R0_RATIO`]) |
//!
//! The stability verdict itself ([`crate::analysis::Analysis::stable`]) counts a pole within
//! [`crate::analysis::STABILITY_MARGIN`] of the unit circle as not stable.

use crate::model::Carma;
use crate::poly::Poly;
use crate::rst::RstLaw;
use hil_common::scenario::LawKind;
use nalgebra::Complex;

/// A closed-loop pole whose magnitude is this close to 1 is reported as on the unit circle.
pub const UNIT_CIRCLE_TOL: f64 = 1e-6;
/// B(1) counts as zero below this fraction of Σ|b_i|.
pub const ZERO_GAIN_REL: f64 = 1e-9;
/// A zero of B and a root of A (ΔA) this close (relative to max(1, |z|)) are a common root.
pub const COMMON_ROOT_REL: f64 = 1e-4;
/// C's spectral radius beyond 1 − this is near the unit circle.
pub const C_NEAR_CIRCLE: f64 = 1e-3;
/// Largest |coefficient| of R, S or T over |r_0| beyond which the law is poorly conditioned:
/// Δu(k) is a difference of terms this much larger than itself, divided by r_0 (the design
/// refuses a law beyond [`crate::design::MAX_R0_RATIO`]).
pub const MAX_COEFF_RATIO: f64 = 1e10;

fn fmt_z(z: Complex<f64>) -> String {
    if z.im.abs() <= 1e-12 * z.norm().max(1.0) {
        format!("{:.6}", z.re)
    } else {
        format!("{:.6}{:+.6}j", z.re, z.im)
    }
}

/// The findings for `law` designed on `model`, whose closed-loop poles are `poles`.
pub fn findings(model: &Carma, law: &RstLaw, poles: &[Complex<f64>]) -> Vec<String> {
    let mut out = Vec::new();
    let b = model.b.normalized();
    let b_zeros = b.roots();

    // A pole on the unit circle within round-off.
    if let Some(p) = poles
        .iter()
        .filter(|p| (p.norm() - 1.0).abs() <= UNIT_CIRCLE_TOL)
        .max_by(|x, y| x.norm().total_cmp(&y.norm()))
    {
        out.push(format!(
            "closed-loop pole at z = {} (|z| = {:.9}) on the unit circle: the loop is at best marginally stable",
            fmt_z(*p),
            p.norm()
        ));
    }

    // No static gain.
    let b1 = b.at_one();
    let b_abs: f64 = b.coeffs().iter().map(|v| v.abs()).sum();
    let zero_gain = b1.abs() <= ZERO_GAIN_REL * b_abs;
    if zero_gain {
        out.push(format!(
            "B(1) = {b1:e}: the model has no static gain, so u cannot hold y at a setpoint{}",
            if model.incremental {
                "; ΔA and B share the root z = 1, a closed-loop pole of every law"
            } else {
                ""
            }
        ));
    }

    // Common roots of A (ΔA) and B: uncontrollable modes.
    let a_roots = model.design_a().roots();
    for z in &b_zeros {
        let Some(a) = a_roots
            .iter()
            .min_by(|x, y| (*x - z).norm().total_cmp(&(*y - z).norm()))
        else {
            continue;
        };
        let dist = (a - z).norm();
        // z = 1 shared with Δ is the zero static gain above.
        if zero_gain && model.incremental && (a - Complex::new(1.0, 0.0)).norm() <= COMMON_ROOT_REL
        {
            continue;
        }
        if dist <= COMMON_ROOT_REL * a.norm().max(1.0) {
            out.push(format!(
                "A{} and B have {} root at z = {} (B's zero at {}, {dist:.1e} apart): that mode is {}controllable and stays in the closed loop{}",
                if model.incremental { " (ΔA)" } else { "" },
                if dist == 0.0 { "a common" } else { "nearly a common" },
                fmt_z(*a),
                fmt_z(*z),
                if dist == 0.0 { "not " } else { "hardly " },
                if a.norm() >= 1.0 {
                    ", on or outside the unit circle: no law can stabilize it"
                } else {
                    ""
                }
            ));
        }
    }

    // An unstable zero of B cancelled by the law (minimum variance does it at λ = 0).
    for z in b_zeros.iter().filter(|z| z.norm() > 1.0) {
        if poles
            .iter()
            .any(|p| (p - z).norm() <= 1e-6 * z.norm().max(1.0))
        {
            out.push(format!(
                "B has a zero outside the unit circle at z = {} (non-minimum phase) and the law cancels it (λ = {}): that zero is a closed-loop pole, the loop is unstable; use λ > 0{}",
                fmt_z(*z),
                law.lambda,
                if law.law == LawKind::Uhpc {
                    " or a longer horizon"
                } else {
                    ""
                }
            ));
        }
    }

    // C near the unit circle (the predictor of UHPC/GMV/MV divides by C).
    if matches!(law.law, LawKind::Uhpc | LawKind::Gmv | LawKind::Mv) {
        let rho = model.c.spectral_radius();
        if rho > 1.0 - C_NEAR_CIRCLE {
            out.push(format!(
                "C has a root at |z| = {rho:.9}, within {C_NEAR_CIRCLE} of the unit circle: the predictor's errors decay over about {:.0} samples, and the loop's peaks and margins reflect it",
                1.0 / (1.0 - rho)
            ));
        }
    }

    // Conditioning of the law itself.
    let r0 = law.r.coeff(0).abs();
    let biggest = [&law.r, &law.s, &law.t]
        .iter()
        .flat_map(|p: &&Poly| p.coeffs().iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    if r0 > 0.0 && biggest / r0 > MAX_COEFF_RATIO {
        out.push(format!(
            "poorly conditioned: a coefficient of R, S or T is {:.1e} times r0 = {:e}; Δu(k) is a difference of much larger terms divided by r0, so round-off dominates it and the analysis' figures are not reliable",
            biggest / r0,
            law.r.coeff(0)
        ));
    }
    out
}
