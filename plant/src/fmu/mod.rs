//! Plants from FMUs: an FMI 2.0 or FMI 3.0 co-simulation FMU as the stack's plant, behind
//! the same [`crate::PlantBackend`] seam as the emulator, so that lockstep, the overrun
//! policies, the watchdog and the reports apply unchanged.
//!
//! ```no_run
//! use hil_common::Scenario;
//! use hil_common::clock::MonotonicClock;
//! use hil_plant::PlantBackend;
//! use hil_plant::fmu::FmuPlant;
//!
//! let sc = Scenario::from_file(std::path::Path::new("scenarios/fmu/cstr.toml")).unwrap();
//! let mut plant = FmuPlant::from_scenario(&sc, None, 0, Box::new(MonotonicClock)).unwrap();
//! let y0 = plant.tick(0, sc.plant.u0).unwrap().y;
//! let y1 = plant.tick(1, 0.5).unwrap().y; // u = 0.5 held over [0, Ts]
//! # let _ = (y0, y1);
//! ```
//!
//! Split by concern:
//! - [`archive`]: the `.fmu` zip checked (names, links, sizes) and unpacked into a private
//!   directory that is removed on drop;
//! - [`description`]: `modelDescription.xml` of either version in one shape;
//! - [`bind`]: the scenario's `[plant.fmu]` table checked against the description;
//! - [`fmi2`], [`fmi3`]: the C functions of each standard, resolved from the FMU's shared
//!   library, and one instance; [`slave`]: either behind one interface;
//! - [`hang`]: the guard that ends the plant when DoStep never returns;
//! - [`log`]: the FMU's log callback (to the plant's standard error, i.e. `plant.log`);
//! - [`plant`]: [`FmuPlant`], the backend, and its report `fmu.json`.
//!
//! Loading an FMU runs its native code inside the plant process, with the plant's rights.

pub mod archive;
pub mod bind;
pub mod description;
pub mod fmi2;
pub mod fmi3;
pub mod hang;
pub mod log;
pub mod plant;
pub mod slave;

pub use archive::{Unpacked, unpack};
pub use bind::{BindError, Binding, bind, open};
pub use description::{Causality, FmiVersion, ModelDescription, VarType, Variable};
pub use plant::{FmuError, FmuInfo, FmuPlant, FmuReport, OUTPUTS_FILE, REPORT_FILE};
pub use slave::{CallError, Failure, LoadError, Slave};
