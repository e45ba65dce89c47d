//! The backend of each plant kind, opened before the run and said on stdout: a field
//! device's first connect (a failure is retried with backoff while the loop runs, a refusal
//! stops the run before it starts), an identified model's orders, an FMU's variables.

use std::path::Path;

use hil_common::Scenario;
use hil_common::clock::MonotonicClock;

use super::schedule::Timing;
use crate::carma::{CarmaError, CarmaPlant};
use crate::fmu::{FmuError, FmuPlant};
use crate::modbus::{BridgeError, ModbusPlant};
use crate::opcua::link::FirstConnect;
use crate::opcua::{OpcuaPlant, OpcuaPlantError};

/// An OPC UA plant that cannot run.
#[derive(Debug, thiserror::Error)]
pub enum OpcuaOpenError {
    /// The scenario's `[plant.opcua]` does not make a plant.
    #[error(transparent)]
    Scenario(#[from] OpcuaPlantError),
    /// The server refused the first connect (a node not as the map says, a refused
    /// certificate or identity): refused before the run.
    #[error("{device}: {why}")]
    Refused {
        /// The server's endpoint.
        device: String,
        /// What the server said.
        why: String,
    },
}

/// The first connect of a field plant, said before the run: `connected` on stdout, or why
/// not on stderr (then retried with backoff while the loop runs).
fn announce(protocol: &str, device: &str, first: Result<(), String>, detail: &str) {
    match first {
        Ok(()) => println!("hil-plant: {protocol} {device}: connected{detail}"),
        Err(why) => eprintln!(
            "hil-plant: {protocol} {device}: {why}; retrying with backoff while the loop runs"
        ),
    }
}

/// The Modbus plant of a validated `kind = "modbus"` scenario, after its first connect.
pub fn modbus(sc: &Scenario) -> Result<ModbusPlant, BridgeError> {
    let mut plant = ModbusPlant::from_scenario(sc)?;
    let first = plant.connect();
    announce("modbus", plant.device(), first, "");
    Ok(plant)
}

/// The OPC UA plant of a validated `kind = "opcua"` scenario, after its first connect
/// (with its security in the line that says it).
pub fn opcua(sc: &Scenario) -> Result<OpcuaPlant, OpcuaOpenError> {
    let mut plant = OpcuaPlant::from_scenario(sc)?;
    let first = match plant.link_mut().connect_checked() {
        Err(FirstConnect::Refused(why)) => {
            let device = plant.device().to_string();
            return Err(OpcuaOpenError::Refused { device, why });
        }
        Err(FirstConnect::Down(why)) => Err(why),
        Ok(()) => Ok(()),
    };
    let security = format!(" ({})", plant.link().security().label());
    announce("opcua", plant.device(), first, &security);
    Ok(plant)
}

/// The identified CARMA model of a validated `kind = "carma"` scenario, its orders said.
pub fn carma(sc: &Scenario) -> Result<CarmaPlant, CarmaError> {
    let plant = CarmaPlant::from_scenario(sc)?;
    let m = plant.model();
    let (na, nb, nc) = m.orders();
    println!(
        "hil-plant: carma {} (na = {na}, nb = {nb}, nc = {nc}, d = {}), e(k) of variance {} seeded {}",
        plant.file().display(),
        m.d,
        plant.noise_variance(),
        plant.seed()
    );
    Ok(plant)
}

/// The co-simulation FMU of a validated `kind = "fmu"` scenario, its step cost compared
/// with the wall-clock period of `timing` (none in lockstep), its variables said; `out`
/// receives `fmu_outputs.csv` when outputs are recorded.
pub fn fmu(sc: &Scenario, out: Option<&Path>, timing: &Timing) -> Result<FmuPlant, FmuError> {
    let wall_period_ns = match timing {
        Timing::Clocked(c) => c.period_ns,
        Timing::Lockstep { .. } => 0,
    };
    let plant = FmuPlant::from_scenario(sc, out, wall_period_ns, Box::new(MonotonicClock))?;
    let i = plant.info();
    println!(
        "hil-plant: fmu {} (FMI {}, {}, {} steps of {} s per period), u -> `{}`, y <- `{}`",
        i.model_name, i.fmi_version, i.file, i.steps_per_period, i.step_size_s, i.input, i.output
    );
    Ok(plant)
}
