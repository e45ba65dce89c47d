//! The field plant over OPC UA: a [`FieldLink`](crate::field::FieldLink) whose sensor and
//! actuator are variables of an OPC UA server (a PLC, a DCS, a soft-PLC), mapped by
//! [`hil_common::opcua_map::OpcuaSpec`]. The client is async-opcua's (pure-Rust crypto).
//!
//! - [`codec`]: node values ⇄ engineering units, node ids;
//! - [`session`]: security, trust by thumbprint, identity, the check of the map's nodes;
//! - [`link`]: [`OpcuaLink`], one tick = one Write (u, heartbeat) and one Read (y), connects
//!   beside the ticks;
//! - [`report`]: counters, statuses, value ages, round trips (`opcua.json`);
//! - [`inspect`]: reading nodes and browsing by hand (`hil probe`).

pub mod codec;
pub mod inspect;
pub mod link;
pub mod report;
pub mod session;

use hil_common::scenario::Scenario;

pub use codec::UNode;
pub use link::{OpcuaError, OpcuaLink};
pub use report::OpcuaReport;

use crate::field::actuator::Actuator;
use crate::field::{FieldPlant, Plausible};

/// The exit report's file in the run directory.
pub const REPORT_FILE: &str = "opcua.json";

/// A plant made of real sensors and actuators on an OPC UA server.
pub type OpcuaPlant = FieldPlant<OpcuaLink, UNode>;

/// Why an OPC UA plant cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum OpcuaPlantError {
    /// The scenario's plant is not `kind = "opcua"` with a `[plant.opcua]` table.
    #[error("the scenario's plant is not kind = \"opcua\" with a [plant.opcua] table")]
    NotOpcua,
    /// The actuator limits admit no value of the node's type.
    #[error("plant.opcua: {0}")]
    Limits(#[from] crate::field::actuator::Unrepresentable),
    /// The link.
    #[error(transparent)]
    Link(#[from] OpcuaError),
}

impl FieldPlant<OpcuaLink, UNode> {
    /// The plant a validated scenario describes (`kind = "opcua"`). Nothing is connected
    /// yet: [`OpcuaLink::connect_checked`] (through [`Self::link_mut`]) tries once and checks
    /// the nodes, and every tick retries while the link is down.
    pub fn from_scenario(sc: &Scenario) -> Result<Self, OpcuaPlantError> {
        let spec = sc.plant.opcua.as_ref().ok_or(OpcuaPlantError::NotOpcua)?;
        let link = OpcuaLink::new(spec, sc.ts)?;
        let actuator = Actuator::new(UNode::of(&spec.u), spec.u_min, spec.u_max, sc.plant.u0)?;
        Ok(Self::new(
            link,
            actuator,
            sc.ts,
            Plausible {
                range: sc.plant.x2_range,
                y0: sc.plant.x0[1],
            },
        ))
    }

    /// The exit report.
    pub fn report(&self) -> OpcuaReport {
        OpcuaReport::of(self)
    }
}
