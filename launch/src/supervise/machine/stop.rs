//! The stop of what still runs after a stop request (a signal to `hil run`, a failure):
//! the signal goes to every process, each has the grace to exit, the rest are to be killed
//! ([`StopGrace`], [`stop_within`]).

use hil_common::clock::Clock;

/// A process that can be asked to stop.
pub trait Stoppable {
    /// What a signal or a look at the process can fail with.
    type Error;
    /// Send `signal` if it still runs.
    fn signal(&mut self, signal: i32) -> Result<(), Self::Error>;
    /// It still runs (reaps it if it has ended).
    fn is_running(&mut self) -> Result<bool, Self::Error>;
}

/// What to do after one look at the stopping processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StopStep {
    /// None runs any more.
    AllExited,
    /// The grace is over: kill those still running.
    KillRest,
    /// Look again at `until_ns` (ns on the supervisor's clock).
    Poll {
        /// When to look again, ns.
        until_ns: u64,
    },
}

/// The grace after a stop request sent at `start_ns`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct StopGrace {
    start_ns: u64,
    grace_ns: u64,
    poll_ns: u64,
}

impl StopGrace {
    /// A grace of `grace_ns` from `start_ns`, looked at every `poll_ns` (ns).
    pub fn new(start_ns: u64, grace_ns: u64, poll_ns: u64) -> Self {
        Self {
            start_ns,
            grace_ns,
            poll_ns,
        }
    }

    /// The decision at `now_ns`, when some process still runs (`any_running`) or none does.
    pub fn step(&self, any_running: bool, now_ns: u64) -> StopStep {
        if !any_running {
            StopStep::AllExited
        } else if now_ns.saturating_sub(self.start_ns) >= self.grace_ns {
            StopStep::KillRest
        } else {
            StopStep::Poll {
                until_ns: now_ns + self.poll_ns,
            }
        }
    }
}

/// Send `signal` to every process of `procs`, give them `grace_ns` to exit (looking every
/// `poll_ns`, sleeping on `clock`) and return the indices of those still running after it,
/// which the caller kills.
pub fn stop_within<C: Clock, P: Stoppable>(
    clock: &C,
    procs: &mut [P],
    signal: i32,
    grace_ns: u64,
    poll_ns: u64,
) -> Result<Vec<usize>, P::Error> {
    for p in procs.iter_mut() {
        p.signal(signal)?;
    }
    let grace = StopGrace::new(clock.now_ns(), grace_ns, poll_ns);
    loop {
        let mut running = Vec::new();
        for (i, p) in procs.iter_mut().enumerate() {
            if p.is_running()? {
                running.push(i);
            }
        }
        match grace.step(!running.is_empty(), clock.now_ns()) {
            StopStep::AllExited => return Ok(Vec::new()),
            StopStep::KillRest => return Ok(running),
            StopStep::Poll { until_ns } => clock.sleep_until_ns(until_ns),
        }
    }
}
