//! The two ends of a round trip, whatever carries it.
//!
//! The ping side is the plant (sends [`SensorSample`], waits for the [`ActuatorCommand`]),
//! the pong side the controller. Every transport implements both traits; the drivers in
//! `ping.rs` and `pong.rs` are the same for all of them.

use hil_common::samples::{ActuatorCommand, SensorSample};

/// The plant's end.
pub trait PingLink {
    /// Send sensor sample `s` and wake the other side.
    fn send(&mut self, s: &SensorSample) -> anyhow::Result<()>;
    /// The next command, waiting (sleeping or spinning, per transport) until `deadline_ns`
    /// (CLOCK_MONOTONIC); `None` if none came by then.
    fn recv(&mut self, deadline_ns: u64) -> anyhow::Result<Option<ActuatorCommand>>;
}

/// The controller's end.
pub trait PongLink {
    /// The next sensor sample, waiting at most about `slice_ns` (a transport that can only
    /// block without a timeout may wait longer); `None` if none came.
    fn recv(&mut self, slice_ns: u64) -> anyhow::Result<Option<SensorSample>>;
    /// Send command `c` and wake the other side.
    fn send(&mut self, c: &ActuatorCommand) -> anyhow::Result<()>;
}
