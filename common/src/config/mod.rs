//! The configuration a run is made of, as read from (and written to) TOML files.
//!
//! - [`scenario`]: scenario files (model, law, tuning, plant, reference, events);
//! - [`launchfile`]: launch files of `hil run` (stack, time mode, processes, real-time);
//! - [`modbus_map`]: the register map of a Modbus TCP plant;
//! - [`opcua_map`]: the node map of an OPC UA plant;
//! - [`error`]: the errors of all three, naming file, field and value;
//! - [`read`]: reading them (and `trajectory.csv`) within a size limit.
//!
//! The crate root re-exports the four modules, so that their paths stay
//! `hil_common::scenario`, `hil_common::launchfile`, `hil_common::modbus_map`, `hil_common::opcua_map` and
//! `hil_common::error`.

pub mod error;
pub mod launchfile;
pub mod modbus_map;
pub mod opcua_map;
pub mod read;
pub mod scenario;
