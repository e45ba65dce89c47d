//! One process's start-up: polled every `poll_ns` until its readiness services exist,
//! at most `timeout_ns` ([`ReadyWait`]). A process that already ended with exit 0 did its
//! whole job (a short run, or the launcher was descheduled longer than the run lasted): it
//! was ready, and the supervision sees that it ended.

use hil_common::clock::Clock;

/// One look at a starting process, in the order the checks are made.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReadyEvent {
    /// `hil run` got SIGINT or SIGTERM.
    Interrupted,
    /// The process has ended.
    Ended {
        /// With exit 0.
        success: bool,
    },
    /// The process runs; these of its readiness services do not exist yet (empty: all do).
    Running {
        /// Full names of the missing services.
        missing: Vec<String>,
    },
}

/// How a start-up ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReadyEnd {
    /// Every readiness service exists, or the process already ended with exit 0.
    Ready,
    /// A stop request came first.
    Interrupted,
    /// The process ended with a failure before it was ready.
    EndedEarly,
    /// Still not ready after the timeout; these services were missing.
    TimedOut {
        /// Full names of the missing services.
        missing: Vec<String>,
    },
}

/// What to do after one look.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ReadyStep {
    /// The start-up ended.
    Done(ReadyEnd),
    /// Look again at `until_ns` (ns on the supervisor's clock).
    Poll {
        /// When to look again, ns.
        until_ns: u64,
    },
}

/// The wait for one process's readiness, begun at `start_ns`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReadyWait {
    start_ns: u64,
    timeout_ns: u64,
    poll_ns: u64,
}

impl ReadyWait {
    /// A wait begun at `start_ns` that gives up `timeout_ns` later, looking every `poll_ns` (ns).
    pub fn new(start_ns: u64, timeout_ns: u64, poll_ns: u64) -> Self {
        Self {
            start_ns,
            timeout_ns,
            poll_ns,
        }
    }

    /// The decision on `event`, seen at `now_ns`: the timeout counts only while services
    /// are missing, and only once more than `timeout_ns` has passed.
    pub fn step(&self, event: ReadyEvent, now_ns: u64) -> ReadyStep {
        match event {
            ReadyEvent::Interrupted => ReadyStep::Done(ReadyEnd::Interrupted),
            ReadyEvent::Ended { success: true } => ReadyStep::Done(ReadyEnd::Ready),
            ReadyEvent::Ended { success: false } => ReadyStep::Done(ReadyEnd::EndedEarly),
            ReadyEvent::Running { missing } if missing.is_empty() => {
                ReadyStep::Done(ReadyEnd::Ready)
            }
            ReadyEvent::Running { missing } => {
                if now_ns.saturating_sub(self.start_ns) > self.timeout_ns {
                    ReadyStep::Done(ReadyEnd::TimedOut { missing })
                } else {
                    ReadyStep::Poll {
                        until_ns: now_ns + self.poll_ns,
                    }
                }
            }
        }
    }
}

/// Look with `look` (one [`ReadyEvent`] per call) until the start-up ends, sleeping on
/// `clock` in between; the wait begins now and gives up after `timeout_ns`, looking every
/// `poll_ns` (ns). An error of `look` ends the wait with that error.
pub fn wait_ready<C: Clock, E>(
    clock: &C,
    timeout_ns: u64,
    poll_ns: u64,
    mut look: impl FnMut() -> Result<ReadyEvent, E>,
) -> Result<ReadyEnd, E> {
    let wait = ReadyWait::new(clock.now_ns(), timeout_ns, poll_ns);
    loop {
        let event = look()?;
        match wait.step(event, clock.now_ns()) {
            ReadyStep::Done(end) => return Ok(end),
            ReadyStep::Poll { until_ns } => clock.sleep_until_ns(until_ns),
        }
    }
}
