//! The plants a scenario can run without hardware (`hil simulate`, lockstep): the built-in
//! CSTR, FMUs and CARMA models, as one [`PlantBackend`].

use std::path::Path;

use hil_common::Scenario;
use hil_common::clock::MonotonicClock;

use crate::backend::PlantBackend;
use crate::carma::{CarmaError, CarmaPlant};
use crate::emulator::Emulator;
use crate::fmu::{FmuError, FmuPlant};

/// Why a software plant could not be built.
#[derive(Debug, thiserror::Error)]
pub enum SoftwareError {
    /// The FMU was refused.
    #[error(transparent)]
    Fmu(#[from] FmuError),
    /// The CARMA model file was refused.
    #[error(transparent)]
    Carma(#[from] CarmaError),
}

/// The software plant of a validated scenario whose `plant.kind` is emulated
/// ([`hil_common::scenario::PlantKind::is_emulated`]); `out` receives an FMU's recorded
/// outputs.
///
/// # Panics
/// For a hardware plant (`kind = "modbus"` or `"opcua"`).
pub fn from_scenario(
    sc: &Scenario,
    out: Option<&Path>,
) -> Result<Box<dyn PlantBackend>, SoftwareError> {
    use hil_common::scenario::PlantKind;
    Ok(match sc.plant.kind {
        PlantKind::Cstr | PlantKind::CstrRk4 => Box::new(Emulator::from_scenario(sc)),
        PlantKind::Fmu => Box::new(FmuPlant::from_scenario(
            sc,
            out,
            0,
            Box::new(MonotonicClock),
        )?),
        PlantKind::Carma => Box::new(CarmaPlant::from_scenario(sc)?),
        PlantKind::Modbus | PlantKind::Opcua => {
            panic!("software::from_scenario: a field plant (Modbus, OPC UA) is hardware")
        }
    })
}
