//! The plant's tick loop: one function, [`PlantLoop::tick`], reads top to bottom as the
//! timing contract of `docs/timing.md`:
//!
//! 1. until t_k: wait in the command window for the command that answered k−1 (it closes
//!    at t_k − guard), then sleep (or spin) to t_k; a stall is handled by the overrun
//!    policy (`slip` moves the schedule, `skip` advances the plant over the overdue ticks);
//! 2. the actuator's guard decides what to apply over [t_k, t_{k+1}]: the command, or hold
//!    and count the miss by its cause, or the watchdog's safe value;
//! 3. step the backend: y(k);
//! 4. publish y(k), then the stats about once a second.
//!
//! Lockstep has no clock: tick k+1 runs as soon as the command of tick k arrived, so the
//! trajectory equals the offline simulation bit for bit.

use hil_common::clock::{Clock, NS_PER_S, Throttle};
use hil_common::samples::{ActuatorCommand, SensorSample, quality, sensor_flags};
use hil_common::scenario::{OverrunPolicy, WatchdogSpec};
use hil_common::seq::SeqTracker;
use hil_common::transport::TransportError;

use super::backend::ProcessBackend;
use super::counters::{Counters, MissCause};
use super::io::{CommandSource, SensorSink};
use super::schedule::{Clocked, Schedule, Timing, overshoot_ns};
use crate::PlantError;
use crate::watchdog::{ActuatorState, Watchdog};

/// After a stop request in lockstep, how long the plant still waits for the command in
/// hand, ns.
pub const LOCKSTEP_SHUTDOWN_GRACE_NS: u64 = 200_000_000;
/// Longest single wait in a command window, so that a stop request is seen, ns.
pub const MAX_WAIT_SLICE_NS: u64 = 100_000_000;
/// Poll step of the end of a command window shorter than the event timer's resolution, ns.
pub const POLL_STEP_NS: u64 = 100_000;

/// What the loop runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlantLoopConfig {
    /// Ticks in the run (k = 0 .. samples − 1), ≥ 1.
    pub samples: u64,
    /// Input held before the start, u(−1), units of u.
    pub u0: f64,
    /// Clocked or lockstep.
    pub timing: Timing,
    /// The actuator's watchdog.
    pub watchdog: WatchdogSpec,
    /// Actuator range [u_min, u_max] (±∞: none), units of u.
    pub u_range: [f64; 2],
}

impl PlantLoopConfig {
    /// The run of scenario `sc` with `timing`: its samples, u(−1), watchdog and actuator
    /// range (the plant process and the offline simulator build it alike).
    pub fn from_scenario(sc: &hil_common::Scenario, timing: Timing) -> Self {
        Self {
            samples: sc.samples,
            u0: sc.plant.u0,
            timing,
            watchdog: sc.plant.watchdog,
            u_range: sc
                .plant
                .u_range
                .unwrap_or([f64::NEG_INFINITY, f64::INFINITY]),
        }
    }
}

/// Why the loop stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum LoopError {
    /// A port failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// Lockstep: the controller did not answer.
    #[error(
        "lockstep: no command for tick {k} within {timeout_s:.1} s; is the controller running?"
    )]
    LockstepTimeout {
        /// The tick whose command never came.
        k: u64,
        /// The timeout, seconds.
        timeout_s: f64,
    },
}

/// How a run ended.
#[derive(Debug, Clone, PartialEq)]
pub enum Outcome {
    /// All ticks, or a clean stop on request.
    Done,
    /// The plant diverged (the last sample says `DIVERGED`).
    Diverged(PlantError),
}

/// A command accepted for the next tick.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Accepted {
    u: f64,
    arrival_ns: u64,
}

/// What the command window found.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Window {
    /// A valid command, in time.
    Accepted(Accepted),
    /// None in time, for this cause.
    Missed(MissCause),
}

/// The plant process's loop over a backend `B`, its command source `S`, its sensor sink `K`
/// and its clock `C`.
pub struct PlantLoop<B, S, K, C> {
    backend: B,
    source: S,
    sink: K,
    clock: C,
    stop: Box<dyn Fn() -> bool>,
    cfg: PlantLoopConfig,
    schedule: Option<Schedule>,
    counters: Counters,
    commands_seq: SeqTracker,
    watchdog: Watchdog,
    inbox: Vec<ActuatorCommand>,
    /// Value applied over the last period, units of u.
    u_applied: f64,
    /// Last good y, for the sample of a divergence.
    last_y: f64,
    /// When y(k−1) was published, ns (the start of the window for its answer).
    last_pub_ns: u64,
    stats_throttle: Throttle,
    miss_log: Throttle,
    stall_log: Throttle,
    in_safe_state: bool,
    /// The value the safe state applied last (NaN: never).
    last_safe_u: f64,
}

impl<B: ProcessBackend, S: CommandSource, K: SensorSink, C: Clock> PlantLoop<B, S, K, C> {
    /// A loop that has not started; `stop` is polled once per tick (a signal flag).
    pub fn new(
        backend: B,
        source: S,
        sink: K,
        clock: C,
        stop: Box<dyn Fn() -> bool>,
        cfg: PlantLoopConfig,
    ) -> Self {
        let [lo, hi] = cfg.u_range;
        let now = clock.now_ns();
        Self {
            backend,
            source,
            sink,
            stop,
            schedule: None,
            counters: Counters::default(),
            commands_seq: SeqTracker::new(),
            watchdog: Watchdog::new(cfg.watchdog, lo, hi, cfg.u0),
            inbox: Vec::with_capacity(64),
            u_applied: cfg.u0,
            last_y: 0.0,
            last_pub_ns: now,
            stats_throttle: Throttle::starting_at(now, NS_PER_S),
            miss_log: Throttle::new(NS_PER_S),
            stall_log: Throttle::new(NS_PER_S),
            in_safe_state: false,
            last_safe_u: f64::NAN,
            clock,
            cfg,
        }
    }

    /// Run every tick (or until the stop request), then publish the final stats.
    pub fn run(&mut self) -> Result<Outcome, LoopError> {
        let outcome = self.run_ticks();
        let stats = self.publish_stats(true);
        let outcome = outcome?;
        stats?;
        Ok(outcome)
    }

    fn run_ticks(&mut self) -> Result<Outcome, LoopError> {
        if let Timing::Clocked(c) = self.cfg.timing {
            let t0 = self.clock.now_ns() + c.lead_ns;
            self.schedule = Some(Schedule::new(t0, c.period_ns));
        }
        let mut k = 0;
        loop {
            match self.tick(k)? {
                TickEnd::Next(next) => k = next,
                TickEnd::Last => return Ok(Outcome::Done),
                TickEnd::Diverged(e) => return Ok(Outcome::Diverged(e)),
            }
        }
    }

    /// Tick `k`: wait for t_k while taking the command that answered k−1, decide what the
    /// actuator applies, step the backend, publish y(k).
    pub fn tick(&mut self, k: u64) -> Result<TickEnd, LoopError> {
        // 1. Until t_k: the command that answered y(k−1), then t_k itself.
        let window = if k > 0 {
            Some(self.command_window(k - 1)?)
        } else {
            None
        };
        let (work_from_ns, late_ns) = self.wait_for_tick(k);
        // 2. The actuator's guard: the command (clamped), or hold and count the miss, or
        //    — after `watchdog.periods` misses in a row — the safe state.
        let mut flags = 0;
        let mut cmd_arrival_ns = 0;
        if let Some(window) = window {
            let offered = match window {
                Window::Accepted(a) => Some(a.u),
                Window::Missed(_) => None,
            };
            let d = self.watchdog.decide(k, offered, self.u_applied);
            self.u_applied = d.u;
            match window {
                Window::Accepted(a) if d.state == ActuatorState::Normal => {
                    cmd_arrival_ns = a.arrival_ns;
                }
                Window::Missed(cause) => {
                    flags |= sensor_flags::DEADLINE_MISSED;
                    self.count_miss(k, cause);
                }
                Window::Accepted(_) => flags |= sensor_flags::DEADLINE_MISSED,
            }
            flags |= self.note_safe_state(k, d.state, d.u);
        }
        // `skip`: a wake-up whole periods late leaves the overdue ticks out; the plant is
        // advanced through them with the value just decided, held.
        let (k, t_sched_ns) = match self.skip_overdue(k, late_ns) {
            Ok(Some(skipped_to)) => {
                flags |= sensor_flags::SKIPPED_BEFORE;
                skipped_to
            }
            Ok(None) => (k, self.schedule.map_or(0, |s| s.due_ns(k))),
            Err((j, e)) => return self.publish_divergence(j, 0, e),
        };
        let last = k + 1 >= self.cfg.samples || (self.stop)();
        if last {
            flags |= sensor_flags::END_OF_RUN;
        }
        // 3. Step the backend: y(k) from u(k−1) held over [t_{k−1}, t_k].
        let measured = self.backend.tick(k, self.u_applied);
        self.forward_backend_log();
        let m = match measured {
            Ok(m) => m,
            Err(e) => return self.publish_divergence(k, t_sched_ns, e),
        };
        // 4. Publish y(k).
        self.last_y = m.y;
        let sample = SensorSample {
            k,
            t_sched_ns,
            cmd_arrival_ns,
            y: m.y,
            u_applied: m.u_applied,
            quality: if m.y.is_finite() {
                m.quality
            } else {
                m.quality | quality::OUT_OF_RANGE
            },
            flags,
            t_pub_ns: self.clock.now_ns(),
            ..Default::default()
        };
        self.sink.publish(sample)?;
        self.last_pub_ns = sample.t_pub_ns;
        self.counters.k = k;
        self.counters.iterations += 1;
        self.note_work_stall(k, work_from_ns, sample.t_pub_ns);
        self.publish_stats(false)?;
        Ok(if last {
            TickEnd::Last
        } else {
            TickEnd::Next(k + 1)
        })
    }

    /// Wait for the command answering tick `j`: until t_{j+1} − guard (clocked) or until it
    /// arrives (lockstep). Commands drained meanwhile that are older, or too late, are
    /// stale.
    fn command_window(&mut self, j: u64) -> Result<Window, LoopError> {
        let opened_ns = self.clock.now_ns();
        let mut grace_until: Option<u64> = None;
        let mut sent_in_time_seen_late = false;
        loop {
            let now = self.clock.now_ns();
            let deadline = match (self.cfg.timing, self.schedule) {
                (Timing::Clocked(c), Some(s)) => s.due_ns(j + 1) - c.guard_ns,
                (Timing::Lockstep { timeout_ns }, _) => {
                    if (self.stop)() && grace_until.is_none() {
                        grace_until = Some(now + LOCKSTEP_SHUTDOWN_GRACE_NS);
                    }
                    grace_until.unwrap_or(opened_ns + timeout_ns)
                }
                (Timing::Clocked(_), None) => unreachable!("a clocked loop has its schedule"),
            };
            let taken = self.take_commands(j, deadline)?;
            sent_in_time_seen_late |= taken.sent_in_time_seen_late;
            if let Some(a) = taken.accepted {
                self.backend.command_ready(j, a.u);
                return Ok(Window::Accepted(a));
            }
            let now = self.clock.now_ns();
            if now >= deadline {
                if let (Timing::Lockstep { timeout_ns }, None) = (self.cfg.timing, grace_until) {
                    return Err(LoopError::LockstepTimeout {
                        k: j,
                        timeout_s: timeout_ns as f64 / NS_PER_S as f64,
                    });
                }
                let plant_late = sent_in_time_seen_late || self.last_pub_ns > deadline;
                return Ok(Window::Missed(if plant_late {
                    MissCause::PlantLate
                } else {
                    MissCause::CommandLate
                }));
            }
            // Sleep on the command event while its timer cannot overshoot the deadline; the
            // last stretch, shorter than the event's timer resolution, is polled in short
            // absolute sleeps, so that the window never closes late by the timer's rounding.
            let remaining = deadline - now;
            let granularity = self.source.wait_granularity_ns();
            let asked = if remaining > granularity {
                let timeout = (remaining - granularity).min(MAX_WAIT_SLICE_NS);
                self.source.wait(timeout)?;
                now + timeout + granularity
            } else {
                let until = now + remaining.min(POLL_STEP_NS);
                self.clock.sleep_until_ns(until);
                until
            };
            let woke = self.clock.now_ns();
            self.note_wait_stall(j + 1, asked, now, woke);
            // Lockstep publishes nothing until the command comes: a controller restarted
            // meanwhile would never receive the sensor history it re-enters from (iceoryx2
            // delivers it when the publisher sends or updates its connections).
            if matches!(self.cfg.timing, Timing::Lockstep { .. })
                && woke.saturating_sub(opened_ns) >= MAX_WAIT_SLICE_NS
            {
                self.sink.refresh_connections()?;
            }
        }
    }

    /// Drain the command queue; accept the first valid command for tick `j` that is in time
    /// for `deadline_ns`; count the others as stale (older ticks, or too late).
    fn take_commands(&mut self, j: u64, deadline_ns: u64) -> Result<Taken, LoopError> {
        self.inbox.clear();
        self.source.drain(&mut self.inbox)?;
        let seen_ns = self.clock.now_ns();
        let skip = self.overrun() == Some(OverrunPolicy::Skip);
        let mut taken = Taken::default();
        for c in &self.inbox {
            self.commands_seq.observe(c.seq);
            // Seen in time; or, under `skip`, sent in time (a device has it when it was sent).
            let sent_in_time = c.t_send_ns <= deadline_ns;
            let in_time = seen_ns <= deadline_ns || (skip && sent_in_time);
            if c.k == j && taken.accepted.is_none() && in_time {
                if c.u.is_finite() {
                    taken.accepted = Some(Accepted {
                        u: c.u,
                        arrival_ns: seen_ns,
                    });
                } else {
                    self.counters.rejected_inputs += 1;
                }
            } else {
                if c.k == j && !in_time && sent_in_time {
                    taken.sent_in_time_seen_late = true;
                }
                self.counters.stale_commands += 1;
            }
        }
        self.counters.lost_inputs = self.commands_seq.counts().lost;
        Ok(taken)
    }

    /// Sleep (or spin) until t_k. Returns the instant the tick's work is measured from (t_k,
    /// or the wake-up when the wait itself was a stall or began after t_k) and how late the
    /// plant woke, ns. A stall is counted; under `slip` the schedule moves by it, so tick k
    /// is due now.
    fn wait_for_tick(&mut self, k: u64) -> (u64, u64) {
        let (Timing::Clocked(c), Some(s)) = (self.cfg.timing, self.schedule) else {
            return (self.clock.now_ns(), 0);
        };
        let due = s.due_ns(k);
        let began = self.clock.now_ns();
        if c.spin_ns > 0 {
            self.clock.sleep_until_ns(due.saturating_sub(c.spin_ns));
            self.clock.spin_until_ns(due);
        } else {
            self.clock.sleep_until_ns(due);
        }
        let woke = self.clock.now_ns();
        let stalled = self.note_wait_stall(k, due, began, woke);
        let due = self.schedule.map_or(due, |s| s.due_ns(k));
        let from = if stalled { woke } else { due.max(began) };
        (from, woke.saturating_sub(due))
    }

    /// A wait asked to return at `asked_ns` began at `began_ns` and returned at `woke_ns`:
    /// count a stall if it returned the threshold or more late; `slip` moves the schedule.
    /// Returns whether it was a stall.
    fn note_wait_stall(&mut self, k: u64, asked_ns: u64, began_ns: u64, woke_ns: u64) -> bool {
        let over = overshoot_ns(asked_ns, began_ns, woke_ns);
        self.note_stall(k, over, "woke")
    }

    /// Tick `k` was published at `pub_ns`, its work measured from `from_ns` (see
    /// [`Self::wait_for_tick`]): a publication the threshold or more late is a stall too
    /// (the plant was held up after its wake-up).
    /// The tick's work took `pub_ns − from_ns`: what the model's own computation took
    /// ([`crate::PlantBackend::last_work_ns`]) is the plant's work, logged with its cause
    /// when it passes the stall threshold; only the rest can be a host stall.
    fn note_work_stall(&mut self, k: u64, from_ns: u64, pub_ns: u64) {
        let model_ns = self.backend.last_work_ns();
        if let Timing::Clocked(c) = self.cfg.timing
            && model_ns >= c.stall_threshold_ns()
            && self.stall_log.ready(self.clock.now_ns())
        {
            let line = format!(
                "tick {k}: the plant's model took {} µs of a {} µs period (its own computation, not a host stall: the ticks it delays are the plant's lateness)",
                model_ns / 1_000,
                c.period_ns / 1_000
            );
            self.sink.log(&line);
        }
        self.note_stall(
            k,
            pub_ns.saturating_sub(from_ns).saturating_sub(model_ns),
            "published",
        );
    }

    fn note_stall(&mut self, k: u64, over_ns: u64, what: &str) -> bool {
        let Timing::Clocked(c) = self.cfg.timing else {
            return false;
        };
        if over_ns < c.stall_threshold_ns() {
            return false;
        }
        self.counters.stalls.record(over_ns);
        if c.overrun == OverrunPolicy::Slip
            && let Some(s) = self.schedule.as_mut()
        {
            s.slip(over_ns);
        }
        if self.stall_log.ready(self.clock.now_ns()) {
            let line = format!(
                "host stall at tick {k}: the plant {what} {} µs late ({} so far, longest {} µs); overrun policy {}",
                over_ns / 1_000,
                self.counters.stalls.count,
                self.counters.stalls.longest_ns / 1_000,
                c.overrun.as_str()
            );
            self.sink.log(&line);
        }
        true
    }

    /// Under `skip`, a wake-up `late_ns` after t_k that is whole periods late: advance the
    /// backend over the overdue ticks k, k+1, .. (not published) with the held value and
    /// return the tick to publish now and its due time. Err: the backend diverged there.
    fn skip_overdue(
        &mut self,
        k: u64,
        late_ns: u64,
    ) -> Result<Option<(u64, u64)>, (u64, PlantError)> {
        let (Timing::Clocked(c), Some(s)) = (self.cfg.timing, self.schedule) else {
            return Ok(None);
        };
        if c.overrun != OverrunPolicy::Skip {
            return Ok(None);
        }
        let last = self.cfg.samples - 1;
        let n = (late_ns / c.period_ns).min(last - k);
        if n == 0 {
            return Ok(None);
        }
        for j in k..k + n {
            if let Err(e) = self.backend.tick(j, self.u_applied) {
                return Err((j, e));
            }
        }
        self.forward_backend_log();
        self.counters.skipped_ticks += n;
        Ok(Some((k + n, s.due_ns(k + n))))
    }

    /// Publish the `DIVERGED` sample of tick `k` (with the last good y) and end the run.
    fn publish_divergence(
        &mut self,
        k: u64,
        t_sched_ns: u64,
        e: PlantError,
    ) -> Result<TickEnd, LoopError> {
        self.sink.publish(SensorSample {
            k,
            t_sched_ns,
            y: self.last_y,
            u_applied: self.u_applied,
            quality: quality::DIVERGED,
            flags: sensor_flags::END_OF_RUN,
            t_pub_ns: self.clock.now_ns(),
            ..Default::default()
        })?;
        self.counters.k = k;
        Ok(TickEnd::Diverged(e))
    }

    fn count_miss(&mut self, k: u64, cause: MissCause) {
        if !matches!(self.cfg.timing, Timing::Clocked(_)) {
            return;
        }
        let now = self.clock.now_ns();
        self.counters.miss(cause, now);
        if self.miss_log.ready(now) {
            let why = match cause {
                MissCause::PlantLate => "the plant was late (y(k−1) out after the deadline, or an in-time command seen after it)".to_string(),
                MissCause::CommandLate => "no valid command by t_k − guard".to_string(),
            };
            let line = format!(
                "missed its desired rate at tick {k}: {why}; {} misses so far ({} plant late, {} command late)",
                self.counters.deadline_misses(),
                self.counters.misses_plant_late,
                self.counters.misses_command_late
            );
            self.sink.log(&line);
        }
    }

    /// Log the watchdog's transitions; the sample flags of the state.
    fn note_safe_state(&mut self, k: u64, state: ActuatorState, u: f64) -> u32 {
        if state == ActuatorState::Safe {
            if !self.in_safe_state {
                let line = format!(
                    "watchdog: no valid command for {} periods at tick {k}; actuator in its safe state u = {u}",
                    self.cfg.watchdog.periods
                );
                self.sink.log(&line);
            }
            self.in_safe_state = true;
            self.last_safe_u = u;
            sensor_flags::SAFE_STATE
        } else {
            if self.in_safe_state {
                self.sink.log(&format!(
                    "watchdog: valid commands again at tick {k}; safe state left"
                ));
            }
            self.in_safe_state = false;
            0
        }
    }

    fn forward_backend_log(&mut self) {
        for line in self.backend.log() {
            self.sink.log(&line);
        }
    }

    /// Publish the stats: at most once a second, or now when `final_sample`.
    pub fn publish_stats(&mut self, final_sample: bool) -> Result<(), LoopError> {
        let now = self.clock.now_ns();
        if !self.stats_throttle.ready(now) && !final_sample {
            return Ok(());
        }
        let stats = self.counters.to_stats(
            now,
            &self.watchdog.counters(),
            self.last_safe_u,
            self.overrun(),
            final_sample,
        );
        self.sink.publish_stats(stats)?;
        Ok(())
    }

    fn overrun(&self) -> Option<OverrunPolicy> {
        match self.cfg.timing {
            Timing::Clocked(Clocked { overrun, .. }) => Some(overrun),
            Timing::Lockstep { .. } => None,
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// The watchdog's counters so far.
    pub fn watchdog(&self) -> crate::watchdog::WatchdogCounters {
        self.watchdog.counters()
    }

    /// The exit summary line.
    pub fn summary(&self) -> String {
        self.counters.summary(&self.watchdog.counters())
    }

    /// The loop's backend, source and sink back, in that order (to drop them in order and
    /// to write the backend's exit report).
    pub fn into_parts(self) -> (B, S, K) {
        (self.backend, self.source, self.sink)
    }
}

/// What a tick led to.
#[derive(Debug, Clone, PartialEq)]
pub enum TickEnd {
    /// Go on with this tick.
    Next(u64),
    /// That was the last tick (the scenario's end, or a stop request).
    Last,
    /// The plant diverged at this tick.
    Diverged(PlantError),
}

/// What one drain of the command queue gave.
#[derive(Debug, Default, Clone, Copy)]
struct Taken {
    accepted: Option<Accepted>,
    sent_in_time_seen_late: bool,
}
