//! UHPC designed through state space (paper section 3, eqs 15-21).
//!
//! From the observable canonical form of eqs (15)-(16) the polynomials of the two
//! Diophantine equations (6) and (8) come out of matrix-vector products, with no
//! polynomial division:
//!
//! - E(q^-1) = 1 + Σ_{i=1}^{Ny−1} 𝐂𝐀^{i−1}𝚪 q^-i          (eq 19)
//! - F = 𝐀^{Ny−1}𝚪, its entries are the coefficients f_0 … f_{n−1}   (eq 18)
//! - H = 𝐀^{Ny−d}𝐁, the coefficients h_0 … h_{n−1}                    (eq 18)
//! - J(q^-1) = Σ_{i=0}^{Ny−d−1} 𝐂𝐀^i𝐁 q^-i                          (eq 20)
//!
//! The law in RST form (section 4): R = HE + λC − q^-d FJ, S = F, T = C, applied as
//! R Δu(k) = T y_r(k+d) − S y(k) (eq 14) or R u(k) = ... (eq 12, positional).
//!
//! Cost: Ny matrix-vector products of size n, i.e. O(Ny·n²) time and O(Ny) memory; powers of
//! 𝐀 are never formed (repeated squaring would lose digits on the near-integrating CSTR
//! model, whose design 𝐀 has eigenvalues 1, 0.998 and 0.844).

use super::statespace::StateSpace;
use crate::DesignError;
use crate::limits;
use crate::model::Carma;
use crate::poly::Poly;
use nalgebra::DVector;

/// The four polynomials of eqs (6) and (8).
#[derive(Debug, Clone, PartialEq)]
pub struct Predictor {
    /// E(q^-1), degree Ny − 1 (eq 19).
    pub e: Poly,
    /// F(q^-1), n coefficients (eq 18).
    pub f: Poly,
    /// H(q^-1), n coefficients (eq 18).
    pub h: Poly,
    /// J(q^-1), degree Ny − d − 1; empty for Ny = d (eq 20).
    pub j: Poly,
}

/// Compute E, F, H, J for horizon `ny >= d` through the state space (eqs 15-20).
pub fn predictor_state_space(model: &Carma, ny: usize) -> Result<Predictor, DesignError> {
    check_horizon(model, ny)?;
    let ss = StateSpace::observable_canonical(&model.design_a(), &model.b, &model.c);
    Ok(predictor_from(&ss, ny, model.d))
}

/// E, F, H, J from given state-space matrices.
pub fn predictor_from(ss: &StateSpace, ny: usize, d: usize) -> Predictor {
    // Walk v = 𝐀^i 𝚪 for i = 0 .. Ny−1: e_{i+1} = 𝐂 v (first entry), F = the last v.
    let mut e = Vec::with_capacity(ny);
    e.push(1.0);
    let mut v: DVector<f64> = ss.gamma.clone();
    let mut tmp = DVector::<f64>::zeros(v.len());
    for _ in 1..ny {
        e.push(v[0]);
        ss.a.mul_to(&v, &mut tmp);
        flush_subnormals(&mut tmp);
        std::mem::swap(&mut v, &mut tmp);
    }
    // Now v = 𝐀^{Ny−1}𝚪.
    let f = Poly::new(v.iter().copied().collect::<Vec<_>>());
    // Walk w = 𝐀^i 𝐁 for i = 0 .. Ny−d−1: j_i = 𝐂 w, H = 𝐀^{Ny−d}𝐁.
    let mut j = Vec::with_capacity(ny - d);
    let mut w: DVector<f64> = ss.b.clone();
    for _ in 0..ny - d {
        j.push(w[0]);
        ss.a.mul_to(&w, &mut tmp);
        flush_subnormals(&mut tmp);
        std::mem::swap(&mut w, &mut tmp);
    }
    let h = Poly::new(w.iter().copied().collect::<Vec<_>>());
    Predictor {
        e: Poly::new(e),
        f,
        h,
        j: Poly::new(j),
    }
}

/// Set the subnormal entries of `v` (0 < |x| < 2.2·10^-308) to zero.
///
/// On a stable positional model 𝐀^i𝚪 and 𝐀^i𝐁 decay geometrically and, at long horizons,
/// end in the subnormal range, where round-off can keep them alive for ever and every
/// operation on them is about a hundred times slower (UHPC at Ny = 10^6 on a 20th-order
/// model: seconds instead of a fraction of one). Such entries carry no digit of E, F, H or
/// J relative to their leading coefficients (1 and b_0); only values that were already
/// below 2.2·10^-308 change.
fn flush_subnormals(v: &mut DVector<f64>) {
    for x in v.iter_mut() {
        if x.is_subnormal() {
            *x = 0.0;
        }
    }
}

/// Ny must be at least the delay d and at most [`limits::MAX_NY`]; the model's orders and
/// delay within [`limits::check_model`].
pub fn check_horizon(model: &Carma, ny: usize) -> Result<(), DesignError> {
    limits::check_carma(model)?;
    if ny < model.d {
        return Err(DesignError::field(
            "controller.ny",
            ny,
            format!("the horizon must be >= the delay d = {}", model.d),
        ));
    }
    limits::check_uhpc_horizon(ny)
}

/// Number of coefficients of R = HE + λC − q^-d FJ that are not analytically zero:
/// max(deg B + d, deg C + 1), whatever the horizon.
///
/// From eqs (6) and (8), q^-Ny F = C − A E and q^-(Ny−d) H = B − A J, so
/// q^-(Ny−d) (HE − q^-d FJ) = (B − AJ) E − (C − AE) J = BE − CJ, i.e.
/// HE − q^-d FJ = q^(Ny−d) (BE − CJ). As deg(BE) = deg B + Ny − 1 and
/// deg(CJ) = deg C + Ny − d − 1, HE − q^-d FJ has degree at most
/// max(deg B + d − 1, deg C − 1), and with λC R has degree at most max(deg B + d − 1, deg C).
/// As written R has Ny + n − 1 coefficients: the others carry only the round-off of the
/// cancellation in HE − q^-d FJ, which grows with Ny (with the terms it cancels).
pub fn r_len(model: &Carma) -> usize {
    let deg = |p: &Poly| p.normalized().degree();
    (deg(&model.b) + model.d).max(deg(&model.c) + 1)
}

/// R as applied: R as written cut to [`r_len`] coefficients (its analytically-zero tail,
/// dropped by structure so that no amount of round-off can keep it), then its trailing
/// coefficients with `|r_i| <= rel_tol · max|r|` dropped as before.
pub fn r_applied(r_full: &Poly, model: &Carma, rel_tol: f64) -> Poly {
    let n = r_len(model).min(r_full.len());
    Poly::new(&r_full.coeffs()[..n]).trimmed(rel_tol)
}

/// R = HE + λC − q^-d FJ as written (section 4), before trimming.
pub fn r_polynomial(p: &Predictor, c: &Poly, lambda: f64, d: usize) -> Poly {
    let he = &p.h * &p.e;
    let fj = (&p.f * &p.j).shifted(d);
    // With λ = 0 (MV) the λC term is absent, not a run of zeros.
    let lc = if lambda == 0.0 {
        Poly::zero()
    } else {
        c.scaled(lambda)
    };
    &(&he + &lc) - &fj
}
