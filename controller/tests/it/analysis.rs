//! Section 4 analysis: Bode sensitivity integral, M_S >= 1, the paper's Table 3.

use hil_common::scenario::{LawKind, ModelSpec};
use hil_controller::Carma;
use hil_controller::analysis::analyze;
use hil_controller::design::design_uhpc;
use hil_controller::design::gpc::design_gpc;
use hil_controller::design::pid::{design_pid, gmv_derived_gains};

#[test]
fn bode_integral_holds_and_ms_is_never_below_one() {
    let m = Carma::paper();
    let mut laws = Vec::new();
    for ny in [1usize, 2, 6, 12, 18, 40, 100] {
        for lambda in [0.5, 4.0, 10.0, 25.0] {
            laws.push((
                m.clone(),
                design_uhpc(&m, ny, lambda, LawKind::Uhpc).unwrap(),
            ));
            laws.push((
                m.with_unit_c(),
                design_gpc(&m.with_unit_c(), ny, ny, lambda).unwrap(),
            ));
        }
    }
    laws.push((
        m.clone(),
        design_pid(gmv_derived_gains(&m, 15.0, 0.3).unwrap(), 0.3, 1).unwrap(),
    ));
    let mut checked = 0;
    for (model, law) in &laws {
        let a = analyze(model, law);
        if !a.stable {
            continue;
        }
        checked += 1;
        assert!(
            a.ms >= 1.0,
            "{:?} Ny={} λ={}: M_S = {}",
            law.law,
            law.ny,
            law.lambda,
            a.ms
        );
        assert!(
            (a.bode_integral - a.bode_unstable_poles).abs() < 1e-6,
            "{:?} Ny={} λ={}: integral {} vs {}",
            law.law,
            law.ny,
            law.lambda,
            a.bode_integral,
            a.bode_unstable_poles
        );
        // Eq (31): the margins respect the bounds implied by M_S.
        assert!(a.phase_margin_deg >= a.bounds.pm_from_ms_deg - 1e-6);
        assert!(
            a.gain_margin_db >= a.bounds.gm_from_ms_db - 1e-6,
            "{:?} Ny={} λ={}: GM {} bound {} at {:?}",
            law.law,
            law.ny,
            law.lambda,
            a.gain_margin_db,
            a.bounds.gm_from_ms_db,
            a.gm_omega
        );
    }
    println!("stable loops checked: {checked} of {}", laws.len());
    assert!(checked > 50, "only {checked} stable loops checked");
}

#[test]
fn bode_integral_counts_an_unstable_open_loop_pole() {
    // Plant pole at z = 1.2: the integral must equal ln 1.2 > 0, so M_S > 1 is forced harder.
    let spec = ModelSpec {
        a: vec![1.0, -1.2],
        b: vec![1.0, 0.5],
        c: vec![1.0],
        d: 1,
        incremental: true,
    };
    let m = Carma::from_spec(&spec).unwrap();
    let law = design_uhpc(&m, 3, 0.2, LawKind::Uhpc).unwrap();
    let a = analyze(&m, &law);
    assert!(a.stable, "poles {:?}", a.closed_loop_poles);
    assert!((a.bode_unstable_poles - 1.2f64.ln()).abs() < 1e-9);
    assert!(
        (a.bode_integral - 1.2f64.ln()).abs() < 1e-6,
        "{}",
        a.bode_integral
    );
}

/// The paper's Table 3: (law, Ny, λ, M_T, M_S as printed).
const TABLE_3: [(&str, usize, f64, f64, f64); 6] = [
    ("gpc", 6, 4.0, 1.0364, 0.8039),
    ("uhpc", 6, 4.0, 1.0295, 0.7928),
    ("gpc", 18, 10.0, 1.0000, 0.6667),
    ("uhpc", 18, 10.0, 1.0055, 0.7192),
    ("gpc", 12, 7.0, 1.0073, 0.6928),
    ("uhpc", 12, 7.0, 1.0236, 0.7417),
];

#[test]
fn table_3_ms_is_the_sensitivity_without_the_delay() {
    let m = Carma::paper();
    for (law, ny, lambda, mt_paper, ms_paper) in TABLE_3 {
        let (model, l) = if law == "gpc" {
            (
                m.with_unit_c(),
                design_gpc(&m.with_unit_c(), ny, ny, lambda).unwrap(),
            )
        } else {
            (
                m.clone(),
                design_uhpc(&m, ny, lambda, LawKind::Uhpc).unwrap(),
            )
        };
        let a = analyze(&model, &l);
        // The printed M_S is reproduced to the 4 digits printed by dropping q^-d from B·S ...
        assert!(
            (a.ms_without_delay - ms_paper).abs() < 6e-5,
            "{law} {ny} {lambda}: {} vs {ms_paper}",
            a.ms_without_delay
        );
        // ... while the true M_S of the simulated loop (with the delay) is above 1.
        assert!(
            a.ms > 1.3 && a.ms < 2.01,
            "{law} {ny} {lambda}: true M_S {}",
            a.ms
        );
        // M_T agrees with the printed value to within 0.011 either way.
        assert!(
            (a.mt - mt_paper).abs() < 0.011,
            "{law} {ny} {lambda}: M_T {} vs {mt_paper}",
            a.mt
        );
        assert!(a.stable);
    }
}

#[test]
fn a_phase_crossover_at_nyquist_sets_the_gain_margin() {
    // L(e^{jπ}) is real; for these loops it is negative, so ω = π is a phase crossover and
    // GM = −20 log10 |L(π)| (there M_S peaks too, so GM equals the bound of eq 31 exactly).
    let m = Carma::paper();
    for (ny, lambda) in [(18usize, 10.0), (6, 4.0), (12, 7.0)] {
        let law = design_uhpc(&m, ny, lambda, LawKind::Uhpc).unwrap();
        let a = analyze(&m, &law);
        let l = hil_controller::analysis::ClosedLoop::new(&m, &law)
            .at(std::f64::consts::PI)
            .l;
        assert!(l.re < 0.0, "L(π) = {l}");
        let want = -20.0 * l.norm().log10();
        assert!(
            (a.gain_margin_db - want).abs() < 1e-9,
            "Ny={ny}: GM {} vs {want}",
            a.gain_margin_db
        );
        assert!((a.gm_omega.unwrap() - std::f64::consts::PI).abs() < 1e-9);
        assert!(
            (a.gain_margin_db - a.bounds.gm_from_ms_db).abs() < 1e-3,
            "{} vs {}",
            a.gain_margin_db,
            a.bounds.gm_from_ms_db
        );
    }
}
