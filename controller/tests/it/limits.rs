//! The design path's size limits (`hil_controller::limits`): each refusal names the field,
//! the flag, the value and the limit; the largest allowed sizes are designed; R's
//! analytically-zero tail is cut by structure at every horizon.

use hil_common::scenario::{ControllerSpec, LawKind, ModelSpec};
use hil_controller::analysis::analyze;
use hil_controller::design::gpc::design_gpc;
use hil_controller::design::uhpc::{predictor_state_space, r_len};
use hil_controller::design::{design, design_uhpc};
use hil_controller::ident::els::{ElsOptions, MAX_ELS_PASSES, els};
use hil_controller::ident::{IdentError, Orders, check_data};
use hil_controller::limits::{
    MAX_DELAY, MAX_GPC_NY, MAX_GPC_NY_NU, MAX_IDENT_ORDER, MAX_MODEL_ORDER, MAX_NY,
};
use hil_controller::rst::TRIM_REL_TOL;
use hil_controller::{Carma, DesignError};

/// The error is `TooLarge` on `field` with `value` and `limit`, and its message says so.
fn assert_too_large(e: &DesignError, field: &str, flag: Option<&str>, value: &str, limit: &str) {
    match e {
        DesignError::TooLarge {
            field: f,
            flag: g,
            value: v,
            limit: l,
            reason,
        } => {
            assert_eq!(f, field, "{e}");
            assert_eq!(g.as_deref(), flag, "{e}");
            assert_eq!(v, value, "{e}");
            assert_eq!(l, limit, "{e}");
            assert!(
                reason.starts_with("MAX_"),
                "the reason names the constant: {e}"
            );
        }
        other => panic!("expected TooLarge on {field}, got {other:?}"),
    }
    let msg = e.to_string();
    let head = match flag {
        Some(fl) => format!("field `{field}` ({fl}) = {value}: at most {limit}"),
        None => format!("field `{field}` = {value}: at most {limit}"),
    };
    assert!(msg.starts_with(&head), "`{head}` does not start: {msg}");
}

fn spec(law: LawKind, ny: Option<usize>, nu: Option<usize>, lambda: f64) -> ControllerSpec {
    ControllerSpec {
        nu,
        ..ControllerSpec::new(law, ny, lambda)
    }
}

#[test]
fn uhpc_horizon_is_at_most_max_ny() {
    let m = Carma::paper();
    let e = design(&m, &spec(LawKind::Uhpc, Some(MAX_NY + 1), None, 1.0), 0.3).unwrap_err();
    assert_too_large(
        &e,
        "controller.ny",
        Some("--ny"),
        &(MAX_NY + 1).to_string(),
        &MAX_NY.to_string(),
    );
    // The user's report: --ny 10000000 ran for minutes; it is refused at once.
    let e = design_uhpc(&m, 10_000_000, 1.0, LawKind::Uhpc).unwrap_err();
    assert_too_large(
        &e,
        "controller.ny",
        Some("--ny"),
        "10000000",
        &MAX_NY.to_string(),
    );
    // The route by division refuses it too.
    assert!(hil_controller::design::diophantine::predictor_diophantine(&m, MAX_NY + 1).is_err());
    assert!(predictor_state_space(&m, usize::MAX).is_err());
    // The limit itself is designed and analysed.
    let law = design_uhpc(&m, MAX_NY, 1.0, LawKind::Uhpc).unwrap();
    assert_eq!(law.r.len(), r_len(&m));
    assert!(analyze(&m, &law).ms.is_finite());
}

#[test]
fn gpc_horizons_are_bounded_and_the_message_names_the_flag() {
    let m = Carma::paper();
    // The user's report: --ny 200000 aborted allocating 320 GB.
    let e = design(&m, &spec(LawKind::Gpc, Some(200_000), None, 1.0), 0.3).unwrap_err();
    assert_too_large(
        &e,
        "controller.ny",
        Some("--ny"),
        "200000",
        &MAX_GPC_NY.to_string(),
    );
    let e = design_gpc(&m, MAX_GPC_NY + 1, 1, 1.0).unwrap_err();
    assert_too_large(
        &e,
        "controller.ny",
        Some("--ny"),
        &(MAX_GPC_NY + 1).to_string(),
        &MAX_GPC_NY.to_string(),
    );
    // Ny·Nu: with Ny = 2000, Nu <= 500; a defaulted Nu (= Ny) says so.
    let e = design(&m, &spec(LawKind::Gpc, Some(2000), None, 1.0), 0.3).unwrap_err();
    let max_nu = MAX_GPC_NY_NU / 2000;
    assert_too_large(
        &e,
        "controller.nu",
        Some("--nu"),
        "2000",
        &max_nu.to_string(),
    );
    assert!(e.to_string().contains("Nu defaults to Ny"), "{e}");
    let e = design_gpc(&m, 2000, max_nu + 1, 1.0).unwrap_err();
    assert_too_large(
        &e,
        "controller.nu",
        Some("--nu"),
        &(max_nu + 1).to_string(),
        &max_nu.to_string(),
    );
    assert!(!e.to_string().contains("defaults"), "{e}");
    // At the limits: Ny = MAX_GPC_NY with the Nu it allows, and Nu = Ny = 1000.
    let nu = MAX_GPC_NY_NU / MAX_GPC_NY;
    let law = design_gpc(&m, MAX_GPC_NY, nu, 1.0).unwrap();
    assert_eq!((law.ny, law.nu, law.t.len()), (MAX_GPC_NY, nu, MAX_GPC_NY));
    assert!(analyze(&m, &law).ms.is_finite());
    let law = design(&m, &spec(LawKind::Gpc, Some(1000), None, 1.0), 0.3).unwrap();
    assert_eq!(law.nu, 1000);
}

fn model(order: usize, d: usize) -> ModelSpec {
    // A = (1 + 0.25 q^-2)^(order/2) (order even), B with order + 1 coefficients, C = 1.
    let mut a = vec![1.0];
    for _ in 0..order / 2 {
        let mut n = vec![0.0; a.len() + 2];
        for (i, v) in a.iter().enumerate() {
            n[i] += v;
            n[i + 2] += 0.25 * v;
        }
        a = n;
    }
    ModelSpec {
        a,
        b: (0..=order).map(|i| 0.1 / (i + 1) as f64).collect(),
        c: vec![1.0],
        d,
        incremental: true,
    }
}

#[test]
fn model_orders_and_delay_are_bounded() {
    let ok = model(MAX_MODEL_ORDER, MAX_DELAY);
    let m = Carma::from_spec(&ok).unwrap();
    // The largest model at the largest horizon, and GMV at the largest delay.
    let law = design_uhpc(&m, MAX_NY, 1.0, LawKind::Uhpc).unwrap();
    assert_eq!(law.r.len(), r_len(&m));
    assert!(analyze(&m, &law).ms.is_finite());
    assert_eq!(
        design(&m, &spec(LawKind::Gmv, None, None, 1.0), 0.3)
            .unwrap()
            .ny,
        MAX_DELAY
    );

    let order = MAX_MODEL_ORDER + 1;
    let value = format!("order {order} ({} coefficients)", order + 1);
    let limit = format!("order {MAX_MODEL_ORDER}");
    let mut big_a = model(MAX_MODEL_ORDER, 1);
    big_a.a.push(0.0);
    let e = Carma::from_spec(&big_a).unwrap_err();
    assert_too_large(&e, "model.a", None, &value, &limit);
    let mut big_b = model(MAX_MODEL_ORDER, 1);
    big_b.b.push(0.01);
    assert_too_large(
        &Carma::from_spec(&big_b).unwrap_err(),
        "model.b",
        None,
        &value,
        &limit,
    );
    let mut big_c = model(MAX_MODEL_ORDER, 1);
    big_c.c = vec![1.0; order + 1];
    for (i, v) in big_c.c.iter_mut().enumerate().skip(1) {
        *v = 0.5f64.powi(i as i32);
    }
    assert_too_large(
        &Carma::from_spec(&big_c).unwrap_err(),
        "model.c",
        None,
        &value,
        &limit,
    );
    let e = Carma::from_spec(&model(2, MAX_DELAY + 1)).unwrap_err();
    assert_too_large(
        &e,
        "model.d",
        None,
        &(MAX_DELAY + 1).to_string(),
        &MAX_DELAY.to_string(),
    );
    // A model built by hand (public fields) is checked by the design itself.
    let mut hand = Carma::paper();
    hand.d = 1_000_000;
    let e = design_uhpc(&hand, 1_000_000, 1.0, LawKind::Uhpc).unwrap_err();
    assert_too_large(&e, "model.d", None, "1000000", &MAX_DELAY.to_string());
    let e = design_gpc(&hand, 1_000_000, 1, 1.0).unwrap_err();
    assert_too_large(&e, "model.d", None, "1000000", &MAX_DELAY.to_string());
    hand.d = 1;
    hand.a = hil_controller::poly::Poly::new(vec![1.0; 10_000]);
    let e = design(&hand, &spec(LawKind::Pid, None, None, 0.0), 0.3).unwrap_err();
    assert_too_large(
        &e,
        "model.a",
        None,
        "order 9999 (10000 coefficients)",
        &limit,
    );
}

fn prbs_data(n: usize) -> (Vec<f64>, Vec<f64>) {
    let mut p = hil_controller::ident::prbs::Prbs::new(1.0, 0.0, 2, 7);
    let u: Vec<f64> = (0..n).map(|_| p.next_value()).collect();
    let mut y = vec![0.0; n];
    for k in 2..n {
        y[k] = 1.2 * y[k - 1] - 0.35 * y[k - 2] + 0.5 * u[k - 1];
    }
    (u, y)
}

#[test]
fn identification_orders_and_delay_are_bounded() {
    let (u, y) = prbs_data(4000);
    let ok = Orders {
        na: MAX_IDENT_ORDER,
        nb: MAX_IDENT_ORDER,
        nc: MAX_IDENT_ORDER,
        d: 1,
    };
    assert!(els(&u, &y, ok, ElsOptions::default()).is_ok());
    for (orders, field, flag, value, limit) in [
        (
            Orders {
                na: MAX_IDENT_ORDER + 1,
                ..ok
            },
            "na",
            "--na",
            MAX_IDENT_ORDER + 1,
            MAX_IDENT_ORDER,
        ),
        (
            Orders {
                nb: usize::MAX,
                ..ok
            },
            "nb",
            "--nb",
            usize::MAX,
            MAX_IDENT_ORDER,
        ),
        (
            Orders {
                nc: 1_000_000,
                ..ok
            },
            "nc",
            "--nc",
            1_000_000,
            MAX_IDENT_ORDER,
        ),
        (
            Orders {
                d: MAX_DELAY + 1,
                ..ok
            },
            "d",
            "--d",
            MAX_DELAY + 1,
            MAX_DELAY,
        ),
    ] {
        let e = els(&u, &y, orders, ElsOptions::default()).unwrap_err();
        match &e {
            IdentError::TooLarge {
                field: f,
                flag: g,
                value: v,
                limit: l,
                ..
            } => assert_eq!((*f, *g, *v, *l), (field, flag, value, limit), "{e}"),
            other => panic!("expected TooLarge on {field}, got {other:?}"),
        }
        assert!(
            e.to_string().starts_with(&format!(
                "field `{field}` ({flag}) = {value}: at most {limit}"
            )),
            "{e}"
        );
        assert!(check_data(&u, &y, orders).is_err());
    }
    // Orders that would overflow usize arithmetic are refused, not wrapped.
    let huge = Orders {
        na: usize::MAX,
        nb: usize::MAX,
        nc: usize::MAX,
        d: usize::MAX,
    };
    assert_eq!(huge.n_params(), usize::MAX);
    assert!(matches!(
        check_data(&u, &y, huge),
        Err(IdentError::TooLarge { .. })
    ));
    let opt = ElsOptions {
        passes: MAX_ELS_PASSES + 1,
        ..ElsOptions::default()
    };
    let small = Orders {
        na: 2,
        nb: 0,
        nc: 0,
        d: 1,
    };
    let e = els(&u, &y, small, opt).unwrap_err().to_string();
    assert!(
        e.contains("`passes`") && e.contains("101") && e.contains("100"),
        "{e}"
    );
}

/// A model whose UHPC law stops depending on Ny after a few hundred samples: its only slow
/// mode is the integrator of the CARIMA form (A's root 0.5 has decayed below round-off by
/// Ny = 1000).
fn converging() -> Carma {
    Carma::from_spec(&ModelSpec {
        a: vec![1.0, -0.5],
        b: vec![0.1, 0.05],
        c: vec![1.0, -0.2],
        d: 1,
        incremental: true,
    })
    .unwrap()
}

fn rel_close(a: &[f64], b: &[f64], tol: f64) -> bool {
    let scale = a.iter().chain(b).fold(0.0f64, |m, v| m.max(v.abs()));
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| (x - y).abs() <= tol * scale)
}

#[test]
fn at_a_million_samples_the_law_and_its_margins_are_those_of_ny_1000() {
    let m = converging();
    let short = design_uhpc(&m, 1000, 1.0, LawKind::Uhpc).unwrap();
    let long = design_uhpc(&m, 1_000_000, 1.0, LawKind::Uhpc).unwrap();
    // n = max(deg ΔA, len B, deg C) = 2: R as written keeps all its Ny + n − 1 coefficients.
    assert_eq!(long.r_full.len(), 1_000_000 + 2 - 1);
    assert_eq!(long.r.len(), r_len(&m));
    // The effective law: R applied, S, T.
    assert!(
        rel_close(short.r.coeffs(), long.r.coeffs(), 1e-9),
        "{:?} vs {:?}",
        short.r,
        long.r
    );
    assert!(
        rel_close(short.s.coeffs(), long.s.coeffs(), 1e-9),
        "{:?} vs {:?}",
        short.s,
        long.s
    );
    assert_eq!(short.t, long.t);
    assert_eq!(short.parameters_effective(), long.parameters_effective());
    let (a, b) = (analyze(&m, &short), analyze(&m, &long));
    for (name, x, y) in [
        ("M_S", a.ms, b.ms),
        ("M_T", a.mt, b.mt),
        ("GM", a.gain_margin_db, b.gain_margin_db),
        ("PM", a.phase_margin_deg, b.phase_margin_deg),
        ("M_S without delay", a.ms_without_delay, b.ms_without_delay),
    ] {
        assert!(
            (x - y).abs() <= 1e-6 * x.abs().max(1.0),
            "{name}: {x} vs {y}"
        );
    }
    assert_eq!(a.stable, b.stable);
    assert_eq!(a.closed_loop_poles.len(), b.closed_loop_poles.len());
}

#[test]
fn the_tail_is_cut_by_structure_where_the_relative_test_keeps_round_off() {
    // A double integrator (ΔA = Δ³): the terms that cancel in HE − q^-d FJ grow like Ny⁴
    // while R's head grows like Ny², so their round-off passes TRIM_REL_TOL · max|r|.
    let m = Carma::from_spec(&ModelSpec {
        a: vec![1.0, -2.0, 1.0],
        b: vec![0.1, 0.05],
        c: vec![1.0, -0.2],
        d: 1,
        incremental: true,
    })
    .unwrap();
    let law = design_uhpc(&m, 100_000, 1.0, LawKind::Uhpc).unwrap();
    assert!(
        law.r_full.trimmed(TRIM_REL_TOL).len() > 1000,
        "the relative test alone would keep the round-off tail"
    );
    assert_eq!(r_len(&m), 2);
    assert_eq!(law.r.len(), 2);
    let a = analyze(&m, &law);
    assert!(a.ms.is_finite() && a.mt.is_finite());
    // The paper's model: the same applied R as the relative test wherever that worked.
    let p = Carma::paper();
    for ny in [1usize, 2, 6, 18, 100, 1000, 100_000] {
        let law = design_uhpc(&p, ny, 10.0, LawKind::Uhpc).unwrap();
        assert_eq!(law.r, law.r_full.trimmed(TRIM_REL_TOL), "Ny = {ny}");
    }
}

#[test]
fn r_len_is_the_degree_bound_of_the_identity() {
    // HE − q^-d FJ = q^(Ny−d)(BE − CJ): R has max(deg B + d, deg C + 1) coefficients.
    for (b, c, d, want) in [
        (vec![0.09, -0.0888], vec![1.0, -0.0681, -0.0401], 1, 3),
        (vec![0.2], vec![1.0], 1, 1),
        (vec![0.2, 0.1], vec![1.0, -0.3], 3, 4),
        (vec![0.2], vec![1.0, 0.1, 0.1, 0.1], 1, 4),
        (vec![0.2, 0.1, 0.0], vec![1.0], 2, 3),
    ] {
        let spec = ModelSpec {
            a: vec![1.0, -0.7],
            b,
            c,
            d,
            incremental: false,
        };
        let m = Carma::from_spec(&spec).unwrap();
        assert_eq!(r_len(&m), want, "{spec:?}");
        for ny in [d, d + 1, d + 7, 300] {
            let law = design_uhpc(&m, ny, 2.0, LawKind::Uhpc).unwrap();
            let tail = &law.r_full.coeffs()[law.r.len().min(law.r_full.len())..];
            let scale = law.r.coeffs().iter().fold(0.0f64, |a, v| a.max(v.abs()));
            assert!(
                tail.iter().all(|v| v.abs() <= 1e-12 * scale),
                "{spec:?} Ny = {ny}: tail {tail:?}"
            );
        }
    }
}
