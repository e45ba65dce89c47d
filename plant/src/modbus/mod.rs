//! The field plant over Modbus TCP: a [`FieldLink`](crate::field::FieldLink) whose sensor and
//! actuator are registers of a device (a PLC or remote I/O), mapped by
//! [`hil_common::modbus_map::ModbusSpec`].
//!
//! - [`codec`]: registers ⇄ engineering units (data types, word order, scale and offset);
//! - [`link`]: tokio-modbus's TCP client on an owned current-thread runtime, batches of
//!   requests under one deadline, reconnects;
//! - [`bridge`]: [`ModbusLink`], one tick = one batch (write u, read y, write the
//!   heartbeat), and [`ModbusPlant`];
//! - [`report`]: counters and round-trip percentiles (`modbus.json`).

pub mod bridge;
pub mod codec;
pub mod link;
pub mod report;

pub use bridge::{BridgeError, ModbusLink, ModbusPlant};
pub use report::ModbusReport;
