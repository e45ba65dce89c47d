//! The hardware bridge: a [`PlantBackend`](crate::PlantBackend) whose sensor and actuator
//! are registers of a Modbus TCP device (a PLC or remote I/O), mapped by
//! [`hil_common::modbus_map::ModbusSpec`].
//!
//! - [`codec`]: registers ⇄ engineering units (data types, word order, scale and offset);
//! - [`actuator`]: the guard that keeps every written command finite and inside the limits;
//! - [`backoff`]: the reconnect delays;
//! - [`link`]: tokio-modbus's TCP client on an owned current-thread runtime, batches of
//!   requests under one deadline, reconnects;
//! - [`bridge`]: [`ModbusPlant`], one tick = write u, read y, write the heartbeat;
//! - [`report`]: counters and round-trip percentiles (`modbus.json`).

pub mod actuator;
pub mod backoff;
pub mod bridge;
pub mod codec;
pub mod link;
pub mod report;

pub use bridge::{BridgeError, ModbusPlant};
pub use report::{BridgeCounters, ModbusReport};
