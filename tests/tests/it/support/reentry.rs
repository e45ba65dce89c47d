//! The bumpless re-entry of a restarted controller, checked from a run's `samples.bin`:
//! shared by the one-host and the cross-host restart tests (`crate::support::reentry`).

use std::collections::BTreeMap;
use std::path::Path;

use hil_common::Scenario;
use hil_common::samples::{ActuatorCommand, SensorSample, sensor_flags};
use hil_controller::Controller;
use hil_monitor::record::{Sample, read_file};

/// The sensor samples of the run recorded in `run_dir`, in the order received.
pub fn sensors(run_dir: &Path) -> Vec<SensorSample> {
    read_file(&run_dir.join("samples.bin"))
        .unwrap()
        .iter()
        .filter_map(|r| match r.sample {
            Sample::Sensor(s) => Some(s),
            _ => None,
        })
        .collect()
}

/// Check the run recorded in `run_dir` (scenario `scenario`, plant watchdog safe value
/// `safe_value`): samples were flagged SAFE_STATE with the safe value applied during the
/// outage; the first command of the restarted publisher equals that of a law resumed from
/// the plant's history (to round-off), and its jump is no larger than the largest increment
/// the same law makes in normal operation (no kick of its own). Whether the loop settled
/// again by the end is the caller's to check (it depends on how loaded the host is).
pub fn check(run_dir: &Path, scenario: &Path, safe_value: f64) {
    let recs = read_file(&run_dir.join("samples.bin")).unwrap();
    let mut sensors: BTreeMap<u64, SensorSample> = BTreeMap::new();
    let mut cmds: Vec<ActuatorCommand> = Vec::new();
    for rec in &recs {
        match rec.sample {
            Sample::Sensor(s) => {
                sensors.insert(s.k, s);
            }
            Sample::Command(c) => cmds.push(c),
            _ => {}
        }
    }
    let safe: Vec<_> = sensors
        .values()
        .filter(|s| s.flags & sensor_flags::SAFE_STATE != 0)
        .collect();
    assert!(!safe.is_empty(), "samples flagged SAFE_STATE");
    assert!(
        safe.iter().all(|s| s.u_applied == safe_value),
        "the safe value was applied"
    );
    let restart = cmds
        .windows(2)
        .position(|w| w[1].seq < w[0].seq)
        .expect("a restarted publisher")
        + 1;
    let first = cmds[restart];
    let k_re = first.k;
    let sc = Scenario::from_file(scenario).unwrap();
    let mut fresh = Controller::from_scenario(&sc).unwrap();
    let n = fresh.memory_len() as u64;
    let history: Vec<(f64, f64)> = (k_re + 1 - n..=k_re)
        .map(|k| (sensors[&k].y, sensors[&k].u_applied))
        .collect();
    // Bound 1: the process did exactly the bumpless re-entry: its command equals that of a
    // law resumed from the plant's history, to round-off.
    fresh.resume(&history);
    let want = fresh.step(k_re, sensors[&k_re].y);
    assert!(
        (first.u - want.u).abs() < 1e-9,
        "u(k_re) = {} vs resumed law {}",
        first.u,
        want.u
    );
    // Bound 2: the jump at re-entry is no larger than the largest increment the same law
    // makes in normal operation of the same scenario (offline): no kick of its own.
    let applied = sensors[&k_re].u_applied;
    let jump = (first.u - applied).abs();
    let normal = hil_launch::offline_sim::simulate(&sc).unwrap();
    let max_du = normal.rows.iter().map(|r| r.du.abs()).fold(0.0, f64::max);
    assert!(
        jump <= max_du,
        "re-entry jump {jump} vs the law's largest increment {max_du}"
    );
}
