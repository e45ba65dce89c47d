//! The configuration files: scenario, launch file, model file, Modbus map. Each body
//! takes the bytes as the file's text (any bytes that are not UTF-8 are refused by the
//! reader before parsing, as `std::fs::read_to_string` does).

use std::path::Path;

use hil_common::Scenario;
use hil_common::launchfile::LaunchFile;
use hil_common::modbus_map::ModbusSpec;
use hil_common::scenario::ModelSpec;
use hil_controller::indices::IndexAccumulator;
use hil_plant::field::actuator::Actuator;
use hil_plant::{Emulator, PlantBackend};

/// Ticks of the emulator a fuzzed scenario runs (its sub-steps, events and noise).
const TICKS: u64 = 3;

/// A scenario file: parse and validate; when accepted, build what the processes build from
/// a scenario without designing its law (the monitor's index accumulator, the reference
/// schedule, the emulator and a few of its ticks).
pub fn scenario(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(sc) = Scenario::from_toml_str(text, "fuzz.toml") else {
        return;
    };
    let schedule = sc.reference_schedule();
    let _ = schedule.at(0);
    let _ = schedule.next_step_after(0);
    let _ = sc.time_of(sc.samples);
    let _ = IndexAccumulator::new(hil_controller::phi_params(&sc));
    // The built-in CSTR only: Emulator::from_scenario refuses an FMU or a CARMA plant (their
    // files are not read here).
    if sc.plant.kind.is_builtin_cstr() {
        let mut plant = Emulator::from_scenario(&sc);
        for k in 0..TICKS.min(sc.samples) {
            if plant.tick(k, sc.plant.u0).is_err() {
                break;
            }
        }
    }
}

/// A launch file: parse and validate (relative paths against a directory that does not
/// exist: nothing is read from it).
pub fn launch(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(l) = LaunchFile::from_toml_str(text, "fuzz.toml", Path::new("/nonexistent")) {
        assert!(!l.processes.is_empty(), "a launch file without processes");
    }
}

/// A model file of `hil design --model`: parse and validate, then the design's own checks
/// of the model (orders, delay, C's roots).
pub fn model(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(spec) = ModelSpec::from_model_file_str(text, "fuzz.toml") {
        let _ = hil_controller::Carma::from_spec(&spec);
    }
}

/// A Modbus register map: parse and validate; when accepted, the actuator guard built from
/// it never sends a value outside [u_min, u_max] (for the limits, their midpoint, ±∞, NaN).
pub fn modbus_map(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(m) = ModbusSpec::from_toml_str(text, "fuzz.toml") else {
        return;
    };
    let mid = m.u_min + (m.u_max - m.u_min) / 2.0;
    let Ok(mut act) = Actuator::new(m.u, m.u_min, m.u_max, mid) else {
        return;
    };
    for u in [
        m.u_min,
        m.u_max,
        mid,
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::NAN,
    ] {
        let p = act.prepare(u);
        let v = p.value;
        assert!(
            (m.u_min..=m.u_max).contains(&v),
            "command {u} sent as {v}, outside [{}, {}]",
            m.u_min,
            m.u_max
        );
    }
}
