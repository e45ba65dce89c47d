//! The seam between the field plant and a protocol: [`FieldLink`], what one tick asks of a
//! device (write u, read y, write the heartbeat) within one time budget, and what every link
//! counts and reports about its connection.
//!
//! A link owns its connection, its I/O runtime and its reconnect [`Backoff`](super::backoff::Backoff):
//! while it is down, an exchange returns at once with [`LinkError::Backoff`] until the next
//! attempt is due, so a tick never waits longer than the link's timeout whatever the device
//! does. Implementations: [`crate::modbus::ModbusLink`] (Modbus TCP) and
//! [`crate::opcua::OpcuaLink`] (OPC UA).

use std::time::Duration;

/// One tick's exchange with the device.
pub trait FieldLink {
    /// u as this link writes it (registers, a typed node value).
    type Command: Copy + std::fmt::Debug;

    /// The protocol's name in log lines and reports (`modbus`, `opcua`).
    fn protocol(&self) -> &'static str;

    /// Where the device is (`host:port`, an endpoint URL).
    fn endpoint(&self) -> &str;

    /// Whether the device has a heartbeat to write.
    fn has_heartbeat(&self) -> bool;

    /// Connect now if the link is down and the backoff allows it (within the time budget);
    /// `Err` is the reason the link is down.
    fn connect(&mut self) -> Result<(), String>;

    /// Tick k within one time budget, in this order: write `u`, read y, write `heartbeat`
    /// (when the device has one). A link failure leaves the rest of the exchange undone,
    /// with the same error.
    fn exchange(&mut self, u: &Self::Command, heartbeat: u16) -> Exchange;

    /// Write `u` alone (a command written as soon as it arrives).
    fn write_u(&mut self, u: &Self::Command) -> Result<(), FieldError>;

    /// Connection events since the last call.
    fn take_events(&mut self) -> Vec<LinkEvent>;

    /// The connection counters so far.
    fn counters(&self) -> LinkCounters;
}

/// The results of one [`FieldLink::exchange`].
#[derive(Debug, Clone, PartialEq)]
pub struct Exchange {
    /// The write of u.
    pub write_u: Result<(), FieldError>,
    /// The read of y.
    pub read_y: Result<Reading, FieldError>,
    /// The write of the heartbeat (`Ok` when the device has none).
    pub heartbeat: Result<(), FieldError>,
}

impl Exchange {
    /// Every part failed with the same error (a link that could not carry the exchange).
    pub fn failed(e: &FieldError) -> Self {
        Self {
            write_u: Err(e.clone()),
            read_y: Err(e.clone()),
            heartbeat: Err(e.clone()),
        }
    }

    /// Whether every part succeeded.
    pub fn complete(&self) -> bool {
        self.write_u.is_ok() && self.read_y.is_ok() && self.heartbeat.is_ok()
    }
}

/// y as the device gave it.
#[derive(Debug, Clone, PartialEq)]
pub struct Reading {
    /// y in engineering units.
    pub y: f64,
    /// `None`: the device vouches for the value. `Some(why)`: it came with a status that
    /// says it must not be acted on (an OPC UA Bad or Uncertain status, or a value older
    /// than allowed), and the tick's sample is a bad read.
    pub doubt: Option<String>,
}

/// Why one request of an exchange did not complete.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FieldError {
    /// The device answered and refused (a Modbus exception, an OPC UA Bad status code);
    /// the connection stays up.
    #[error("{0}")]
    Refused(String),
    /// The device answered something that is not the value (too few registers, a value of
    /// another type); the connection stays up.
    #[error("{0}")]
    Malformed(String),
    /// There was no usable connection for it.
    #[error(transparent)]
    Link(#[from] LinkError),
}

/// Why the link could not carry a request.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum LinkError {
    /// Down, and the backoff does not allow an attempt yet.
    #[error("not connected (next attempt in {retry_in_ms:.0} ms; last error: {last})")]
    Backoff {
        /// Time left before the next attempt, ms.
        retry_in_ms: f64,
        /// The failure that took the link down.
        last: String,
    },
    /// Down, and a connect is under way beside the ticks (OPC UA).
    #[error("not connected (connecting; last error: {last})")]
    Connecting {
        /// The failure that took the link down.
        last: String,
    },
    /// The host name did not resolve, the TCP connection was refused or failed, or the
    /// session could not be opened (OPC UA: security, certificates, identity).
    #[error("cannot connect to {addr}: {reason}")]
    Connect {
        /// `host:port`, or the endpoint URL.
        addr: String,
        /// OS, resolver or protocol error text.
        reason: String,
    },
    /// The batch did not complete within the time budget; the connection was dropped.
    #[error("no answer within {timeout_ms} ms")]
    Timeout {
        /// The budget, ms.
        timeout_ms: f64,
    },
    /// The connection broke or the answer was malformed; the connection was dropped.
    #[error("transport: {0}")]
    Transport(String),
}

/// Connection counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct LinkCounters {
    /// Successful connections, the first included.
    pub connects: u64,
    /// Successful connections after the link had been lost.
    pub reconnects: u64,
    /// Connection attempts that failed (refused, unreachable, timed out).
    pub failed_connects: u64,
    /// Live connections dropped after a transport error or a timeout.
    pub connection_losses: u64,
    /// Batches cut by the time budget.
    pub timeouts: u64,
}

/// What happened to the connection during one batch (for the process log).
#[derive(Debug, Clone, PartialEq)]
pub enum LinkEvent {
    /// Connected (`reconnect`: after a loss).
    Connected {
        /// Whether the link had been up before.
        reconnect: bool,
    },
    /// A live connection was dropped.
    Lost(String),
    /// An attempt failed; the next one waits `retry_in`.
    ConnectFailed {
        /// The error text.
        error: String,
        /// The backoff before the next attempt.
        retry_in: Duration,
    },
}
