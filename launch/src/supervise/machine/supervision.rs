//! The running stack, one poll round at a time: [`Supervisor::round`] takes what was seen
//! of every process ([`Observation`]) at `now_ns` and returns the [`Action`]s in the order
//! they are to be done, the last one a [`Action::Wait`] or [`Action::Finish`].
//!
//! A round, in order: a stop request ends the run; the bridge that ended is started again
//! after its backoff (unless the run is finishing or its restarts are used up); processes on
//! other hosts gone for longer than the finish grace end the run; each local process that
//! failed is restarted after its backoff if its policy says so, a failed monitor leaves the
//! loop running unobserved, any other failure ends the run; from the first clean exit on,
//! pending restarts are cancelled and the run ends when all have exited, or fails when some
//! still run after the finish grace.

use hil_common::clock::Clock;
use hil_common::launchfile::{RestartPolicy, Role};

use super::backoff::Restarts;

/// How one process was seen in a round.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChildState {
    /// It runs.
    Running,
    /// It exited with status 0.
    Succeeded,
    /// It exited non-zero or was killed by a signal.
    Failed {
        /// Its exit code when that says it ran to the end but lost output
        /// ([`hil_common::exit_code::OUT_OF_SPACE`], [`hil_common::exit_code::OUTPUT_UNWRITABLE`]).
        lost_output: Option<u8>,
    },
}

/// What one poll round saw.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Observation {
    /// `hil run` got SIGINT or SIGTERM.
    pub signal: bool,
    /// This host's bridge has ended (`None`: no bridge).
    pub bridge_ended: Option<bool>,
    /// Every readiness mark of the processes on other hosts exists (`None`: none runs
    /// elsewhere).
    pub remote_present: Option<bool>,
    /// Each local process, in start order.
    pub children: Vec<ChildState>,
}

/// A line the supervisor says on the way (the caller words it, with pids and statuses).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Notice {
    /// The bridge ended; it is started again in `wait_s` (restart `attempt` of the maximum).
    BridgeRestarting {
        /// Which restart this is, from 1.
        attempt: u32,
        /// The wait before it, s.
        wait_s: f64,
    },
    /// Process `index` failed; it is started again in `wait_s` (restart `attempt` of `of`).
    Restarting {
        /// The process (start order).
        index: usize,
        /// Which restart this is, from 1.
        attempt: u32,
        /// Restarts allowed.
        of: u32,
        /// The wait before it, s.
        wait_s: f64,
    },
    /// The monitor `index` ended with exit `code`: some of its files could not be written.
    MonitorLostOutput {
        /// The monitor (start order).
        index: usize,
        /// Its exit code.
        code: u8,
    },
    /// The monitor `index` failed: the loop runs on unobserved.
    MonitorLost {
        /// The monitor (start order).
        index: usize,
    },
    /// The pending restart of process `index` is cancelled: the run is finishing.
    RestartCancelled {
        /// The process (start order).
        index: usize,
    },
}

/// How the supervision ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Verdict {
    /// Every process exited (the caller checks how).
    Completed,
    /// `hil run` got a stop request.
    Interrupted,
    /// The bridge ended and is not started again, after `restarts` restarts.
    BridgeFailed {
        /// Restarts made.
        restarts: u32,
    },
    /// The processes on the other hosts were gone for longer than the finish grace.
    RemoteGone,
    /// Process `index` failed and is not started again, after `restarts` restarts.
    ChildFailed {
        /// The process (start order).
        index: usize,
        /// Restarts made.
        restarts: u32,
    },
    /// These processes still ran the finish grace after the first one finished.
    StillRunning {
        /// The processes (start order).
        running: Vec<usize>,
    },
}

/// One thing to do.
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    /// Say this.
    Say(Notice),
    /// Start the bridge again.
    RestartBridge,
    /// Start process `index` again (a monitor with `--resume`).
    Restart(usize),
    /// Sleep until `until_ns` (ns on the supervisor's clock), then observe again.
    Wait {
        /// When the next round begins, ns.
        until_ns: u64,
    },
    /// The supervision is over.
    Finish(Verdict),
}

/// The intervals of the supervision, ns.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Interval of the poll rounds while something has a deadline or must be polled (a
    /// pending restart, the finish grace, processes on other hosts), ns.
    pub poll_ns: u64,
    /// Longest wait of a round while nothing is pending, ns: the edge's wait ends early
    /// when a local process ends or a stop request comes ([`StackEdge::wait_until`]), so
    /// this only bounds how late an exit the edge cannot signal is seen.
    pub idle_ns: u64,
    /// From the first clean exit (or processes on other hosts gone): time left to the
    /// others, ns.
    pub finish_grace_ns: u64,
    /// Restarts of a bridge that ends mid-run.
    pub bridge_max_restarts: u32,
    /// The wait before a bridge's first restart, s (doubled with each restart).
    pub bridge_backoff_s: f64,
}

/// What a failed process means for the run.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Failure {
    /// It is started again (it counts as running).
    Restarting,
    /// A monitor: the loop runs on unobserved.
    Unobserved,
    /// The run ends.
    Fatal(Verdict),
}

/// One local process as the supervision sees it.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Slot {
    role: Role,
    on_failure: bool,
    restarts: Restarts,
}

/// The state of the supervision of one stack.
#[derive(Debug, Clone, PartialEq)]
pub struct Supervisor {
    timing: Timing,
    slots: Vec<Slot>,
    bridge: Option<Restarts>,
    first_exit_ns: Option<u64>,
    remote_gone_ns: Option<u64>,
    monitor_lost: bool,
}

impl Supervisor {
    /// The supervision of the processes `children` (role and restart policy, in start
    /// order), with a bridge or not.
    pub fn new(timing: Timing, children: &[(Role, RestartPolicy)], bridge: bool) -> Self {
        Self {
            slots: children
                .iter()
                .map(|&(role, p)| Slot {
                    role,
                    on_failure: p.on_failure,
                    restarts: Restarts::new(p.max_restarts, p.backoff_s),
                })
                .collect(),
            bridge: bridge
                .then(|| Restarts::new(timing.bridge_max_restarts, timing.bridge_backoff_s)),
            timing,
            first_exit_ns: None,
            remote_gone_ns: None,
            monitor_lost: false,
        }
    }

    /// The decisions of one poll round that saw `obs` at `now_ns`.
    pub fn round(&mut self, obs: &Observation, now_ns: u64) -> Vec<Action> {
        let mut out = Vec::new();
        match self.decide(obs, now_ns, &mut out) {
            Some(v) => out.push(Action::Finish(v)),
            None => out.push(Action::Wait {
                until_ns: self.next_round_ns(obs, now_ns),
            }),
        }
        out
    }

    /// When the next round is due: [`Timing::idle_ns`] away while nothing is pending, but no
    /// later than the earliest due restart; [`Timing::poll_ns`] away while the run is
    /// finishing, processes on other hosts are watched (their marks are polled) or a
    /// restart is due sooner.
    fn next_round_ns(&self, obs: &Observation, now_ns: u64) -> u64 {
        let polled = self.first_exit_ns.is_some()
            || self.remote_gone_ns.is_some()
            || obs.remote_present.is_some();
        let step = if polled {
            self.timing.poll_ns
        } else {
            self.timing.idle_ns.max(self.timing.poll_ns)
        };
        let due = self
            .slots
            .iter()
            .map(|s| s.restarts)
            .chain(self.bridge)
            .filter_map(|r| r.due_ns)
            .min();
        let next = now_ns + step;
        match due {
            Some(t) => next.min(t.max(now_ns)),
            None => next,
        }
    }

    fn decide(&mut self, obs: &Observation, now: u64, out: &mut Vec<Action>) -> Option<Verdict> {
        if obs.signal {
            return Some(Verdict::Interrupted);
        }
        if let Some(v) = self.bridge_round(obs.bridge_ended == Some(true), now, out) {
            return Some(v);
        }
        if let Some(present) = obs.remote_present {
            match (present, self.remote_gone_ns) {
                (false, None) => self.remote_gone_ns = Some(now),
                (true, Some(_)) => self.remote_gone_ns = None,
                _ => {}
            }
            if self
                .remote_gone_ns
                .is_some_and(|t| now.saturating_sub(t) > self.timing.finish_grace_ns)
            {
                return Some(Verdict::RemoteGone);
            }
        }
        let mut running = Vec::new();
        for (index, state) in obs.children.iter().enumerate() {
            match *state {
                ChildState::Running => running.push(index),
                ChildState::Succeeded => {
                    self.first_exit_ns.get_or_insert(now);
                }
                ChildState::Failed { lost_output } => {
                    match self.on_failure(index, lost_output, now, out) {
                        Failure::Restarting => running.push(index),
                        Failure::Unobserved => {}
                        Failure::Fatal(v) => return Some(v),
                    }
                }
            }
        }
        if self.first_exit_ns.is_some() {
            // The run is finishing: a pending restart would start a process that never
            // sees the end of the scenario.
            for (index, s) in self.slots.iter_mut().enumerate() {
                if s.restarts.cancel() {
                    out.push(Action::Say(Notice::RestartCancelled { index }));
                }
            }
        }
        for (index, s) in self.slots.iter_mut().enumerate() {
            if s.restarts.take_due(now) {
                out.push(Action::Restart(index));
            }
        }
        if running.is_empty() {
            return Some(Verdict::Completed);
        }
        if self
            .first_exit_ns
            .is_some_and(|t| now.saturating_sub(t) > self.timing.finish_grace_ns)
        {
            return Some(Verdict::StillRunning { running });
        }
        None
    }

    /// The bridge's part of a round: restart it after its backoff, or end the run.
    fn bridge_round(&mut self, ended: bool, now: u64, out: &mut Vec<Action>) -> Option<Verdict> {
        let finishing = self.first_exit_ns.is_some();
        let b = self.bridge.as_mut()?;
        if !b.pending() && ended {
            if finishing || b.exhausted() {
                return Some(Verdict::BridgeFailed { restarts: b.made });
            }
            let attempt = b.made + 1;
            let wait_s = b.schedule(now);
            out.push(Action::Say(Notice::BridgeRestarting { attempt, wait_s }));
        }
        if b.take_due(now) {
            out.push(Action::RestartBridge);
        }
        None
    }

    /// Process `index` was seen failed: schedule its restart, note a lost monitor, or end
    /// the run. A process whose restart is pending is looked at again in every round.
    fn on_failure(
        &mut self,
        index: usize,
        lost_output: Option<u8>,
        now: u64,
        out: &mut Vec<Action>,
    ) -> Failure {
        let slot = &mut self.slots[index];
        // A monitor that lost output (exit 3/4) recorded to the end: done.
        let finished_monitor = slot.role == Role::Monitor && lost_output.is_some();
        if self.first_exit_ns.is_none()
            && slot.on_failure
            && !slot.restarts.exhausted()
            && !finished_monitor
        {
            if !slot.restarts.pending() {
                let attempt = slot.restarts.made + 1;
                let wait_s = slot.restarts.schedule(now);
                out.push(Action::Say(Notice::Restarting {
                    index,
                    attempt,
                    of: slot.restarts.max,
                    wait_s,
                }));
            }
            Failure::Restarting
        } else if slot.role == Role::Monitor {
            // The loop does not depend on its observer: run on, fail at the end.
            if !self.monitor_lost {
                out.push(Action::Say(match lost_output {
                    Some(code) => Notice::MonitorLostOutput { index, code },
                    None => Notice::MonitorLost { index },
                }));
                self.monitor_lost = true;
            }
            Failure::Unobserved
        } else {
            Failure::Fatal(Verdict::ChildFailed {
                index,
                restarts: slot.restarts.made,
            })
        }
    }
}

/// The running stack's side of the supervision: what [`supervise`] observes and does.
pub trait StackEdge {
    /// What observing or acting can fail with.
    type Error;
    /// One look at the stop flag, the bridge, the remote marks and every local process.
    fn observe(&mut self) -> Result<Observation, Self::Error>;
    /// Say a notice, or restart the bridge or a process (never [`Action::Wait`] or
    /// [`Action::Finish`]).
    fn act(&mut self, action: &Action) -> Result<(), Self::Error>;
    /// Sleep until `until_ns` on `clock`, or less: an edge that learns of an exit or a stop
    /// request as it happens (SIGCHLD, SIGINT, SIGTERM) ends the wait then, so that the next
    /// round sees it at once. By default it sleeps the whole time.
    fn wait_until<C: Clock>(&mut self, clock: &C, until_ns: u64) -> Result<(), Self::Error> {
        clock.sleep_until_ns(until_ns);
        Ok(())
    }
}

/// Poll rounds of `machine` over `edge` on `clock` until the supervision ends.
pub fn supervise<E: StackEdge, C: Clock>(
    machine: &mut Supervisor,
    edge: &mut E,
    clock: &C,
) -> Result<Verdict, E::Error> {
    loop {
        let obs = edge.observe()?;
        for action in machine.round(&obs, clock.now_ns()) {
            match action {
                Action::Wait { until_ns } => edge.wait_until(clock, until_ns)?,
                Action::Finish(v) => return Ok(v),
                other => edge.act(&other)?,
            }
        }
    }
}
