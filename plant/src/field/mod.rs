//! The field plant: a [`PlantBackend`](crate::PlantBackend) whose sensor and actuator are on a
//! device in the field (a PLC, remote I/O, a DCS), one implementation of the tick for every
//! protocol, and the seam a protocol implements.
//!
//! - [`link`]: [`FieldLink`], one tick's exchange with the device (write u, read y, write
//!   the heartbeat), and the connection's errors, events and counters;
//! - [`plant`]: [`FieldPlant`], the tick over any link: guard, qualities, last good y,
//!   counters, round trips;
//! - [`actuator`]: the guard that keeps every written command finite and inside the limits
//!   in the device's data type;
//! - [`backoff`]: the reconnect delays;
//! - [`counters`]: what a field plant counts.
//!
//! The protocols: [`crate::modbus`] (Modbus TCP) and [`crate::opcua`] (OPC UA).

pub mod actuator;
pub mod backoff;
pub mod counters;
pub mod link;
pub mod plant;

pub use counters::FieldCounters;
pub use link::{Exchange, FieldError, FieldLink, LinkCounters, LinkError, LinkEvent, Reading};
pub use plant::{FieldPlant, NO_HEARTBEAT, Plausible};
