//! The controller's loop: one function, [`ControlLoop::iteration`], reads top to bottom:
//! wait (event, poll or predictive), take the setpoints, drain the sensor samples, re-enter
//! bumplessly if the plant is already past tick 0, answer each sample with u(k), publish the
//! stats about once a second.

use hil_common::clock::{Clock, NS_PER_S, Throttle};
use hil_common::samples::{
    ActuatorCommand, SensorSample, Setpoint, Stats, command_flags, quality, sensor_flags,
    setpoint_hold, stats_source,
};
use hil_common::seq::SeqTracker;
use hil_common::transport::TransportError;

use super::io::{CommandSink, SensorSource};
use super::wake::{PlantSchedule, PredictiveStep, Wake};
use crate::{ControlOutput, Controller};

/// Longest sleep on the sensor event, ns: the stats still go out about once a second while
/// no sample comes. A stop request ends the sleep at once (the shutdown flag's pipe is
/// polled beside the event), and setpoints are drained on every wake-up, so before every
/// sample's iteration.
pub const WAIT_SLICE_NS: u64 = 1_000_000_000;

/// Longest absolute sleep of `--wake predictive`, ns: that sleep is a `clock_nanosleep`,
/// which the stop request's pipe does not end, so it stays short enough for a stop to be
/// seen well within `hil run`'s grace.
pub const PREDICTIVE_SLICE_NS: u64 = 100_000_000;

/// Counters published in [`Stats`].
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Counters {
    /// Last tick answered.
    pub k: u64,
    /// Samples answered.
    pub iterations: u64,
    /// Inputs not fed to the law (bad quality, non-finite y or setpoint), and samples on
    /// which the law overflowed and held (`ControlOutput::held`).
    pub rejected_inputs: u64,
    /// Sensor samples missing in sequence-number gaps.
    pub lost_inputs: u64,
    /// Largest cost of one law iteration, ns.
    pub compute_ns_max: u64,
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// The `END_OF_RUN` sample was answered.
    EndOfRun,
    /// A stop request (signal).
    Stopped,
}

/// The controller process's loop over its sensor source `S`, command sink `K` and clock `C`.
pub struct ControlLoop<S, K, C> {
    controller: Controller,
    wake: Wake,
    margin_ns: u64,
    source: S,
    sink: K,
    clock: C,
    stop: Box<dyn Fn() -> bool>,
    counters: Counters,
    sensor_seq: SeqTracker,
    schedule: PlantSchedule,
    stats_throttle: Throttle,
    inbox: Vec<SensorSample>,
    setpoints: Vec<Setpoint>,
    /// A setpoint was refused since the last command: the next one says so.
    refused_setpoint: bool,
}

impl<S: SensorSource, K: CommandSink, C: Clock> ControlLoop<S, K, C> {
    /// A loop that waits with `wake` (predictive: polling from `margin_ns` before the next
    /// sample is due); `stop` is polled after every wake-up.
    pub fn new(
        controller: Controller,
        wake: Wake,
        margin_ns: u64,
        source: S,
        sink: K,
        clock: C,
        stop: Box<dyn Fn() -> bool>,
    ) -> Self {
        let now = clock.now_ns();
        Self {
            controller,
            wake,
            margin_ns,
            source,
            sink,
            stop,
            counters: Counters::default(),
            sensor_seq: SeqTracker::new(),
            schedule: PlantSchedule::default(),
            stats_throttle: Throttle::starting_at(now, NS_PER_S),
            inbox: Vec::with_capacity(64),
            setpoints: Vec::new(),
            refused_setpoint: false,
            clock,
        }
    }

    /// Until `END_OF_RUN` or a stop request; then the final stats.
    pub fn run(&mut self) -> Result<Outcome, TransportError> {
        let outcome = loop {
            if (self.stop)() {
                break Ok(Outcome::Stopped);
            }
            match self.iteration() {
                Ok(true) => break Ok(Outcome::EndOfRun),
                Ok(false) => {}
                Err(e) => break Err(e),
            }
        };
        let stats = self.publish_stats(true);
        let outcome = outcome?;
        stats?;
        Ok(outcome)
    }

    /// One wake-up: wait, take setpoints, answer every sample that came. Returns whether the
    /// `END_OF_RUN` sample was answered.
    pub fn iteration(&mut self) -> Result<bool, TransportError> {
        // 1. Wait for the next sample.
        match self.wake {
            Wake::Event => self.source.wait(WAIT_SLICE_NS)?,
            Wake::Busy => std::hint::spin_loop(),
            Wake::Predictive => {
                let now = self.clock.now_ns();
                match self.schedule.step(now, self.margin_ns, PREDICTIVE_SLICE_NS) {
                    PredictiveStep::SleepUntil(t) => self.clock.sleep_until_ns(t),
                    PredictiveStep::Poll => std::hint::spin_loop(),
                    PredictiveStep::Event => self.source.wait(WAIT_SLICE_NS)?,
                }
                self.source.consume_notifications()?;
            }
        }
        // 2. Setpoints apply from this iteration on.
        self.apply_setpoints()?;
        // 3. The samples, oldest first; a restarted controller re-enters from the history.
        self.inbox.clear();
        self.source.drain_samples(&mut self.inbox)?;
        let first = if self.counters.iterations == 0 {
            self.re_enter()
        } else {
            0
        };
        let mut end = false;
        for i in first..self.inbox.len() {
            let s = self.inbox[i];
            self.answer(&s)?;
            end |= s.flags & sensor_flags::END_OF_RUN != 0;
        }
        if let Some(s) = self.inbox.last() {
            self.schedule.learn(s.k, s.t_sched_ns);
        }
        // 4. Stats about once a second.
        self.publish_stats(false)?;
        Ok(end)
    }

    /// A controller that starts while the plant is already past tick 0 was restarted: rebuild
    /// the law's memory from the sensor history in the inbox (the consecutive good tail,
    /// ending with the newest sample) and answer only the newest sample; the older ticks are
    /// past their deadline. Returns the index of the first sample to answer.
    ///
    /// Unless no controller has answered yet: when the inbox holds every tick from 0 and
    /// each after tick 0 says its command was missed, this is the run's first controller,
    /// only late to its first sample (a loaded host can let the plant's first ticks pass
    /// before it is scheduled): it answers every tick from 0, late, so that the law runs
    /// from the start of the run (with the inputs the plant really applied, as ever) and
    /// every tick has its command.
    fn re_enter(&mut self) -> usize {
        let Some(newest) = self.inbox.last().copied() else {
            return 0;
        };
        if newest.k == 0 {
            return 0;
        }
        if self.never_answered() {
            let line = format!(
                "started late: the plant is at tick {}; answering every tick from 0 (no \
                 command of an earlier controller reached it)",
                newest.k
            );
            self.sink.log(&line);
            return 0;
        }
        let mut start = self.inbox.len() - 1;
        while start > 0
            && self.inbox[start - 1].k.checked_add(1) == Some(self.inbox[start].k)
            && self.inbox[start - 1].quality == quality::GOOD
        {
            start -= 1;
        }
        let history: Vec<(f64, f64)> = self.inbox[start..]
            .iter()
            .map(|s| (s.y, s.u_applied))
            .collect();
        self.controller.resume(&history);
        let line = format!(
            "re-entering at tick {} from {} samples of plant history (u(k−1) = {})",
            newest.k,
            history.len(),
            newest.u_applied
        );
        self.sink.log(&line);
        self.inbox.len() - 1
    }

    /// The inbox holds ticks 0, 1, ... without a hole, and the plant held its output at every
    /// one after 0 for want of a command ([`sensor_flags::DEADLINE_MISSED`]).
    fn never_answered(&self) -> bool {
        self.inbox.first().is_some_and(|s| s.k == 0)
            && self
                .inbox
                .windows(2)
                .all(|w| w[0].k.checked_add(1) == Some(w[1].k))
            && self.inbox[1..]
                .iter()
                .all(|s| s.flags & sensor_flags::DEADLINE_MISSED != 0)
    }

    fn apply_setpoints(&mut self) -> Result<(), TransportError> {
        self.setpoints.clear();
        self.source.drain_setpoints(&mut self.setpoints)?;
        for sp in &self.setpoints {
            if self.controller.accepts_setpoint(sp.value) {
                self.controller
                    .set_setpoint(sp.value, sp.hold == setpoint_hold::FOR_GOOD);
            } else {
                self.counters.rejected_inputs += 1;
                self.refused_setpoint = true;
                let [lo, hi] = self.controller.setpoint_range();
                let line = format!(
                    "setpoint {} refused: outside the setpoint range [{lo}, {hi}]",
                    sp.value
                );
                self.sink.log(&line);
            }
        }
        Ok(())
    }

    /// Answer sensor sample `s` with u(k); a bad sample is not fed to the law: the last
    /// command is held and flagged.
    fn answer(&mut self, s: &SensorSample) -> Result<(), TransportError> {
        let t_recv_ns = self.clock.now_ns();
        self.sensor_seq.observe(s.seq);
        self.counters.lost_inputs = self.sensor_seq.counts().lost;
        if self.counters.iterations > 0 {
            self.controller.note_applied(s.u_applied);
        }
        let usable = s.quality == quality::GOOD && s.y.is_finite();
        let (out, compute_ns, mut flags): (ControlOutput, u64, u32) = if usable {
            let t0 = self.clock.now_ns();
            let out = self.controller.step(s.k, s.y);
            let dt = self.clock.now_ns() - t0;
            let f = if self.controller.setpoint_applied() {
                command_flags::SETPOINT
            } else {
                0
            };
            (out, dt, f)
        } else {
            self.counters.rejected_inputs += 1;
            (self.controller.hold(s.k), 0, command_flags::HELD)
        };
        if out.held {
            // Finite, GOOD and still unusable: the law overflowed on it and held.
            self.counters.rejected_inputs += 1;
            flags = command_flags::HELD;
        }
        if out.saturated {
            flags |= command_flags::SATURATED;
        }
        if std::mem::take(&mut self.refused_setpoint) {
            flags |= command_flags::SETPOINT_REFUSED;
        }
        self.counters.compute_ns_max = self.counters.compute_ns_max.max(compute_ns);
        self.sink.publish(ActuatorCommand {
            k: s.k,
            t_recv_ns,
            compute_ns,
            t_send_ns: self.clock.now_ns(),
            u: out.u,
            du: out.du,
            y_r: out.y_r,
            flags,
            ..Default::default()
        })?;
        self.counters.k = s.k;
        self.counters.iterations += 1;
        Ok(())
    }

    /// Publish the stats: at most once a second, or now when `final_sample`.
    pub fn publish_stats(&mut self, final_sample: bool) -> Result<(), TransportError> {
        let now = self.clock.now_ns();
        if !self.stats_throttle.ready(now) && !final_sample {
            return Ok(());
        }
        let c = self.counters;
        self.sink.publish_stats(Stats {
            t_ns: now,
            k: c.k,
            iterations: c.iterations,
            rejected_inputs: c.rejected_inputs,
            lost_inputs: c.lost_inputs,
            compute_ns_max: c.compute_ns_max,
            source: stats_source::CONTROLLER,
            final_sample: u32::from(final_sample),
            ..hil_common::rt::stats_base()
        })
    }

    /// The counters so far.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The source and the sink back (to drop them before the node).
    pub fn into_parts(self) -> (S, K) {
        (self.source, self.sink)
    }
}
