//! The decisions of `hil run`'s supervisor, without processes and without a clock: every
//! one is a function of what was observed and of the time it was observed at (`now_ns`,
//! ns on the supervisor's clock), and returns what to do. [`super::stack`] does the process
//! handling around them and reads the time only through an injected
//! [`hil_common::clock::Clock`], so the unit tests drive each path on a
//! [`hil_common::clock::ManualClock`] with scripted processes.
//!
//! - [`ready`]: one process's start-up, until its readiness services exist
//!   ([`ready::ReadyWait`]): ready, ended before it was ready, not ready in time, or a stop
//!   request;
//! - [`backoff`]: the restarts of one process and the doubling wait before each
//!   ([`backoff::Restarts`]);
//! - [`supervision`]: the running stack, one poll round at a time
//!   ([`supervision::Supervisor`]): restarts, the bridge, processes on other hosts that are
//!   gone, a lost monitor, the grace after the first process finished, the end of the run;
//! - [`stop`]: the stop request to every process and the kill of those still running after
//!   the grace ([`stop::StopGrace`]).

pub mod backoff;
pub mod ready;
pub mod stop;
pub mod supervision;
#[cfg(test)]
mod tests;

/// `s` seconds in ns, as `Duration::from_secs_f64` rounds them (s >= 0, finite).
pub fn secs_to_ns(s: f64) -> u64 {
    std::time::Duration::from_secs_f64(s).as_nanos() as u64
}
