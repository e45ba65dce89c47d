//! The plant loop against a scripted controller on a manual clock: no iceoryx2, no sleeping,
//! every tick deterministic.

use std::cell::RefCell;
use std::rc::Rc;

use hil_common::Scenario;
use hil_common::clock::{Clock, ManualClock};
use hil_common::samples::{ActuatorCommand, SensorSample, Stats, sensor_flags};
use hil_common::scenario::{OverrunPolicy, WatchdogSpec};
use hil_common::transport::TransportError;

use super::*;
use crate::{Emulator, PlantBackend};

const T: u64 = 1_000_000;
const GUARD: u64 = 100_000;

/// How the scripted controller answers sample k: after this delay (ns), with this command.
type Script = Box<dyn Fn(&SensorSample) -> Option<(u64, ActuatorCommand)>>;

#[derive(Default)]
struct BusState {
    samples: Vec<SensorSample>,
    stats: Vec<Stats>,
    log: Vec<String>,
    /// Commands and the time they become visible to the plant.
    pending: Vec<(u64, ActuatorCommand)>,
    /// Stall the plant's next sleep by this much when sample k is published.
    stall_at: Option<(u64, u64)>,
    /// Calls of `refresh_connections`, with the time of each.
    refreshes: Vec<u64>,
}

#[derive(Clone)]
struct Bus {
    state: Rc<RefCell<BusState>>,
    clock: ManualClock,
    script: Rc<Script>,
}

impl CommandSource for Bus {
    fn drain(&mut self, out: &mut Vec<ActuatorCommand>) -> Result<(), TransportError> {
        let now = self.clock.now_ns();
        let mut st = self.state.borrow_mut();
        let (ready, later): (Vec<_>, Vec<_>) = st.pending.drain(..).partition(|(t, _)| *t <= now);
        st.pending = later;
        out.extend(ready.into_iter().map(|(_, c)| c));
        Ok(())
    }

    /// Wakes at the first command's arrival or at the timeout.
    fn wait(&mut self, timeout_ns: u64) -> Result<(), TransportError> {
        let now = self.clock.now_ns();
        let first = self.state.borrow().pending.iter().map(|(t, _)| *t).min();
        let until = first.map_or(now + timeout_ns, |t| t.min(now + timeout_ns));
        self.clock.advance_to(until);
        Ok(())
    }
}

impl SensorSink for Bus {
    fn publish(&mut self, s: SensorSample) -> Result<(), TransportError> {
        let mut st = self.state.borrow_mut();
        st.samples.push(s);
        if let Some((delay, mut c)) = (self.script)(&s) {
            c.seq = st.pending.len() as u64 + s.k;
            c.t_send_ns = s.t_pub_ns + delay;
            st.pending.push((s.t_pub_ns + delay, c));
        }
        if let Some((k, stall)) = st.stall_at
            && k == s.k
        {
            self.clock.stall_next_sleep(stall);
        }
        Ok(())
    }

    fn publish_stats(&mut self, s: Stats) -> Result<(), TransportError> {
        self.state.borrow_mut().stats.push(s);
        Ok(())
    }

    fn log(&mut self, line: &str) {
        self.state.borrow_mut().log.push(line.to_string());
    }

    fn refresh_connections(&mut self) -> Result<(), TransportError> {
        let now = self.clock.now_ns();
        self.state.borrow_mut().refreshes.push(now);
        Ok(())
    }
}

fn scenario() -> Scenario {
    Scenario::from_toml_str(
        "samples = 60\n[controller]\nlaw = \"uhpc\"\nny = 6\nlambda = 4.0\n[plant]\nu0 = 0.1\n",
        "test",
    )
    .unwrap()
}

/// A controller that answers every sample after 50 µs with u = 0.1 + k/1000.
fn prompt(s: &SensorSample) -> Option<(u64, ActuatorCommand)> {
    Some((
        50_000,
        ActuatorCommand {
            k: s.k,
            u: 0.1 + s.k as f64 / 1_000.0,
            ..Default::default()
        },
    ))
}

fn config(samples: u64, overrun: OverrunPolicy) -> PlantLoopConfig {
    PlantLoopConfig {
        samples,
        u0: 0.1,
        timing: Timing::Clocked(Clocked {
            period_ns: T,
            guard_ns: GUARD,
            spin_ns: 0,
            lead_ns: T,
            overrun,
        }),
        watchdog: WatchdogSpec::default(),
        u_range: [f64::NEG_INFINITY, f64::INFINITY],
    }
}

struct Run {
    outcome: Result<Outcome, LoopError>,
    counters: Counters,
    state: BusState,
    watchdog: crate::watchdog::WatchdogCounters,
}

fn run(cfg: PlantLoopConfig, script: Script, stall_at: Option<(u64, u64)>) -> Run {
    let clock = ManualClock::new(1_000_000_000);
    let bus = Bus {
        state: Rc::new(RefCell::new(BusState {
            stall_at,
            ..Default::default()
        })),
        clock: clock.clone(),
        script: Rc::new(script),
    };
    let emu = Emulator::from_scenario(&scenario());
    let mut lp = PlantLoop::new(
        emu,
        bus.clone(),
        bus.clone(),
        clock,
        Box::new(|| false),
        cfg,
    );
    let outcome = lp.run();
    let counters = lp.counters();
    let watchdog = lp.watchdog();
    drop(lp);
    let state = std::mem::take(&mut *bus.state.borrow_mut());
    Run {
        outcome,
        counters,
        state,
        watchdog,
    }
}

fn ys(samples: &[SensorSample]) -> Vec<(u64, f64)> {
    samples.iter().map(|s| (s.k, s.y)).collect()
}

#[test]
fn commands_in_time_are_applied_at_the_next_tick() {
    let r = run(config(20, OverrunPolicy::Slip), Box::new(prompt), None);
    assert_eq!(r.outcome.unwrap(), Outcome::Done);
    assert_eq!(r.state.samples.len(), 20);
    assert_eq!(r.counters.deadline_misses(), 0);
    for w in r.state.samples.windows(2) {
        assert_eq!(w[1].u_applied, 0.1 + w[0].k as f64 / 1_000.0);
        assert_eq!(w[1].t_sched_ns - w[0].t_sched_ns, T, "absolute deadlines");
        assert_eq!(w[1].cmd_arrival_ns, w[0].t_pub_ns + 50_000);
    }
    let last = r.state.samples.last().unwrap();
    assert_eq!(
        last.flags & sensor_flags::END_OF_RUN,
        sensor_flags::END_OF_RUN
    );
    let fin = r.state.stats.last().unwrap();
    assert_eq!((fin.final_sample, fin.iterations, fin.k), (1, 20, 19));
}

#[test]
fn a_late_command_is_held_counted_as_command_late_and_stale() {
    // Tick 5's answer comes 950 µs after y(5): after t_6 − guard.
    let script: Script = Box::new(|s| {
        let mut a = prompt(s)?;
        if s.k == 5 {
            a.0 = 950_000;
        }
        Some(a)
    });
    let r = run(config(12, OverrunPolicy::Slip), script, None);
    assert_eq!(r.outcome.unwrap(), Outcome::Done);
    let s6 = r.state.samples[6];
    assert_eq!(
        s6.flags & sensor_flags::DEADLINE_MISSED,
        sensor_flags::DEADLINE_MISSED
    );
    assert_eq!(s6.u_applied, r.state.samples[5].u_applied, "held");
    assert_eq!(s6.cmd_arrival_ns, 0);
    assert_eq!(r.counters.misses_command_late, 1);
    assert_eq!(r.counters.misses_plant_late, 0);
    assert_eq!(
        r.counters.stale_commands, 1,
        "the late command is never applied"
    );
    assert_eq!(r.counters.stalls.count, 0);
    assert!(
        r.state
            .log
            .iter()
            .any(|l| l.contains("missed its desired rate at tick 6"))
    );
}

#[test]
fn a_command_for_the_wrong_tick_is_refused() {
    let script: Script = Box::new(|s| {
        let (d, mut c) = prompt(s)?;
        if s.k == 3 {
            c.k = 2;
        }
        Some((d, c))
    });
    let r = run(config(8, OverrunPolicy::Slip), script, None);
    assert_eq!(r.counters.stale_commands, 1);
    assert_eq!(r.counters.misses_command_late, 1);
    assert_ne!(r.state.samples[4].flags & sensor_flags::DEADLINE_MISSED, 0);
}

#[test]
fn a_non_finite_command_is_rejected_and_never_applied() {
    let script: Script = Box::new(|s| {
        let (d, mut c) = prompt(s)?;
        if s.k == 2 {
            c.u = f64::NAN;
        }
        Some((d, c))
    });
    let r = run(config(6, OverrunPolicy::Slip), script, None);
    assert_eq!(r.counters.rejected_inputs, 1);
    assert!(r.state.samples.iter().all(|s| s.u_applied.is_finite()));
}

#[test]
fn the_watchdog_trips_after_n_periods_to_the_initial_input() {
    // The controller goes silent after tick 4, having sent an extreme value last.
    let script: Script = Box::new(|s| {
        let (d, mut c) = prompt(s)?;
        if s.k == 4 {
            c.u = -15.65;
        }
        (s.k <= 4).then_some((d, c))
    });
    let mut cfg = config(16, OverrunPolicy::Slip);
    cfg.watchdog.periods = 3;
    let r = run(cfg, script, None);
    let s = &r.state.samples;
    assert_eq!(s[5].u_applied, -15.65);
    assert_eq!(s[6].u_applied, -15.65, "one miss: hold");
    assert_eq!(s[7].u_applied, -15.65, "two misses: hold");
    assert_eq!(s[8].u_applied, 0.1, "third miss: the safe value u0");
    assert_ne!(s[8].flags & sensor_flags::SAFE_STATE, 0);
    assert_eq!(s[7].flags & sensor_flags::SAFE_STATE, 0);
    assert_eq!(r.watchdog.trips, 1);
    assert_eq!(r.counters.misses_command_late, 10, "ticks 6..=15");
    assert_eq!(r.state.stats.last().unwrap().safe_u, 0.1);
}

#[test]
fn slip_a_stall_of_twenty_periods_holds_no_command_and_keeps_the_trajectory() {
    let quiet = run(config(60, OverrunPolicy::Slip), Box::new(prompt), None);
    // The host stalls the plant for 20.3 periods on its way to tick 21.
    let stalled = run(
        config(60, OverrunPolicy::Slip),
        Box::new(prompt),
        Some((20, 20 * T + 300_000)),
    );
    assert_eq!(stalled.outcome.unwrap(), Outcome::Done);
    assert_eq!(stalled.counters.deadline_misses(), 0);
    assert!(
        stalled
            .state
            .samples
            .iter()
            .all(|s| s.flags & sensor_flags::DEADLINE_MISSED == 0)
    );
    assert_eq!(stalled.counters.stalls.count, 1);
    assert_eq!(stalled.counters.stalls.longest_ns, 20 * T + 300_000);
    assert_eq!(
        ys(&stalled.state.samples),
        ys(&quiet.state.samples),
        "as if no stall"
    );
    // The schedule moved by the stall.
    let s = &stalled.state.samples;
    assert_eq!(s[21].t_sched_ns - s[20].t_sched_ns, T + 20 * T + 300_000);
    assert_eq!(s[22].t_sched_ns - s[21].t_sched_ns, T);
    assert!(
        stalled
            .state
            .log
            .iter()
            .any(|l| l.contains("host stall at tick 21"))
    );
}

#[test]
fn slip_a_stall_inside_the_command_window_still_accepts_the_command() {
    // Stall the plant while it waits for the answer to y(10): a fake whose wait overshoots.
    let clock = ManualClock::new(0);
    struct Stalling {
        bus: Bus,
        at: u64,
    }
    impl CommandSource for Stalling {
        fn drain(&mut self, out: &mut Vec<ActuatorCommand>) -> Result<(), TransportError> {
            self.bus.drain(out)
        }
        fn wait(&mut self, timeout_ns: u64) -> Result<(), TransportError> {
            let last_k = self.bus.state.borrow().samples.last().map(|s| s.k);
            self.bus.wait(timeout_ns)?;
            if last_k == Some(self.at) {
                self.at = u64::MAX;
                self.bus.clock.advance(30 * T);
            }
            Ok(())
        }
    }
    let bus = Bus {
        state: Rc::default(),
        clock: clock.clone(),
        script: Rc::new(Box::new(prompt)),
    };
    let src = Stalling {
        bus: bus.clone(),
        at: 10,
    };
    let emu = Emulator::from_scenario(&scenario());
    let mut lp = PlantLoop::new(
        emu,
        src,
        bus.clone(),
        clock,
        Box::new(|| false),
        config(20, OverrunPolicy::Slip),
    );
    assert_eq!(lp.run().unwrap(), Outcome::Done);
    assert_eq!(lp.counters().deadline_misses(), 0);
    assert_eq!(lp.counters().stalls.count, 1);
    assert_eq!(
        bus.state.borrow().samples[11].u_applied,
        0.1 + 10.0 / 1_000.0
    );
}

#[test]
fn skip_advances_the_plant_over_the_overdue_ticks_with_the_held_command() {
    let r = run(
        config(60, OverrunPolicy::Skip),
        Box::new(prompt),
        Some((20, 20 * T + 300_000)),
    );
    assert_eq!(r.outcome.unwrap(), Outcome::Done);
    assert_eq!(r.counters.skipped_ticks, 20);
    assert_eq!(r.counters.stalls.count, 1);
    let s = &r.state.samples;
    assert_eq!(s.len(), 40);
    assert_eq!((s[20].k, s[21].k), (20, 41), "ticks 21..40 skipped");
    assert_ne!(s[21].flags & sensor_flags::SKIPPED_BEFORE, 0);
    assert_eq!(
        s[21].t_sched_ns - s[20].t_sched_ns,
        21 * T,
        "the schedule holds"
    );
    assert_eq!(s[21].flags & sensor_flags::DEADLINE_MISSED, 0);
    // The state after the skip: the emulator advanced over ticks 21..=41 with u(20) held.
    let mut emu = Emulator::from_scenario(&scenario());
    let mut u = 0.1;
    let mut y = 0.0;
    for k in 0..=41 {
        if (1..=21).contains(&k) {
            u = 0.1 + (k - 1) as f64 / 1_000.0;
        }
        y = emu.tick(k, u).unwrap().y;
    }
    assert_eq!(s[21].y, y);
    assert_eq!(s[21].u_applied, 0.1 + 20.0 / 1_000.0);
}

#[test]
fn catch_up_computes_every_missed_tick_and_blames_the_plant() {
    let r = run(
        config(60, OverrunPolicy::CatchUp),
        Box::new(prompt),
        Some((20, 20 * T + 300_000)),
    );
    assert_eq!(r.outcome.unwrap(), Outcome::Done);
    assert_eq!(r.state.samples.len(), 60, "no tick skipped");
    assert_eq!(r.counters.skipped_ticks, 0);
    assert_eq!(
        r.counters.stalls.count, 1,
        "the backlog is one stall, not twenty"
    );
    assert!(r.counters.misses_plant_late >= 19, "{:?}", r.counters);
    assert_eq!(r.counters.misses_command_late, 0);
    let s = &r.state.samples;
    assert_eq!(
        s[22].t_sched_ns - s[21].t_sched_ns,
        T,
        "back to back on the old schedule"
    );
}

#[test]
fn lockstep_waits_for_every_command_and_times_out_without_one() {
    let mut cfg = config(10, OverrunPolicy::Slip);
    cfg.timing = Timing::Lockstep {
        timeout_ns: 5_000_000_000,
    };
    let r = run(cfg, Box::new(prompt), None);
    assert_eq!(r.outcome.unwrap(), Outcome::Done);
    assert!(r.state.samples.iter().all(|s| s.t_sched_ns == 0));
    assert_eq!(r.counters.deadline_misses(), 0);
    // A prompt controller: the sensor publisher's connections are never refreshed.
    assert!(r.state.refreshes.is_empty(), "{:?}", r.state.refreshes);
    let silent: Script = Box::new(|s| (s.k < 3).then(|| prompt(s)).flatten());
    let r = run(cfg, silent, None);
    match r.outcome {
        Err(LoopError::LockstepTimeout { k: 3, .. }) => {}
        other => panic!("{other:?}"),
    }
    // A silent one (dead, restarting): refreshed after every wait slice from the first
    // 100 ms on, so that a restarted controller gets the sensor history it re-enters from.
    let n = r.state.refreshes.len() as u64;
    assert!((49..=50).contains(&n), "{n} refreshes in 5 s of waiting");
}

#[test]
fn a_stop_request_ends_with_one_end_of_run_tick() {
    let clock = ManualClock::new(0);
    let bus = Bus {
        state: Rc::default(),
        clock: clock.clone(),
        script: Rc::new(Box::new(prompt)),
    };
    let probe = bus.clone();
    let stop = Box::new(move || probe.state.borrow().samples.len() >= 5);
    let emu = Emulator::from_scenario(&scenario());
    let mut lp = PlantLoop::new(
        emu,
        bus.clone(),
        bus.clone(),
        clock,
        stop,
        config(50, OverrunPolicy::Slip),
    );
    assert_eq!(lp.run().unwrap(), Outcome::Done);
    let st = bus.state.borrow();
    assert_eq!(st.samples.len(), 6);
    assert_ne!(st.samples[5].flags & sensor_flags::END_OF_RUN, 0);
    assert_eq!(st.stats.last().unwrap().final_sample, 1);
}
