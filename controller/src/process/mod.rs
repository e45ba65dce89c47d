//! The controller process as a library: its loop ([`ControlLoop`]), the wake-up strategies
//! ([`wake`]), the loop's two edges as traits ([`SensorSource`], [`CommandSink`]) with their
//! iceoryx2 implementations ([`stack`]). The `hil-controller` binary only parses its
//! arguments ([`cli`]) and wires these together; the clock is passed in, so the unit tests drive the
//! loop with a manual clock and no iceoryx2.
//!
//! Per sensor sample: t_recv = now, `Controller::step(k, y)` timed around it, publish the
//! command. A sample with a bad quality or a non-finite y is not fed to the law: the last
//! command is held (`HELD`) and the input counted as rejected. Setpoints apply from the next
//! iteration on. A restarted controller receives the sensor service's history first and
//! re-enters bumplessly from it (`Controller::resume`), answering only the newest sample.

pub mod cli;
pub mod control_loop;
pub mod io;
pub mod stack;
#[cfg(test)]
mod tests;
pub mod wake;

pub use cli::ControllerArgs;
pub use control_loop::{ControlLoop, Counters, Outcome, WAIT_SLICE_NS};
pub use io::{CommandSink, SensorSource};
pub use wake::{PlantSchedule, PredictiveStep, Wake};
