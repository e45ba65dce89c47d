//! The two edges of the controller loop, as traits: sensor samples and setpoints come in
//! ([`SensorSource`]), commands and stats go out ([`CommandSink`]). The process implements
//! them over iceoryx2 ([`super::stack`]); the unit tests over a scripted fake.

use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use hil_common::transport::TransportError;

/// Where the controller's inputs come from.
pub trait SensorSource {
    /// Sleep until the plant notified a sample, or `timeout_ns` passed; consumes the
    /// notifications.
    fn wait(&mut self, timeout_ns: u64) -> Result<(), TransportError>;
    /// Consume pending notifications without sleeping (before a poll, so that one that
    /// arrives in between stays pending: a spurious wake-up at worst, never a lost one).
    fn consume_notifications(&mut self) -> Result<(), TransportError>;
    /// Move every sensor sample received since the last call into `out`, oldest first.
    fn drain_samples(&mut self, out: &mut Vec<SensorSample>) -> Result<(), TransportError>;
    /// Move every setpoint received since the last call into `out`, oldest first.
    fn drain_setpoints(&mut self, out: &mut Vec<Setpoint>) -> Result<(), TransportError>;
}

/// Where the controller's outputs go.
pub trait CommandSink {
    /// Publish u(k) (and wake the plant).
    fn publish(&mut self, command: ActuatorCommand) -> Result<(), TransportError>;
    /// Publish the controller's counters.
    fn publish_stats(&mut self, stats: Stats) -> Result<(), TransportError>;
    /// One line for the process log (stderr in the process).
    fn log(&mut self, line: &str) {
        eprintln!("hil-controller: {line}");
    }
}
