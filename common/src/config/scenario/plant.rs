//! The `[plant]` table: which plant (emulator or hardware bridge), its parameters, initial
//! state and ranges, the actuator range it enforces, its watchdog and its overrun policy.

use serde::{Deserialize, Serialize};

use super::carma::CarmaSpec;
use super::fmu::FmuSpec;
use crate::config::modbus_map::ModbusSpec;
use crate::config::opcua_map::OpcuaSpec;

/// Which emulator integrates the CSTR, or the hardware bridge.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum PlantKind {
    /// The paper's discrete model, eq (37) (explicit Euler with step Ts).
    #[default]
    Cstr,
    /// The continuous-time CSTR integrated with RK4 and `substeps` sub-steps per period.
    CstrRk4,
    /// Real sensors and actuators over Modbus TCP, mapped by the `[plant.modbus]` table.
    Modbus,
    /// Real sensors and actuators on an OPC UA server, mapped by the `[plant.opcua]` table.
    Opcua,
    /// A co-simulation FMU (FMI 2.0 or 3.0), mapped by the `[plant.fmu]` table.
    Fmu,
    /// A linear CARMA model read from a model file (`hil identify`'s `model.toml`), named by
    /// the `[plant.carma]` table.
    Carma,
}

impl PlantKind {
    /// Whether the plant is software (it can run offline, in `hil simulate`, and in
    /// lockstep).
    pub fn is_emulated(self) -> bool {
        !self.is_field()
    }

    /// Whether the plant is a device in the field (Modbus TCP, OPC UA): it keeps its own
    /// time, so it cannot run in lockstep or offline.
    pub fn is_field(self) -> bool {
        matches!(self, PlantKind::Modbus | PlantKind::Opcua)
    }

    /// Whether the plant is the paper's CSTR computed by the stack itself (`params`, `x0`,
    /// `substeps`, `x1_range` and `x2_range` apply).
    pub fn is_builtin_cstr(self) -> bool {
        matches!(self, PlantKind::Cstr | PlantKind::CstrRk4)
    }

    /// The name used in scenario files and reports.
    pub fn as_str(self) -> &'static str {
        match self {
            PlantKind::Cstr => "cstr",
            PlantKind::CstrRk4 => "cstr-rk4",
            PlantKind::Modbus => "modbus",
            PlantKind::Opcua => "opcua",
            PlantKind::Fmu => "fmu",
            PlantKind::Carma => "carma",
        }
    }
}

/// CSTR parameters of eq (37), all dimensionless.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CstrParams {
    /// Damköhler number D_a.
    pub da: f64,
    /// Activation energy φ_a.
    pub phi: f64,
    /// Heat of reaction coefficient B_a.
    pub b: f64,
    /// Heat transfer coefficient β_a.
    pub beta: f64,
}

impl Default for CstrParams {
    /// The paper's nominal parameters (section 5).
    fn default() -> Self {
        Self {
            da: 0.072,
            phi: 20.0,
            b: 8.0,
            beta: 0.3,
        }
    }
}

/// The plant emulator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantSpec {
    /// Discrete eq (37) or RK4.
    #[serde(default)]
    pub kind: PlantKind,
    /// Nominal parameters.
    #[serde(default)]
    pub params: CstrParams,
    /// Initial state x(0) = (x1, x2), dimensionless.
    #[serde(default)]
    pub x0: [f64; 2],
    /// Input held before the start, u(-1).
    #[serde(default)]
    pub u0: f64,
    /// RK4 sub-steps per sampling period (cstr-rk4 only).
    #[serde(default = "default_substeps")]
    pub substeps: u32,
    /// Physical range of x1 (concentration); leaving it is a divergence.
    #[serde(default = "default_x1_range")]
    pub x1_range: [f64; 2],
    /// Physical range of x2 (temperature); leaving it is a divergence. For `kind = "modbus"`
    /// and `kind = "opcua"`
    /// it is the plausibility range of the measured y: a reading outside it is flagged
    /// `OUT_OF_RANGE`; for `kind = "carma"`, the range of the model's output (offset
    /// included, load and output noise not): leaving it is a divergence. For `kind = "fmu"`
    /// it is not checked (an FMU fails by a failed call or a non-finite output, and its
    /// outputs may be in any unit); it only bounds the default `setpoint_range`.
    #[serde(default = "default_x2_range")]
    pub x2_range: [f64; 2],
    /// The references the loop may be asked to track, units of y: every `[reference]` step
    /// and every live setpoint (`hil setpoint`) must lie in it. Default
    /// ([`PlantSpec::setpoint_range`]): [`CSTR_SETPOINT_RANGE`] for the built-in CSTR,
    /// `x2_range` for the other kinds (an FMU's, a device's or a model's plausible output).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub setpoint_range: Option<[f64; 2]>,
    /// The device and its register map (`kind = "modbus"` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modbus: Option<ModbusSpec>,
    /// The server and its node map (`kind = "opcua"` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opcua: Option<OpcuaSpec>,
    /// The FMU and its variable mapping (`kind = "fmu"` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub fmu: Option<FmuSpec>,
    /// The model file and its noise (`kind = "carma"` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub carma: Option<CarmaSpec>,
    /// Actuator range [u_min, u_max] the plant enforces on every command, whatever the
    /// controller sends (none: unbounded; a Modbus map adds its own limits).
    #[serde(default)]
    pub u_range: Option<[f64; 2]>,
    /// The plant's watchdog: safe state after missed commands.
    #[serde(default)]
    pub watchdog: WatchdogSpec,
    /// What the plant process does after it woke a period or more late (a host stall);
    /// none: [`OverrunPolicy::default_for`] the plant kind. See `docs/timing.md`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub overrun: Option<OverrunPolicy>,
}

/// The default setpoint range of the built-in CSTR, units of y (dimensionless
/// temperature): from the feed temperature (y = 0) to 6. The paper's references lie in 1..5;
/// the discrete model of eq (37) at Ts = 0.3 s loses its stability above y ≈ 6.55 (the
/// Euler map's eigenvalue leaves the unit circle on the hot branch, `static_curve`), so a
/// reference above 6 asks for an operating point the emulated reactor cannot hold, and a
/// typo such as 50 for 5.0 diverges within a few ticks.
pub const CSTR_SETPOINT_RANGE: [f64; 2] = [0.0, 6.0];

/// A reference within this fraction of the setpoint range's width from an edge is warned
/// about (near the edge, a load step or an overshoot leaves the region the plant can hold).
pub const SETPOINT_EDGE_FRACTION: f64 = 0.05;

impl PlantSpec {
    /// The setpoint range in force, units of y: `setpoint_range` when written, else
    /// [`CSTR_SETPOINT_RANGE`] for `cstr` and `cstr-rk4`, else `x2_range`.
    pub fn setpoint_range(&self) -> [f64; 2] {
        self.setpoint_range.unwrap_or(match self.kind {
            PlantKind::Cstr | PlantKind::CstrRk4 => CSTR_SETPOINT_RANGE,
            _ => self.x2_range,
        })
    }

    /// The overrun policy in force: the scenario's, or the kind's default.
    pub fn overrun_policy(&self) -> OverrunPolicy {
        self.overrun
            .unwrap_or_else(|| OverrunPolicy::default_for(self.kind))
    }
}

/// Most RK4 sub-steps per sampling period (`plant.substeps`; the default is 10): every tick
/// integrates all of them, so the limit bounds the plant's work per tick (the 4·10⁹ a u32
/// holds would take minutes per tick at tens of ns per sub-step).
pub const MAX_SUBSTEPS: u32 = 1_000;

fn default_substeps() -> u32 {
    10
}
fn default_x1_range() -> [f64; 2] {
    [-0.5, 1.5]
}
fn default_x2_range() -> [f64; 2] {
    [-50.0, 50.0]
}

impl Default for PlantSpec {
    fn default() -> Self {
        Self {
            kind: PlantKind::Cstr,
            params: CstrParams::default(),
            x0: [0.0, 0.0],
            u0: 0.0,
            substeps: default_substeps(),
            x1_range: default_x1_range(),
            x2_range: default_x2_range(),
            setpoint_range: None,
            modbus: None,
            opcua: None,
            fmu: None,
            carma: None,
            u_range: None,
            watchdog: WatchdogSpec::default(),
            overrun: None,
        }
    }
}

/// What the plant process does when it wakes a period or more late (`[plant] overrun`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum OverrunPolicy {
    /// Every missed tick is computed back to back, as fast as the host allows.
    CatchUp,
    /// The schedule holds: the overdue ticks are not published; the plant is advanced
    /// through them with the held command, counted, and goes on at the next due tick.
    Skip,
    /// Emulated time pauses while the host is stalled: the schedule's origin moves by the
    /// stall and nothing is skipped.
    Slip,
}

impl OverrunPolicy {
    /// The default of a plant kind: `skip` for a hardware bridge (a real device does not
    /// wait for us), `slip` for the emulator, an FMU and a CARMA model (a scaled run then
    /// measures the software, not the host's stalls).
    pub fn default_for(kind: PlantKind) -> Self {
        match kind {
            PlantKind::Modbus | PlantKind::Opcua => Self::Skip,
            PlantKind::Cstr | PlantKind::CstrRk4 | PlantKind::Fmu | PlantKind::Carma => Self::Slip,
        }
    }

    /// The name used in scenario files and reports.
    pub fn as_str(self) -> &'static str {
        match self {
            Self::CatchUp => "catch_up",
            Self::Skip => "skip",
            Self::Slip => "slip",
        }
    }
}

/// The plant's watchdog (`[plant.watchdog]`, see `hil_plant::watchdog`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WatchdogSpec {
    /// Consecutive missed periods before the actuator goes to its safe state, >= 1.
    #[serde(default = "default_watchdog_periods")]
    pub periods: u32,
    /// Safe actuator value (units of u). None and `hold = false`: the scenario's initial
    /// input `plant.u0`, where the plant started at rest.
    #[serde(default)]
    pub safe_value: Option<f64>,
    /// Hold the last applied value (clamped to `plant.u_range`, which is then required)
    /// instead of going to a safe value.
    #[serde(default)]
    pub hold: bool,
}

fn default_watchdog_periods() -> u32 {
    5
}

impl Default for WatchdogSpec {
    fn default() -> Self {
        Self {
            periods: default_watchdog_periods(),
            safe_value: None,
            hold: false,
        }
    }
}
