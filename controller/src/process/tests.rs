//! The controller loop against a scripted plant on a manual clock: no iceoryx2.

use std::cell::RefCell;
use std::rc::Rc;

use hil_common::Scenario;
use hil_common::clock::{Clock, ManualClock};
use hil_common::samples::{
    ActuatorCommand, SensorSample, Setpoint, Stats, command_flags, quality, sensor_flags,
};
use hil_common::transport::TransportError;

use super::*;
use crate::Controller;

#[derive(Default)]
struct Bus {
    /// Batches of samples, one per wake-up.
    batches: Vec<Vec<SensorSample>>,
    setpoints: Vec<Setpoint>,
    commands: Vec<ActuatorCommand>,
    stats: Vec<Stats>,
    log: Vec<String>,
    waits: u64,
}

#[derive(Clone)]
struct Fake(Rc<RefCell<Bus>>, ManualClock);

impl SensorSource for Fake {
    fn wait(&mut self, timeout_ns: u64) -> Result<(), TransportError> {
        self.0.borrow_mut().waits += 1;
        self.1.advance(timeout_ns.min(1_000));
        Ok(())
    }
    fn consume_notifications(&mut self) -> Result<(), TransportError> {
        Ok(())
    }
    fn drain_samples(&mut self, out: &mut Vec<SensorSample>) -> Result<(), TransportError> {
        let mut b = self.0.borrow_mut();
        if !b.batches.is_empty() {
            out.extend(b.batches.remove(0));
        }
        Ok(())
    }
    fn drain_setpoints(&mut self, out: &mut Vec<Setpoint>) -> Result<(), TransportError> {
        out.append(&mut self.0.borrow_mut().setpoints);
        Ok(())
    }
}

impl CommandSink for Fake {
    fn publish(&mut self, c: ActuatorCommand) -> Result<(), TransportError> {
        self.0.borrow_mut().commands.push(c);
        Ok(())
    }
    fn publish_stats(&mut self, s: Stats) -> Result<(), TransportError> {
        self.0.borrow_mut().stats.push(s);
        Ok(())
    }
    fn log(&mut self, line: &str) {
        self.0.borrow_mut().log.push(line.into());
    }
}

fn scenario() -> Scenario {
    Scenario::from_toml_str(
        "samples = 40\n[controller]\nlaw = \"uhpc\"\nny = 6\nlambda = 4.0\n",
        "test",
    )
    .unwrap()
}

/// Sample k; its `u_applied` is NaN ("not reported", ignored by the law) unless a test
/// sets it.
fn sample(k: u64, y: f64) -> SensorSample {
    SensorSample {
        seq: k,
        k,
        y,
        u_applied: f64::NAN,
        t_sched_ns: 1_000_000 * (k + 1),
        ..Default::default()
    }
}

fn run(batches: Vec<Vec<SensorSample>>, setpoints: Vec<Setpoint>) -> (Outcome, Bus, Counters) {
    let clock = ManualClock::new(0);
    let bus = Fake(
        Rc::new(RefCell::new(Bus {
            batches,
            setpoints,
            ..Default::default()
        })),
        clock.clone(),
    );
    let probe = bus.clone();
    // Stop once every batch was taken (a stack would send END_OF_RUN).
    let stop = Box::new(move || probe.0.borrow().batches.is_empty());
    let ctl = Controller::from_scenario(&scenario()).unwrap();
    let mut lp = ControlLoop::new(ctl, Wake::Event, 0, bus.clone(), bus.clone(), clock, stop);
    let outcome = lp.run().unwrap();
    let counters = lp.counters();
    drop(lp);
    let b = std::mem::take(&mut *bus.0.borrow_mut());
    (outcome, b, counters)
}

#[test]
fn every_sample_is_answered_as_the_offline_law_would() {
    let ys: Vec<f64> = (0..10).map(|k| 0.1 * k as f64).collect();
    let batches = ys
        .iter()
        .enumerate()
        .map(|(k, y)| vec![sample(k as u64, *y)])
        .collect();
    let (outcome, bus, c) = run(batches, vec![]);
    assert_eq!(outcome, Outcome::Stopped);
    assert_eq!(c.iterations, 10);
    let mut offline = Controller::from_scenario(&scenario()).unwrap();
    for (k, y) in ys.iter().enumerate() {
        let want = offline.step(k as u64, *y);
        let got = bus.commands[k];
        assert_eq!(
            (got.k, got.u, got.du, got.y_r),
            (k as u64, want.u, want.du, want.y_r)
        );
        assert!(got.t_send_ns >= got.t_recv_ns);
    }
    assert_eq!(bus.stats.last().unwrap().final_sample, 1);
}

#[test]
fn a_bad_sample_is_held_and_counted_not_fed_to_the_law() {
    let mut bad = sample(2, f64::NAN);
    bad.quality = quality::GOOD;
    let mut unreadable = sample(3, 0.4);
    unreadable.quality = quality::BAD_READ;
    let batches = vec![
        vec![sample(0, 0.0)],
        vec![sample(1, 0.1)],
        vec![bad],
        vec![unreadable],
    ];
    let (_, bus, c) = run(batches, vec![]);
    assert_eq!(c.rejected_inputs, 2);
    assert_eq!(
        bus.commands[2].flags & command_flags::HELD,
        command_flags::HELD
    );
    assert_eq!(bus.commands[3].u, bus.commands[1].u, "held");
}

#[test]
fn end_of_run_ends_the_loop_and_gaps_count_as_lost() {
    let mut last = sample(5, 0.2);
    last.flags = sensor_flags::END_OF_RUN;
    let batches = vec![
        vec![sample(0, 0.0)],
        vec![sample(3, 0.1)],
        vec![last],
        vec![sample(6, 0.0)],
    ];
    let clock = ManualClock::new(0);
    let bus = Fake(
        Rc::new(RefCell::new(Bus {
            batches,
            ..Default::default()
        })),
        clock.clone(),
    );
    let ctl = Controller::from_scenario(&scenario()).unwrap();
    let mut lp = ControlLoop::new(
        ctl,
        Wake::Event,
        0,
        bus.clone(),
        bus.clone(),
        clock,
        Box::new(|| false),
    );
    assert_eq!(lp.run().unwrap(), Outcome::EndOfRun);
    assert_eq!(lp.counters().lost_inputs, 3, "seq 1, 2 and 4 missing");
}

#[test]
fn a_restarted_controller_re_enters_bumplessly_from_the_history() {
    // The plant is at tick 8; the history holds ticks 4..=8 with the u it applied.
    let mut reference = Controller::from_scenario(&scenario()).unwrap();
    let mut history = Vec::new();
    let mut u_prev = 0.0;
    for k in 0..=8u64 {
        let y = 0.05 * k as f64;
        let mut s = sample(k, y);
        s.u_applied = u_prev;
        history.push(s);
        u_prev = reference.step(k, y).u;
    }
    let mut resumed = Controller::from_scenario(&scenario()).unwrap();
    resumed.resume(
        &history[4..]
            .iter()
            .map(|s| (s.y, s.u_applied))
            .collect::<Vec<_>>(),
    );
    let want = resumed.step(8, history[8].y);
    let (_, bus, c) = run(vec![history[4..].to_vec()], vec![]);
    assert_eq!(c.iterations, 1, "only the newest sample is answered");
    assert_eq!(bus.commands[0].k, 8);
    assert_eq!(bus.commands[0].u, want.u);
    assert!(bus.log[0].contains("re-entering at tick 8 from 5 samples"));
}

#[test]
fn a_first_controller_late_to_its_first_samples_answers_every_tick_from_0() {
    // The plant published ticks 0..=2 before the controller first looked, holding its
    // output at 1 and 2 for want of a command: nobody answered them.
    let ys = [0.0, 0.02, 0.05, 0.09];
    let mut first: Vec<SensorSample> = ys[..3]
        .iter()
        .enumerate()
        .map(|(k, y)| sample(k as u64, *y))
        .collect();
    for s in &mut first[1..] {
        s.flags |= sensor_flags::DEADLINE_MISSED;
    }
    let (_, bus, c) = run(vec![first, vec![sample(3, ys[3])]], vec![]);
    assert_eq!(c.iterations, 4, "every tick answered");
    let mut offline = Controller::from_scenario(&scenario()).unwrap();
    for (k, y) in ys.iter().enumerate() {
        let want = offline.step(k as u64, *y);
        assert_eq!(
            (bus.commands[k].k, bus.commands[k].u),
            (k as u64, want.u),
            "the law runs from the start of the run"
        );
    }
    assert!(
        bus.log[0].contains("started late: the plant is at tick 2"),
        "{:?}",
        bus.log
    );
    // Once a command reached the plant (tick 2 not flagged), ticks 0..=2 are a restart's
    // history: only the newest is answered.
    let mut answered: Vec<SensorSample> = ys[..3]
        .iter()
        .enumerate()
        .map(|(k, y)| sample(k as u64, *y))
        .collect();
    answered[1].flags |= sensor_flags::DEADLINE_MISSED;
    let (_, bus, c) = run(vec![answered], vec![]);
    assert_eq!(c.iterations, 1);
    assert!(
        bus.log[0].contains("re-entering at tick 2"),
        "{:?}",
        bus.log
    );
}

#[test]
fn a_setpoint_applies_from_the_next_iteration_and_nan_is_rejected() {
    let batches = vec![vec![sample(0, 0.0)], vec![sample(1, 0.0)]];
    let sp = |v| Setpoint {
        value: v,
        ..Default::default()
    };
    let (_, bus, c) = run(batches, vec![sp(f64::NAN), sp(2.5)]);
    assert_eq!(c.rejected_inputs, 1);
    assert_eq!(bus.commands[0].y_r, 2.5);
    // The refusal travels on the next command, once.
    assert_ne!(bus.commands[0].flags & command_flags::SETPOINT_REFUSED, 0);
    assert_eq!(bus.commands[1].flags & command_flags::SETPOINT_REFUSED, 0);
}

#[test]
fn a_setpoint_outside_the_plants_range_is_refused_and_said_so_on_the_next_command() {
    // The built-in CSTR's default setpoint range is [0, 6]: 50 (a typo for 5.0) is refused.
    let batches = vec![vec![sample(0, 0.0)], vec![sample(1, 0.0)]];
    let sp = Setpoint {
        value: 50.0,
        ..Default::default()
    };
    let (_, bus, c) = run(batches, vec![sp]);
    assert_eq!(c.rejected_inputs, 1);
    let first = bus.commands[0];
    assert_eq!(
        first.flags & (command_flags::SETPOINT_REFUSED | command_flags::SETPOINT),
        command_flags::SETPOINT_REFUSED
    );
    assert_eq!(first.y_r, 1.0, "the scheduled reference is still tracked");
    assert!(
        bus.log
            .iter()
            .any(|l| l.contains("setpoint 50 refused") && l.contains("[0, 6]")),
        "{:?}",
        bus.log
    );
}

#[test]
fn predictive_sleeps_to_the_margin_then_polls() {
    let clock = ManualClock::new(0);
    let bus = Fake(
        Rc::new(RefCell::new(Bus {
            batches: vec![
                vec![sample(0, 0.0)],
                vec![sample(1, 0.0)],
                vec![],
                vec![sample(2, 0.0)],
            ],
            ..Default::default()
        })),
        clock.clone(),
    );
    let probe = bus.clone();
    let stop = Box::new(move || probe.0.borrow().batches.is_empty());
    let ctl = Controller::from_scenario(&scenario()).unwrap();
    let mut lp = ControlLoop::new(
        ctl,
        Wake::Predictive,
        100_000,
        bus.clone(),
        bus.clone(),
        clock.clone(),
        stop,
    );
    lp.run().unwrap();
    // After samples 0 and 1 (due at 1 ms and 2 ms) the next is due at 3 ms: the loop slept
    // (absolute) to 3 ms − 100 µs instead of waiting on the event.
    assert_eq!(
        bus.0.borrow().waits,
        2,
        "event waits only before the period was known"
    );
    assert!(clock.now_ns() >= 2_900_000);
}

#[test]
fn a_command_the_plant_did_not_apply_is_replaced_in_the_law_memory() {
    // Sample 2 reports that over [t_1, t_2] the plant held u(0) (the command of tick 1 was
    // missed): the law continues from what was applied, as an offline law told so would.
    let ys = [0.0, 0.2, 0.5, 0.7];
    let mut offline = Controller::from_scenario(&scenario()).unwrap();
    let u0 = offline.step(0, ys[0]).u;
    let _u1 = offline.step(1, ys[1]).u;
    offline.note_applied(u0);
    let want2 = offline.step(2, ys[2]);
    offline.note_applied(want2.u);
    let want3 = offline.step(3, ys[3]);
    let mut s: Vec<SensorSample> = ys
        .iter()
        .enumerate()
        .map(|(k, y)| sample(k as u64, *y))
        .collect();
    s[2].u_applied = u0;
    s[3].u_applied = want2.u;
    let (_, bus, _) = run(s.into_iter().map(|x| vec![x]).collect(), vec![]);
    assert_eq!(bus.commands[2].u, want2.u);
    assert_eq!(bus.commands[3].u, want3.u);
    let mut naive = Controller::from_scenario(&scenario()).unwrap();
    for (k, y) in ys.iter().enumerate().take(2) {
        naive.step(k as u64, *y);
    }
    assert_ne!(
        naive.step(2, ys[2]).u,
        want2.u,
        "the correction changes the answer"
    );
}
