//! The monitor's loop, independent of the transport: wait, drain, record, decide to stop.
//!
//! In the shape of the plant's and the controller's processes: the edge as a trait
//! ([`edge`]: [`SampleSource`], whatever delivers the stack's samples: the iceoryx2
//! subscription in the process, a scripted fake in tests), the timing ([`config`]), the
//! decisions as a state machine without I/O or clock ([`decide`]), and the loop that
//! performs them on an injected `hil_common::clock::Clock` ([`pump_loop`]). The loop only
//! ever reads: it never publishes or notifies, so it cannot slow the control loop down.
//!
//! It stops
//! - when the `END_OF_RUN` sensor sample and its command have both been recorded, and plant
//!   and controller have sent their final stats (waited for at most `grace`: a short run,
//!   lockstep in particular, may end before their first periodic stats, and the final ones
//!   carry what the report needs, e.g. their real-time settings);
//! - `grace` after `END_OF_RUN` if its command never comes;
//! - `grace` after both plant and controller sent their final stats (a run stopped
//!   without `END_OF_RUN`);
//! - `loop_grace` after the loop's processes (plant, controller, the bridge on a host of
//!   several) are gone, once they were seen or when this monitor was restarted mid-run: a monitor
//!   restarted as the run ended subscribes after their last samples and would otherwise
//!   wait for an end it can no longer see;
//! - when the stop flag is set (SIGINT/SIGTERM), after recording what is already queued
//!   and the final stats of every process that sent stats (waited for at most
//!   `stop_grace`): a Ctrl-C reaches plant and controller too, and their final stats,
//!   sent after their last tick, carry the run's last counts (the deadline misses by
//!   cause among them), which their periodic stats of up to a second before do not;
//! - when the source fails.
//!
//! Every batch that brought samples is recorded and the record files flushed before the
//! next wait, and a wait lasts at most `poll` (100 ms), so a killed monitor loses at most
//! the batch it was writing. A failed output file does not stop it: the session gives the
//! file up and records on in memory ([`crate::output`]).

pub mod config;
pub mod decide;
pub mod edge;
pub mod pump_loop;
#[cfg(test)]
mod tests;

pub use config::{LOOP_GRACE, MAX_STOP_GRACE, PumpConfig};
pub use decide::{Action, Decider, Event, Progress};
pub use edge::SampleSource;
pub use pump_loop::{PumpEnd, pump};
