//! The design under extreme but legal inputs (issue #13): near-cancelling models, a zero or
//! negative static gain B(1), λ = 0 with a non-minimum-phase B, the largest delay, C with
//! roots near the unit circle, models that overflow double precision. Every law is either
//! designed, with R, S and T finite and an analysis that says honestly that the loop is
//! unstable, marginal or poorly conditioned (`Analysis::stable`, `Analysis::warnings`), or
//! refused with the reason; never NaN, never a hang (each design and analysis is timed).

use std::time::{Duration, Instant};

use hil_common::scenario::{ControllerSpec, LawKind, ModelSpec};
use hil_controller::analysis::{Analysis, analyze, is_stable_pole};
use hil_controller::design::design;
use hil_controller::limits::MAX_DELAY;
use hil_controller::{Carma, RstLaw};

/// The longest one design and its analysis may take (they take 15-200 ms on the 2-core
/// development machine under load; a hang or a super-linear blow-up is far beyond).
const BUDGET: Duration = Duration::from_secs(20);

fn model(a: &[f64], b: &[f64], c: &[f64], d: usize, incremental: bool) -> Carma {
    Carma::from_spec(&ModelSpec {
        a: a.into(),
        b: b.into(),
        c: c.into(),
        d,
        incremental,
    })
    .expect("a legal model")
}

/// The paper's model with other B, C or d.
fn paper_with(b: Option<&[f64]>, c: Option<&[f64]>, d: Option<usize>) -> Carma {
    let p = ModelSpec::default();
    model(
        &p.a,
        b.unwrap_or(&p.b),
        c.unwrap_or(&p.c),
        d.unwrap_or(p.d),
        true,
    )
}

/// Every law at a few tunings: (law, Ny, λ).
fn tunings(d: usize) -> Vec<Tuning> {
    vec![
        (LawKind::Uhpc, Some(d + 10), 1.0),
        (LawKind::Uhpc, Some(d + 10), 0.0),
        (LawKind::Uhpc, Some(d + 1000), 0.0),
        (LawKind::Gpc, Some(d + 10), 1.0),
        (LawKind::Gpc, Some(d + 10), 0.0),
        (LawKind::Gmv, None, 1.0),
        (LawKind::Mv, None, 0.0),
        (LawKind::Pid, None, 0.0),
    ]
}

/// The outcome of one tuning: the law and its analysis, or the refusal.
type Outcome = Result<(RstLaw, Analysis), String>;

/// One tuning: (law, Ny, λ).
type Tuning = (LawKind, Option<usize>, f64);

/// Design and analyse; check what holds for every outcome: within the budget, a law with
/// finite R, S, T and an analysis consistent with its poles, or a refusal that says why.
fn try_design(m: &Carma, law: LawKind, ny: Option<usize>, lambda: f64) -> Outcome {
    let t0 = Instant::now();
    let r = design(m, &ControllerSpec::new(law, ny, lambda), 0.3);
    let out = match r {
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.contains("field `") && msg.len() > 20,
                "a refusal names the field: {msg}"
            );
            Err(msg)
        }
        Ok(l) => {
            for (name, p) in [
                ("R", &l.r),
                ("R as written", &l.r_full),
                ("S", &l.s),
                ("T", &l.t),
            ] {
                assert!(
                    p.coeffs().iter().all(|v| v.is_finite()),
                    "{law:?} Ny={ny:?} λ={lambda}: {name} = {:?}",
                    p.coeffs()
                );
            }
            let a = analyze(m, &l);
            assert_eq!(
                a.stable,
                a.closed_loop_poles.iter().all(is_stable_pole),
                "{law:?}"
            );
            assert!(
                a.stable || !a.closed_loop_poles.is_empty(),
                "an unstable verdict has its poles"
            );
            Ok((l, a))
        }
    };
    assert!(
        t0.elapsed() < BUDGET,
        "{law:?} Ny={ny:?} λ={lambda}: {:?}",
        t0.elapsed()
    );
    out
}

/// Every tuning of [`tunings`] on `m`.
fn all(m: &Carma) -> Vec<(Tuning, Outcome)> {
    tunings(m.d)
        .into_iter()
        .map(|(law, ny, lambda)| ((law, ny, lambda), try_design(m, law, ny, lambda)))
        .collect()
}

fn warned(a: &Analysis, needle: &str) -> bool {
    a.warnings.iter().any(|w| w.contains(needle))
}

#[test]
fn a_common_unstable_root_of_a_and_b_is_designed_and_reported_unstable() {
    // A = (1 − 1.2q⁻¹)(1 − 0.5q⁻¹), B = 0.1(1 − 1.2q⁻¹): the mode at z = 1.2 is not
    // controllable; no law can move it.
    for incremental in [true, false] {
        let m = model(&[1.0, -1.7, 0.6], &[0.1, -0.12], &[1.0], 1, incremental);
        let mut designed = 0;
        for ((law, ny, lambda), out) in all(&m) {
            let (_, a) = match out {
                Ok(x) => x,
                // GPC needs the CARIMA model; UHPC at Ny = 1001, λ = 0 has r0 ≈ 1e62 against
                // S ≈ 1e79 (the unstable mode grows over the horizon): refused.
                Err(e) => {
                    assert!(
                        (matches!(law, LawKind::Gpc | LawKind::Pid) && !incremental)
                            || e.contains("MAX_R0_RATIO"),
                        "{law:?} Ny={ny:?} λ={lambda}: {e}"
                    );
                    continue;
                }
            };
            designed += 1;
            assert!(
                !a.stable,
                "{law:?} Ny={ny:?} λ={lambda}: {:?}",
                a.closed_loop_poles
            );
            assert!(
                warned(&a, "a common root at z = 1.2") && warned(&a, "no law can stabilize it"),
                "{law:?}: {:?}",
                a.warnings
            );
        }
        assert!(designed >= 4, "{designed}");
    }
}

#[test]
fn a_near_common_stable_root_is_designed_and_reported() {
    // B's zero 1e-6 from A's root at 0.9: a mode that is hardly controllable, stable.
    let m = model(&[1.0, -1.4, 0.45], &[0.1, -0.0900001], &[1.0], 1, true);
    for ((law, _, _), out) in all(&m) {
        let (_, a) = out.unwrap_or_else(|e| panic!("{law:?}: {e}"));
        assert!(a.stable, "{law:?}: {:?}", a.closed_loop_poles);
        assert!(
            warned(&a, "nearly a common root at z = 0.9"),
            "{law:?}: {:?}",
            a.warnings
        );
    }
}

#[test]
fn a_zero_static_gain_is_never_called_stable() {
    // B(1) = 0: with integral action (Δ) the loop keeps a pole at z = 1, whatever the law;
    // the root finder puts it at 1 ± round-off, and the verdict must not depend on the sign
    // of that round-off.
    for b in [[0.1, -0.1], [0.1, -0.1 + 1e-15]] {
        let m = model(&[1.0, -0.8], &b, &[1.0], 1, true);
        for ((law, ny, lambda), out) in all(&m) {
            if ny == Some(1001) && lambda == 0.0 {
                // r0 ≈ 1e-16 against S ≈ 5 there: refused, with the reason.
                let e = out.unwrap_err();
                assert!(e.contains("MAX_R0_RATIO") && e.contains("use λ > 0"), "{e}");
                continue;
            }
            let (_, a) = out.unwrap_or_else(|e| panic!("{law:?}: {e}"));
            assert!(
                !a.stable,
                "{law:?} Ny={ny:?} λ={lambda}: {:?}",
                a.closed_loop_poles
            );
            assert!(
                warned(&a, "the model has no static gain") && warned(&a, "share the root z = 1"),
                "{law:?}: {:?}",
                a.warnings
            );
        }
    }
}

#[test]
fn a_negative_static_gain_is_designed_with_the_models_sign() {
    // B(1) = −0.15: the predictive laws use the model, so they are stable at most tunings;
    // where one is not, the analysis says so (checked in try_design).
    let m = model(&[1.0, -0.8], &[-0.1, -0.05], &[1.0], 1, true);
    let mut stable = 0;
    for ((law, ny, lambda), out) in all(&m) {
        let (l, a) = out.unwrap_or_else(|e| panic!("{law:?}: {e}"));
        assert!(
            a.warnings.is_empty(),
            "{law:?} Ny={ny:?} λ={lambda}: {:?}",
            a.warnings
        );
        if a.stable {
            stable += 1;
            // The low-frequency loop gain B(1)·S(1) / (A(1)·R(1)) is positive: negative
            // feedback with the model's sign.
            let dc = m.b.at_one() * l.s.at_one() / (m.a.at_one() * l.r.at_one());
            assert!(dc > 0.0, "{law:?} Ny={ny:?} λ={lambda}: {dc}");
        }
    }
    assert!(stable >= 5, "{stable}");
}

#[test]
fn lambda_zero_on_a_non_minimum_phase_b_cancels_its_zero_and_says_so() {
    // B = 0.1 + 0.2q⁻¹: a zero at z = −2. MV (λ = 0, Ny = d) cancels it: unstable, named.
    // Weighting the control (λ > 0) or UHPC's longer horizon do not.
    for b in [[0.1, 0.2], [0.01, 0.2]] {
        let m = model(&[1.0, -0.8], &b, &[1.0], 1, true);
        let mv = try_design(&m, LawKind::Mv, None, 0.0).unwrap().1;
        assert!(!mv.stable);
        assert!(
            warned(&mv, "zero outside the unit circle at z = -") && warned(&mv, "cancels it"),
            "{:?}",
            mv.warnings
        );
        for (law, ny, lambda) in [(LawKind::Gmv, None, 1.0), (LawKind::Uhpc, Some(11), 0.0)] {
            let a = try_design(&m, law, ny, lambda).unwrap().1;
            assert!(a.stable, "{law:?} λ={lambda}: {:?}", a.closed_loop_poles);
            assert!(!warned(&a, "cancels it"), "{:?}", a.warnings);
        }
    }
    // b0 = 1e-290: MV's r0 = b0, the law would divide by it: refused, with the reason.
    let m = model(&[1.0, -0.8], &[1e-290, 0.2], &[1.0], 1, true);
    let e = try_design(&m, LawKind::Mv, None, 0.0).unwrap_err();
    assert!(
        e.contains("r0 = 1e-290") && e.contains("MAX_R0_RATIO"),
        "{e}"
    );
    // b0 = 1e-9: r0 is 2e8 times smaller than S: designed, unstable (the zero at z = −2e8
    // is cancelled), and poorly conditioned.
    let m = model(&[1.0, -0.8], &[1e-9, 0.2], &[1.0], 1, true);
    let mv = try_design(&m, LawKind::Mv, None, 0.0).unwrap().1;
    assert!(!mv.stable && warned(&mv, "cancels it"), "{:?}", mv.warnings);
    // b0 = 0 and λ = 0: r0 = 0, refused with the reason.
    let m = model(&[1.0, -0.8], &[0.0, 0.2], &[1.0], 1, true);
    let e = try_design(&m, LawKind::Mv, None, 0.0).unwrap_err();
    assert!(
        e.contains("r0 = h0 + λ = 0") && e.contains("use λ > 0"),
        "{e}"
    );
}

#[test]
fn the_largest_delay_designs_every_law_in_bounded_time() {
    let m = paper_with(None, None, Some(MAX_DELAY));
    for ((law, ny, lambda), out) in all(&m) {
        match out {
            Ok((l, a)) => {
                assert_eq!(l.d, MAX_DELAY);
                assert!(!a.closed_loop_poles.is_empty(), "{law:?}");
            }
            // GPC at λ = 0 with Nu = Ny > Ny − d + 1: GᵀG is singular, said so.
            Err(e) => assert!(
                law == LawKind::Gpc && lambda == 0.0 && e.contains("singular"),
                "{law:?} Ny={ny:?}: {e}"
            ),
        }
    }
}

#[test]
fn c_near_the_unit_circle_is_reported_and_a_pole_on_it_is_not_stable() {
    for (c, on_circle) in [
        (vec![1.0, -0.999999], false),
        (vec![1.0, 0.9999999], false),
        (vec![1.0, 0.0, 0.99999], false),
        (vec![1.0, -(1.0 - 1e-12)], true),
    ] {
        let m = paper_with(None, Some(&c), None);
        for ((law, ny, lambda), out) in all(&m) {
            let (_, a) = out.unwrap_or_else(|e| panic!("{law:?} C = {c:?}: {e}"));
            if matches!(law, LawKind::Uhpc | LawKind::Gmv | LawKind::Mv) {
                assert!(
                    warned(&a, "C has a root at |z| = "),
                    "{law:?} Ny={ny:?} λ={lambda} C = {c:?}: {:?}",
                    a.warnings
                );
                // C's root is a closed-loop pole of these laws: within 1e-9 of the circle
                // it is not counted as stable.
                if on_circle {
                    assert!(!a.stable, "{law:?} C = {c:?}: {:?}", a.closed_loop_poles);
                }
            } else {
                // GPC is designed on C = 1, the PID here on its GMV's gains.
                assert!(!warned(&a, "C has a root"), "{law:?}: {:?}", a.warnings);
            }
        }
    }
}

#[test]
fn a_model_that_overflows_double_precision_is_refused_never_nan() {
    // Legal coefficients (finite), products that are not: the design is refused naming the
    // polynomial, or designed with finite coefficients.
    for (a, b, c) in [
        (vec![1.0, 1e300], vec![1e300, 1.0], vec![1.0]),
        (vec![1.0, -1.8419, 0.8422], vec![1e300, -1e300], vec![1.0]),
        (vec![1.0, 1e200, 1e200], vec![1.0, 1e200], vec![1.0]),
    ] {
        let m = model(&a, &b, &c, 1, true);
        for ((law, ny, lambda), out) in all(&m) {
            if let Err(e) = out {
                assert!(
                    !e.contains("NaN") || e.contains("overflows double precision"),
                    "{law:?} Ny={ny:?} λ={lambda}: {e}"
                );
            }
        }
    }
    // λ at the top of f64 on the paper's model.
    let m = Carma::paper();
    for law in [LawKind::Uhpc, LawKind::Gpc, LawKind::Gmv] {
        let ny = (law != LawKind::Gmv).then_some(18);
        let _ = try_design(&m, law, ny, f64::MAX);
        let _ = try_design(&m, law, ny, 1e300);
    }
}

#[test]
fn the_paper_model_has_no_warning() {
    let m = Carma::paper();
    for ((law, ny, lambda), out) in all(&m) {
        let (_, a) = out.unwrap();
        assert!(a.stable, "{law:?} Ny={ny:?} λ={lambda}");
        assert!(
            a.warnings.is_empty(),
            "{law:?} Ny={ny:?} λ={lambda}: {:?}",
            a.warnings
        );
    }
}
