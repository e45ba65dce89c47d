//! The open loop without a stack: a record made by the controller's own loop on the
//! emulator, replayed into the same loop (identical), into a retuned one (different), with a
//! live setpoint recorded after the command that used it, and at a pace.

use std::convert::Infallible;

use hil_common::Scenario;
use hil_common::clock::ManualClock;
use hil_common::samples::{SensorSample, Setpoint, sensor_flags, setpoint_hold};
use hil_controller::Controller;
use hil_monitor::record::{Record, Sample};
use hil_plant::{Emulator, PlantBackend};

use super::in_process::InProcess;
use super::*;

const FIG4: &str = include_str!(concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../scenarios/fig4.toml"
));

/// Fig 4's scenario with `samples` ticks and `lambda`.
fn scenario(samples: u64, lambda: f64) -> Scenario {
    let text = FIG4
        .replace("samples = 2000", &format!("samples = {samples}"))
        .replace("lambda = 10.0", &format!("lambda = {lambda:?}"));
    Scenario::from_toml_str(&text, "fig4.toml").unwrap()
}

/// A closed-loop run of `sc` on the emulator through the controller's loop, recorded as the
/// monitor would: sensor k, then command k (1 µs apart); a live setpoint `sp` = (tick,
/// value) is handed over before sensor k and recorded after command k.
fn recorded_run(sc: &Scenario, sp: Option<(u64, f64)>) -> Vec<Record> {
    let mut cut = InProcess::new(Controller::from_scenario(sc).unwrap());
    let mut plant = Emulator::from_scenario(sc);
    let mut u = sc.plant.u0;
    let mut out = Vec::new();
    let mut t = 1_000_000;
    let mut rec = |sample| {
        t += 1_000;
        out.push(Record {
            t_recv_ns: t,
            sample,
        });
    };
    for k in 0..sc.samples {
        let m = plant.tick(k, u).unwrap();
        let s = SensorSample {
            seq: k,
            k,
            y: m.y,
            u_applied: m.u_applied,
            flags: if k + 1 == sc.samples {
                sensor_flags::END_OF_RUN
            } else {
                0
            },
            ..Default::default()
        };
        let live = sp.filter(|&(at, _)| at == k).map(|(_, value)| Setpoint {
            value,
            hold: setpoint_hold::FOR_GOOD,
            ..Default::default()
        });
        if let Some(sp) = live {
            cut.setpoint(sp).unwrap();
        }
        rec(Sample::Sensor(s));
        let c = cut.answer(s).unwrap();
        rec(Sample::Command(c));
        if let Some(sp) = live {
            rec(Sample::Setpoint(sp));
        }
        u = c.u;
    }
    out
}

fn ok(r: &[Record]) -> impl Iterator<Item = Result<Record, Infallible>> + '_ {
    r.iter().copied().map(Ok)
}

/// The record replayed into `sc`'s controller in lockstep: the summary and `commands.csv`.
fn replay_into(record: &[Record], sc: &Scenario) -> (Replayed, Summary, String) {
    let schedule = SetpointSchedule::from_records(ok(record)).unwrap();
    let mut cut = InProcess::new(Controller::from_scenario(sc).unwrap());
    let mut csv = Vec::new();
    let mut cmp = Comparison::new(&mut csv, 0.0).unwrap();
    let clock = ManualClock::new(0);
    let done = open_loop(ok(record), &schedule, &mut cut, &clock, None, &mut cmp).unwrap();
    let sum = cmp.finish().unwrap();
    (done, sum, String::from_utf8(csv).unwrap())
}

#[test]
fn the_same_controller_answers_every_recorded_sample_with_the_recorded_command() {
    let sc = scenario(600, 10.0);
    let record = recorded_run(&sc, None);
    let (done, s, csv) = replay_into(&record, &sc);
    assert_eq!(done.sensor_samples, 600);
    assert_eq!((s.compared, s.identical, s.beyond_tolerance), (600, 600, 0));
    assert_eq!((s.max_abs_u_diff, s.rms_u_diff), (0.0, 0.0));
    assert_eq!(s.first_k_beyond_tolerance, None);
    assert_eq!(csv.lines().count(), 601);
    assert!(csv.lines().skip(1).all(|l| l.ends_with(",0.0")), "u_diff 0");
}

#[test]
fn a_retuned_controller_differs_and_the_first_difference_is_reported() {
    let record = recorded_run(&scenario(600, 10.0), None);
    let (_, s, _) = replay_into(&record, &scenario(600, 5.0));
    assert_eq!(s.compared, 600);
    assert!(s.beyond_tolerance > 0 && s.max_abs_u_diff > 0.0, "{s:?}");
    assert!(
        s.rms_u_diff > 0.0 && s.rms_u_diff <= s.max_abs_u_diff,
        "{s:?}"
    );
    let first = s.first_k_beyond_tolerance.unwrap();
    assert!(first < 600, "{s:?}");
    assert_eq!(s.y_r_differs, 0, "same reference");
}

#[test]
fn a_live_setpoint_is_sent_at_the_tick_it_was_used_even_when_recorded_after() {
    let sc = scenario(300, 10.0);
    let record = recorded_run(&sc, Some((120, 2.0)));
    let (done, s, _) = replay_into(&record, &sc);
    assert_eq!(done.setpoints, 1);
    assert_eq!((s.compared, s.beyond_tolerance, s.y_r_differs), (300, 0, 0));
    // Sent in record order instead (after the command): one tick late, and y_r shows it.
    let mut cut = InProcess::new(Controller::from_scenario(&sc).unwrap());
    let mut cmp = Comparison::new(Vec::new(), 0.0).unwrap();
    for r in &record {
        match r.sample {
            Sample::Sensor(x) => {
                let c = cut.answer(x).unwrap();
                cmp.answered(&x, &c).unwrap();
            }
            Sample::Command(c) => cmp.recorded(&c).unwrap(),
            Sample::Setpoint(sp) => cut.setpoint(sp).unwrap(),
            Sample::Stats(_) => {}
        }
    }
    let s = cmp.finish().unwrap();
    assert_eq!(s.first_k_y_r_differs, Some(120), "{s:?}");
}

#[test]
fn a_paced_replay_waits_for_the_recorded_offsets_and_a_gap_is_counted() {
    let sc = scenario(50, 10.0);
    let mut record = recorded_run(&sc, None);
    // The monitor lost sensor sample 10 (its command stays in the record).
    record.retain(|r| !matches!(r.sample, Sample::Sensor(s) if s.k == 10));
    let schedule = SetpointSchedule::from_records(ok(&record)).unwrap();
    let mut cut = InProcess::new(Controller::from_scenario(&sc).unwrap());
    let mut cmp = Comparison::new(Vec::new(), 0.0).unwrap();
    let clock = ManualClock::new(500);
    let done = open_loop(
        ok(&record),
        &schedule,
        &mut cut,
        &clock,
        Some(2.0),
        &mut cmp,
    )
    .unwrap();
    assert_eq!((done.sensor_samples, done.sensor_gaps), (49, 1));
    let first = record.first().unwrap().t_recv_ns;
    let last_sensor = record
        .iter()
        .rev()
        .find(|r| matches!(r.sample, Sample::Sensor(_)))
        .unwrap()
        .t_recv_ns;
    assert_eq!(clock.now_ns(), 500 + (last_sensor - first) / 2);
    let s = cmp.finish().unwrap();
    assert_eq!((s.compared, s.not_replayed), (49, 1));
}

#[test]
fn a_break_in_the_record_stops_the_replay_after_what_was_compared() {
    let sc = scenario(20, 10.0);
    let record = recorded_run(&sc, None);
    #[derive(Debug, thiserror::Error)]
    #[error("cut at byte 99")]
    struct Cut;
    let items: Vec<Result<Record, Cut>> = record[..10]
        .iter()
        .copied()
        .map(Ok)
        .chain([Err(Cut)])
        .collect();
    let mut cut = InProcess::new(Controller::from_scenario(&sc).unwrap());
    let mut cmp = Comparison::new(Vec::new(), 0.0).unwrap();
    let e = open_loop(
        items,
        &SetpointSchedule::default(),
        &mut cut,
        &ManualClock::new(0),
        None,
        &mut cmp,
    )
    .unwrap_err();
    assert_eq!(
        e.to_string(),
        "the record breaks after 5 sensor samples: cut at byte 99"
    );
}
