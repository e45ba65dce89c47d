//! Identification on the CSTR emulator, and a UHPC designed from the identified model.

use hil_common::Scenario;
use hil_common::scenario::ExcitationSpec;
use hil_controller::ident::Orders;
use hil_controller::ident::els::ElsOptions;
use hil_launch::ident_experiment::{experiments, fit};
use hil_launch::offline_sim::simulate;

fn base() -> Scenario {
    // A stabilizing UHPC through the paper's operating range, 1400 samples as in section 5.
    Scenario::from_toml_str("samples = 1400\n[controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10.0\n[reference]\nsteps = [{ t = 0.0, value = 1.0 }, { t = 140.0, value = 3.0 }, { t = 280.0, value = 5.0 }]\n[[events]]\nkind = \"noise\"\nt = 0.0\nvariance = 0.005\n", "ident.toml").unwrap()
}

#[test]
fn cstr_model_validates_and_controls_the_emulator() {
    let x = ExcitationSpec {
        amplitude: 0.2,
        hold: 4,
        seed: 3,
        open_loop: false,
        offset: None,
    };
    let (est, val) = experiments(&base(), x).unwrap();
    let rep = fit(
        &est,
        &val,
        Orders {
            na: 2,
            nb: 1,
            nc: 2,
            d: 1,
        },
        ElsOptions::default(),
    )
    .unwrap();
    println!(
        "A = {:?}\nB = {:?}\nC = {:?}\nR² pred = {:.4}, sim = {:.4}, warnings {:?}",
        rep.a, rep.b, rep.c, rep.r2_prediction, rep.r2_simulation, rep.warnings
    );
    assert!(rep.r2_prediction >= 0.95, "R² = {}", rep.r2_prediction);
    assert!(
        rep.roots_c.iter().all(|[a, b]| a * a + b * b < 1.0),
        "C must be stable: {:?}",
        rep.roots_c
    );

    // A UHPC designed from the identified model takes the emulator through a setpoint step.
    let mut sc = Scenario::from_toml_str(
        "samples = 1000\n[controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10.0\n[reference]\nsteps = [{ t = 0.0, value = 1.0 }, { t = 150.0, value = 1.5 }]\n",
        "step.toml",
    )
    .unwrap();
    sc.model = rep.model_spec();
    let r = simulate(&sc).unwrap();
    assert!(r.diverged_at_s.is_none());
    assert!(
        (r.rows[499].y - 1.0).abs() < 0.01,
        "y(499) = {}",
        r.rows[499].y
    );
    assert!(
        (r.rows[999].y - 1.5).abs() < 0.01,
        "y(999) = {}",
        r.rows[999].y
    );
}
