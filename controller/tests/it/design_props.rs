//! Property tests of the design path: for any law, horizons, weighting, PID gains, model
//! orders, coefficients and delay in a broad range (valid or not), `Carma::from_spec`,
//! `design::design` and the analysis of what they accept return, without panicking, a
//! result or an error; what they refuse for its size is a `TooLarge` error with the field,
//! the value and the limit.

use hil_common::scenario::{ControllerSpec, LawKind, ModelSpec};
use hil_controller::analysis::analyze;
use hil_controller::design::design;
use hil_controller::limits::{MAX_DELAY, MAX_GPC_NY, MAX_GPC_NY_NU, MAX_MODEL_ORDER, MAX_NY};
use hil_controller::{Carma, DesignError};
use proptest::prelude::*;

fn law() -> impl Strategy<Value = LawKind> {
    prop::sample::select(vec![
        LawKind::Uhpc,
        LawKind::Gpc,
        LawKind::Gmv,
        LawKind::Mv,
        LawKind::Pid,
    ])
}

/// Horizons: mostly ordinary, sometimes at or beyond the limits, sometimes absurd. The
/// designs that are allowed and expensive (UHPC near MAX_NY) are left to the unit tests of
/// the limits, so the suite stays fast.
fn horizon() -> impl Strategy<Value = usize> {
    prop_oneof![
        6 => 0usize..40,
        2 => 40usize..600,
        1 => prop::sample::select(vec![MAX_GPC_NY + 1, MAX_NY + 1, MAX_NY * 10, usize::MAX / 2, usize::MAX]),
        1 => (MAX_NY + 1)..=usize::MAX,
    ]
}

fn real() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => -3.0f64..3.0,
        1 => any::<f64>(),
        1 => prop::sample::select(vec![0.0, -0.0, 1e-300, 1e300, f64::NAN, f64::INFINITY, f64::NEG_INFINITY]),
    ]
}

fn lambda() -> impl Strategy<Value = f64> {
    prop_oneof![
        6 => 0.0f64..50.0,
        1 => Just(0.0),
        1 => any::<f64>(),
        1 => prop::sample::select(vec![-1.0, 1e-300, 1e300, f64::MAX, f64::NAN, f64::INFINITY]),
    ]
}

/// A coefficient: mostly ordinary, rarely extreme or not finite.
fn coeff() -> impl Strategy<Value = f64> {
    prop_oneof![
        40 => -1.5f64..1.5,
        1 => any::<f64>(),
        1 => prop::sample::select(vec![0.0, 1e-300, 1e300, -1e300, f64::NAN, f64::INFINITY]),
    ]
}

/// Orders: mostly small, sometimes up to the limit, rarely beyond it.
fn order() -> impl Strategy<Value = usize> {
    prop_oneof![
        30 => 0usize..4,
        8 => 4usize..=MAX_MODEL_ORDER,
        1 => (MAX_MODEL_ORDER + 1)..(MAX_MODEL_ORDER + 4),
    ]
}

/// A polynomial of that order, monic (rarely not) or free.
fn poly(monic: bool) -> impl Strategy<Value = Vec<f64>> {
    (
        order(),
        prop::collection::vec(coeff(), MAX_MODEL_ORDER + 4),
        prop::bool::weighted(0.95),
    )
        .prop_map(move |(order, mut c, keep_monic)| {
            c.truncate(order + 1);
            if monic && keep_monic {
                c[0] = 1.0;
            }
            c
        })
}

/// A monic polynomial with real roots inside the unit circle (a valid C).
fn stable_poly() -> impl Strategy<Value = Vec<f64>> {
    prop::collection::vec(-0.95f64..0.95, 0..6).prop_map(|roots| {
        let mut p = vec![1.0];
        for r in roots {
            let mut n = vec![0.0; p.len() + 1];
            for (i, v) in p.iter().enumerate() {
                n[i] += v;
                n[i + 1] -= r * v;
            }
            p = n;
        }
        p
    })
}

fn model() -> impl Strategy<Value = ModelSpec> {
    (
        poly(true),
        prop_oneof![30 => poly(false), 1 => Just(vec![])],
        prop_oneof![6 => Just(vec![1.0]), 3 => stable_poly(), 1 => poly(true)],
        prop_oneof![30 => 1usize..5, 6 => 5usize..=MAX_DELAY, 1 => Just(0usize), 1 => (MAX_DELAY + 1)..=usize::MAX],
        prop::bool::weighted(0.8),
    )
        .prop_map(|(a, b, c, d, incremental)| ModelSpec {
            a,
            b,
            c,
            d,
            incremental,
        })
}

fn controller() -> impl Strategy<Value = ControllerSpec> {
    (
        law(),
        prop::option::weighted(0.9, horizon()),
        prop::option::weighted(0.5, horizon()),
        lambda(),
        [
            prop::option::weighted(0.4, real()),
            prop::option::weighted(0.4, real()),
            prop::option::weighted(0.4, real()),
        ],
        prop::option::weighted(0.3, prop_oneof![0.0f64..2.0, real()]),
        prop::bool::weighted(0.8),
    )
        .prop_map(|(law, ny, nu, lambda, [kp, ki, kd], tf, usual)| {
            // GMV and MV fix Ny = d (and MV λ = 0): mostly leave them so, as a user would,
            // so that most cases reach the design.
            let fixed = usual && matches!(law, LawKind::Gmv | LawKind::Mv);
            let ny = if fixed { None } else { ny };
            let lambda = if usual && law == LawKind::Mv {
                0.0
            } else {
                lambda
            };
            ControllerSpec {
                nu,
                kp,
                ki,
                kd,
                tf,
                ..ControllerSpec::new(law, ny, lambda)
            }
        })
}

/// A refusal for size names a field the user sets and carries the limit.
fn check_refusal(e: &DesignError) {
    let msg = e.to_string();
    assert!(!msg.is_empty());
    if let DesignError::TooLarge {
        field,
        value,
        limit,
        reason,
        ..
    } = e
    {
        assert!(
            [
                "controller.ny",
                "controller.nu",
                "model.a",
                "model.b",
                "model.c",
                "model.d"
            ]
            .contains(&field.as_str()),
            "{msg}"
        );
        assert!(
            !value.is_empty() && !limit.is_empty() && reason.starts_with("MAX_"),
            "{msg}"
        );
        assert!(
            msg.contains(value.as_str()) && msg.contains(limit.as_str()),
            "{msg}"
        );
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn design_never_panics(
        spec in model(),
        c in controller(),
        ts in prop_oneof![9 => 0.01f64..2.0, 1 => real()],
    ) {
        let m = match Carma::from_spec(&spec) {
            Ok(m) => m,
            Err(e) => {
                check_refusal(&e);
                return Ok(());
            }
        };
        match design(&m, &c, ts) {
            Err(e) => check_refusal(&e),
            Ok(law) => {
                // What was designed is within the limits.
                prop_assert!(law.ny <= MAX_NY);
                if law.law == LawKind::Gpc {
                    prop_assert!(law.ny <= MAX_GPC_NY && law.ny * law.nu <= MAX_GPC_NY_NU);
                }
                // R as applied never carries more than the analytic length.
                if matches!(law.law, LawKind::Uhpc | LawKind::Gmv | LawKind::Mv) {
                    prop_assert!(law.r.len() <= hil_controller::design::uhpc::r_len(&m));
                }
                // R, S and T are never NaN or infinite (design refuses an overflow).
                for p in [&law.r, &law.r_full, &law.s, &law.t] {
                    prop_assert!(p.coeffs().iter().all(|v| v.is_finite()), "{:?}", p);
                }
                // The analysis hil design prints returns, whatever the law's numbers.
                let a = analyze(&m, &law);
                prop_assert_eq!(
                    a.stable,
                    a.closed_loop_poles.iter().all(hil_controller::analysis::is_stable_pole)
                );
            }
        }
    }

    #[test]
    fn a_scenario_with_any_sizes_builds_its_controller_or_says_why(
        spec in model(),
        c in controller(),
    ) {
        // The path of hil simulate and of the controller process: validation, design,
        // stability check.
        let sc = hil_common::Scenario {
            model: spec,
            controller: c,
            ..hil_common::Scenario::from_toml_str("[controller]\nlaw = \"mv\"\n", "base").unwrap()
        };
        if sc.validate("prop.toml").is_ok() {
            match hil_controller::Controller::from_scenario(&sc) {
                Ok(_) => {}
                Err(e) => check_refusal(&e),
            }
        }
    }
}
