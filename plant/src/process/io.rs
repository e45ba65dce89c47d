//! The two edges of the plant loop, as traits: commands come in from the controller
//! ([`CommandSource`]), sensor samples and stats go out ([`SensorSink`]). The process
//! implements them over iceoryx2 ([`super::stack`]); the unit tests over a scripted fake.

use hil_common::samples::{ActuatorCommand, SensorSample, Stats};
use hil_common::transport::TransportError;

/// Where the plant's commands come from.
pub trait CommandSource {
    /// Move every command received since the last call into `out`, oldest first.
    fn drain(&mut self, out: &mut Vec<ActuatorCommand>) -> Result<(), TransportError>;
    /// Sleep until a command may have arrived or `timeout_ns` passed, whichever is first.
    fn wait(&mut self, timeout_ns: u64) -> Result<(), TransportError>;
    /// How much later than its timeout [`CommandSource::wait`] may return on an idle host,
    /// ns (its timer's resolution); the loop never asks for a wait that could overshoot
    /// its deadline by it.
    fn wait_granularity_ns(&self) -> u64 {
        0
    }
}

/// Where the plant's samples go.
pub trait SensorSink {
    /// Publish y(k) (and wake its subscribers).
    fn publish(&mut self, sample: SensorSample) -> Result<(), TransportError>;
    /// Publish the plant's counters.
    fn publish_stats(&mut self, stats: Stats) -> Result<(), TransportError>;
    /// Connect the sensor publisher to subscribers that appeared since its last sample, so
    /// that a late one (a restarted controller) gets the history without a new sample.
    fn refresh_connections(&mut self) -> Result<(), TransportError> {
        Ok(())
    }
    /// One line for the process log (stderr in the process).
    fn log(&mut self, line: &str) {
        eprintln!("hil-plant: {line}");
    }
}
