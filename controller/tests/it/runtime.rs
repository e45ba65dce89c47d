//! RST runtime: limits with anti-windup, bumpless start, reference preview, live setpoints.

use hil_common::ReferenceSchedule;
use hil_common::scenario::{LawKind, Limits, ModelSpec, ReferenceSpec, Step};
use hil_controller::design::design_uhpc;
use hil_controller::design::gpc::design_gpc;
use hil_controller::poly::Poly;
use hil_controller::rst_runtime::RstRuntime;
use hil_controller::{Carma, Controller, RstLaw};

/// First-order plant y(k) = 0.9 y(k−1) + 0.1 u(k−1): static gain 1.
fn first_order() -> Carma {
    Carma::from_spec(&ModelSpec {
        a: vec![1.0, -0.9],
        b: vec![0.1],
        c: vec![1.0],
        d: 1,
        incremental: true,
    })
    .unwrap()
}

/// Closed loop of `law` on the linear model's plant; returns (y, u) per tick.
fn run(
    model: &Carma,
    law: &RstLaw,
    limits: Limits,
    refs: &dyn Fn(i64) -> f64,
    n: u64,
) -> Vec<(f64, f64)> {
    let mut rt = RstRuntime::new(law, limits, 0.0);
    let mut y_hist = [0.0; 4];
    let mut u_hist = [0.0; 4];
    let mut out = Vec::new();
    for k in 0..n {
        // A y = q^-1 B u
        let mut y = 0.0;
        for i in 1..model.a.len() {
            y -= model.a.coeff(i) * y_hist[i - 1];
        }
        for (i, u) in u_hist.iter().enumerate().take(model.b.len()) {
            y += model.b.coeff(i) * u;
        }
        let it = rt.step(k, y, refs);
        y_hist.rotate_right(1);
        y_hist[0] = y;
        u_hist.rotate_right(1);
        u_hist[0] = it.u;
        out.push((y, it.u));
    }
    out
}

#[test]
fn every_law_tracks_offset_free_on_its_design_model() {
    let m = first_order();
    let laws = [
        design_uhpc(&m, 5, 0.5, LawKind::Uhpc).unwrap(),
        design_uhpc(&m, 1, 0.1, LawKind::Gmv).unwrap(),
        design_gpc(&m, 10, 10, 0.1).unwrap(),
    ];
    for law in &laws {
        let tr = run(
            &m,
            law,
            Limits::default(),
            &|k| if k < 100 { 1.0 } else { -0.5 },
            300,
        );
        assert!(
            (tr[85].0 - 1.0).abs() < 1e-3,
            "{:?}: y(85) = {}",
            law.law,
            tr[85].0
        );
        assert!(
            (tr[299].0 + 0.5).abs() < 1e-6,
            "{:?}: y(299) = {}",
            law.law,
            tr[299].0
        );
    }
}

#[test]
fn saturation_never_winds_up_the_integrator() {
    let m = first_order();
    let law = design_uhpc(&m, 3, 0.2, LawKind::Uhpc).unwrap();
    let limits = Limits {
        u_min: Some(-0.5),
        u_max: Some(0.5),
        du_max: None,
    };
    // y_r = 1 needs u = 1: unreachable for 200 ticks; then y_r = 0.2 (u = 0.2) is reachable.
    let refs = |k: i64| if k < 200 { 1.0 } else { 0.2 };
    let tr = run(&m, &law, limits, &refs, 400);
    assert!(tr.iter().all(|&(_, u)| (-0.5..=0.5).contains(&u)));
    assert_eq!(
        tr[150].1, 0.5,
        "saturated while the reference is out of reach"
    );
    // With anti-windup the output leaves the limit as soon as the reference comes back in reach.
    let release = (199..400usize).find(|&k| tr[k].1 < 0.5).unwrap() as i64;
    assert!(release <= 201, "left saturation at k = {release}");
    assert!((tr[399].0 - 0.2).abs() < 1e-6);

    // The same law with a naive memory (the unclamped Δu) stays stuck at the limit far longer:
    // the test above could fail.
    let (r0, r1) = (law.r.coeff(0), law.r.coeff(1));
    let (mut y, mut u, mut du_mem, mut u_law, mut y1) = (0.0, 0.0, 0.0f64, 0.0f64, 0.0);
    let mut naive_release = None;
    for k in 0..400i64 {
        y = 0.9 * y + 0.1 * u;
        let t: f64 = law
            .t
            .coeffs()
            .iter()
            .enumerate()
            .map(|(i, c)| c * refs(k + 1 - i as i64))
            .sum();
        let s = law.s.coeff(0) * y + law.s.coeff(1) * y1;
        let du = (t - s - r1 * du_mem) / r0;
        du_mem = du;
        u_law += du;
        u = u_law.clamp(-0.5, 0.5);
        y1 = y;
        if k >= 200 && u < 0.5 && naive_release.is_none() {
            naive_release = Some(k);
        }
    }
    assert!(
        naive_release.unwrap_or(400) > release + 20,
        "naive {naive_release:?} vs {release}"
    );
}

#[test]
fn rate_limit_bounds_every_increment() {
    let m = first_order();
    let law = design_uhpc(&m, 2, 0.05, LawKind::Uhpc).unwrap();
    let limits = Limits {
        u_min: None,
        u_max: None,
        du_max: Some(0.05),
    };
    let tr = run(&m, &law, limits, &|k| if k < 100 { 1.0 } else { -1.0 }, 400);
    for w in tr.windows(2) {
        assert!((w[1].1 - w[0].1).abs() <= 0.05 + 1e-15);
    }
    assert!(
        (tr[399].0 + 1.0).abs() < 1e-3,
        "still tracks: {}",
        tr[399].0
    );
}

#[test]
fn bumpless_start_from_an_operating_point() {
    // At rest on the setpoint: y0 = y_r = 2 with the steady input u0 = 2 (gain 1).
    let m = first_order();
    for law in [
        design_uhpc(&m, 8, 1.0, LawKind::Uhpc).unwrap(),
        design_gpc(&m, 8, 8, 1.0).unwrap(),
    ] {
        let mut rt = RstRuntime::new(&law, Limits::default(), 2.0).with_initial_output(2.0);
        let it = rt.step(0, 2.0, |_| 2.0);
        assert!(it.du.abs() < 1e-12, "{:?}: Δu(0) = {}", law.law, it.du);
        assert!((it.u - 2.0).abs() < 1e-12);
    }
}

fn schedule(step_at: f64, ts: f64) -> ReferenceSchedule {
    ReferenceSchedule::new(
        &ReferenceSpec {
            steps: vec![
                Step { t: 0.0, value: 0.0 },
                Step {
                    t: step_at,
                    value: 1.0,
                },
            ],
        },
        ts,
    )
}

#[test]
fn uhpc_previews_d_samples_and_gpc_ny_samples() {
    let m = Carma::paper();
    let step_k = 100u64;
    let first_move = |law: RstLaw| {
        let mut c = Controller::new(
            law,
            Limits::default(),
            0.0,
            schedule(step_k as f64 * 0.3, 0.3),
        );
        (0..200).find(|&k| c.step(k, 0.0).du.abs() > 1e-12).unwrap()
    };
    assert_eq!(
        first_move(design_uhpc(&m, 18, 10.0, LawKind::Uhpc).unwrap()),
        step_k - 1
    );
    assert_eq!(
        first_move(design_gpc(&m.with_unit_c(), 18, 18, 10.0).unwrap()),
        step_k - 18
    );
}

#[test]
fn a_live_setpoint_holds_from_the_next_iteration() {
    let m = first_order();
    let law = design_uhpc(&m, 4, 0.5, LawKind::Uhpc).unwrap();
    let mut c = Controller::new(
        law,
        Limits::default(),
        0.0,
        ReferenceSchedule::constant(1.0),
    );
    assert_eq!(c.step(0, 0.0).y_r, 1.0);
    c.set_setpoint(3.5, false);
    for k in 1..5 {
        assert_eq!(c.step(k, 0.0).y_r, 3.5);
    }
}

#[test]
fn a_live_setpoint_holds_until_the_next_scheduled_step_or_for_good() {
    let m = first_order();
    let law = design_uhpc(&m, 4, 0.5, LawKind::Uhpc).unwrap();
    let schedule = hil_common::scenario::ReferenceSchedule::new(
        &hil_common::scenario::ReferenceSpec::default(),
        0.3,
    );
    for (hold, after) in [(false, 3.0), (true, 2.5)] {
        let mut c = Controller::new(law.clone(), Limits::default(), 0.0, schedule.clone());
        c.step(0, 0.0);
        c.set_setpoint(2.5, hold);
        let first = c.step(10, 0.0);
        assert!(c.setpoint_applied());
        assert_eq!(first.y_r, 2.5);
        assert_eq!(c.step(499, 0.0).y_r, 2.5);
        assert!(!c.setpoint_applied());
        // The scheduled step at 150 s (k = 500): back on the schedule, or still 2.5.
        assert_eq!(c.step(500, 0.0).y_r, after, "hold = {hold}");
        assert_eq!(c.step(1400, 0.0).y_r, if hold { 2.5 } else { 5.0 });
    }
}

#[test]
fn hold_keeps_the_output_and_re_enters_without_a_kick() {
    let m = first_order();
    let law = design_uhpc(&m, 4, 0.5, LawKind::Uhpc).unwrap();
    let mut c = Controller::new(
        law,
        Limits::default(),
        0.0,
        ReferenceSchedule::constant(1.0),
    );
    let mut last = 0.0;
    for k in 0..50 {
        last = c.step(k, 0.5).u;
    }
    let h = c.hold(50);
    assert_eq!((h.u, h.du), (last, 0.0));
    let _ = Poly::one();
}

#[test]
fn resume_from_the_plants_samples_is_exactly_an_uninterrupted_law() {
    // A GPC (R of degree 1, S of degree 2) and a UHPC with limits off, on the paper model.
    let m = Carma::paper();
    for law in [
        design_gpc(&m.with_unit_c(), 18, 18, 10.0).unwrap(),
        design_uhpc(&m, 18, 10.0, LawKind::Uhpc).unwrap(),
    ] {
        let sched = || {
            ReferenceSchedule::new(
                &ReferenceSpec {
                    steps: vec![
                        Step { t: 0.0, value: 1.0 },
                        Step {
                            t: 30.0,
                            value: 2.0,
                        },
                    ],
                },
                0.3,
            )
        };
        let mut a = Controller::new(law.clone(), Limits::default(), 0.0, sched());
        // The plant: first-order stand-in; record (y(k), u_applied(k) = u(k−1)).
        let (mut y, mut u_prev) = (0.0, 0.0);
        let mut samples = Vec::new();
        let mut outs = Vec::new();
        for k in 0..200u64 {
            y = 0.95 * y + 0.05 * u_prev;
            samples.push((y, u_prev));
            let o = a.step(k, y);
            outs.push(o);
            u_prev = o.u;
        }
        // A fresh controller resumed at k = 150 from the last few samples reproduces u(150…).
        let mut b = Controller::new(law.clone(), Limits::default(), 0.0, sched());
        let n = b.memory_len();
        b.resume(&samples[150 - (n - 1)..=150]);
        let ob = b.step(150, samples[150].0);
        assert!(
            (ob.u - outs[150].u).abs() < 1e-12 && (ob.du - outs[150].du).abs() < 1e-12,
            "{:?}: {} vs {}",
            law.law,
            ob.u,
            outs[150].u
        );
        // A cold start at the same point would kick the actuator by its whole level.
        let mut c = Controller::new(law, Limits::default(), 0.0, sched());
        let oc = c.step(150, samples[150].0);
        assert!((oc.u - outs[150].u).abs() > 10.0 * (ob.u - outs[150].u).abs().max(1e-9));
    }
}

#[test]
fn a_held_tick_leaves_the_memory_of_a_plant_that_stood_still() {
    // Hold at tick 50 (bad sample), then step at 51: must equal a law resumed from a history
    // in which tick 50 repeated y(49) and the input did not move.
    let m = Carma::paper();
    let law = design_uhpc(&m, 18, 10.0, LawKind::Uhpc).unwrap();
    let sched = || ReferenceSchedule::constant(1.0);
    let mut a = Controller::new(law.clone(), Limits::default(), 0.0, sched());
    let y = |k: u64| 0.5 + 0.3 * (k as f64 * 0.37).sin();
    let mut hist = Vec::new();
    let mut u_prev = 0.0;
    for k in 0..50u64 {
        hist.push((y(k), u_prev));
        u_prev = a.step(k, y(k)).u;
    }
    let held = a.hold(50);
    assert_eq!(held.u, u_prev);
    hist.push((y(49), u_prev)); // tick 50 as the memory sees it
    hist.push((y(51), u_prev)); // tick 51, about to be answered
    let after = a.step(51, y(51));
    let mut b = Controller::new(law, Limits::default(), 0.0, sched());
    let n = b.memory_len();
    b.resume(&hist[hist.len() - n..]);
    let want = b.step(51, y(51));
    assert!(
        (after.u - want.u).abs() < 1e-12,
        "{} vs {}",
        after.u,
        want.u
    );
}
