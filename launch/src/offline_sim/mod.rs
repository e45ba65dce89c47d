//! The offline simulator: the live stack's own loops in one process, deterministic. The
//! plant process's [`PlantLoop`] and the controller process's [`ControlLoop`] run in
//! lockstep over the in-memory [`edge`] instead of iceoryx2, on a [`ManualClock`], and the
//! monitor's [`Recorder`] pairs their samples into the trajectory rows and indices, in the
//! order fixed by `docs/timing.md`:
//!
//! ```text
//! u_prev = u(−1) = plant.u0
//! for k in 0 .. N:
//!     y(k)  = plant.tick(k, u_prev)      // x(k) = f(x(k−1), u(k−1)), then measure
//!     u(k)  = controller.step(k, y(k))   // one RST iteration
//!     u_prev = guard(u(k))               // the plant's actuator guard: clamp to plant.u_range
//! ```
//!
//! A lockstep run of the live stack is the same code over other edges, so its trajectory
//! equals this one bit for bit by construction.
//!
//! ```
//! use hil_common::Scenario;
//! use hil_launch::offline_sim::simulate;
//!
//! let sc = Scenario::from_toml_str("samples = 50\n[controller]\nlaw = \"uhpc\"\nny = 6\nlambda = 4.0\n", "example").unwrap();
//! let r = simulate(&sc).unwrap();
//! assert_eq!(r.rows.len(), 50);
//! assert!(r.diverged_at_s.is_none());
//! ```

pub mod edge;
#[cfg(test)]
mod golden;

use hil_common::Scenario;
use hil_common::clock::{ManualClock, MonotonicClock};
use hil_common::scenario::PlantKind;
use hil_common::trajectory::TrajectoryRow;
use hil_controller::indices::PerformanceIndices;
use hil_controller::process::{ControlLoop, Wake};
use hil_controller::{Controller, DesignError, phi_params};
use hil_monitor::recorder::{Recorder, RecorderConfig};
use hil_plant::carma::CarmaPlant;
use hil_plant::fmu::FmuPlant;
use hil_plant::process::{Outcome, PlantLoop, PlantLoopConfig, ProcessBackend, Timing};
use hil_plant::{Emulator, PlantError};
use serde::Serialize;

/// Why a scenario cannot be simulated offline.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The plant is hardware (`plant.kind = "modbus"` or `"opcua"`): there is nothing to
    /// simulate offline.
    #[error(
        "field `plant.kind` = \"{kind}\": a hardware plant cannot be simulated offline: run it \
         with `hil run`, or simulate a copy of the scenario with kind = \"cstr\""
    )]
    HardwarePlant {
        /// The scenario's `plant.kind`.
        kind: &'static str,
    },
    /// More samples than the simulator keeps rows for.
    #[error(
        "field `samples` = {samples}: at most {MAX_SIM_SAMPLES} for the offline simulator \
         (MAX_SIM_SAMPLES: it keeps every row in memory, 40 B each); run longer experiments live \
         with `hil run`, whose monitor streams them to disk"
    )]
    TooManySamples {
        /// The scenario's `samples`.
        samples: u64,
    },
    /// The scenario's law cannot be designed.
    #[error(transparent)]
    Design(#[from] DesignError),
    /// The scenario's software plant cannot be built (an FMU, a CARMA model file).
    #[error("{0}")]
    Fmu(String),
    /// The loops stopped with an error of their own (a plant error other than divergence,
    /// the lockstep timeout): a defect of the simulator, never of the scenario.
    #[error("the offline loops failed: {0}")]
    Loop(String),
}

/// Most samples an offline run simulates (`samples`): 10 million rows, 400 MB.
pub const MAX_SIM_SAMPLES: u64 = 10_000_000;

/// The outcome of one offline run.
#[derive(Debug, Clone)]
pub struct SimResult {
    /// One row per completed sample.
    pub rows: Vec<TrajectoryRow>,
    /// Indices over the completed samples.
    pub indices: PerformanceIndices,
    /// Time of divergence, seconds (None if the run completed).
    pub diverged_at_s: Option<f64>,
    /// Why the plant diverged.
    pub diverged_reason: Option<String>,
}

/// `indices.json`: the indices (ise, iae, isu, tvc, var_du, var_u, var_y, var_phi, samples)
/// and the divergence time.
#[derive(Debug, Clone, Serialize)]
pub struct IndicesFile {
    /// The indices of the completed samples.
    #[serde(flatten)]
    pub indices: PerformanceIndices,
    /// Divergence time, seconds, or null.
    pub diverged_at_s: Option<f64>,
}

impl SimResult {
    /// The content of `indices.json`.
    pub fn indices_file(&self) -> IndicesFile {
        IndicesFile {
            indices: self.indices,
            diverged_at_s: self.diverged_at_s,
        }
    }
}

/// The plant loop's lockstep timeout offline, ns: the in-memory controller answers within
/// the same call, so only a controller that answers nothing would reach it.
const SIM_LOCKSTEP_TIMEOUT_NS: u64 = 1_000_000_000;

/// Run a validated scenario.
///
/// The plant is the built-in CSTR, the scenario's FMU or its CARMA model, each run by
/// the same `PlantLoop` as in the plant process. A field plant (`plant.kind = "modbus"` or `"opcua"`) is
/// refused ([`SimError::HardwarePlant`]): it is the hardware, there is nothing to simulate
/// offline.
pub fn simulate(sc: &Scenario) -> Result<SimResult, SimError> {
    if !sc.plant.kind.is_emulated() {
        return Err(SimError::HardwarePlant {
            kind: sc.plant.kind.as_str(),
        });
    }
    if sc.samples > MAX_SIM_SAMPLES {
        return Err(SimError::TooManySamples {
            samples: sc.samples,
        });
    }
    let controller = Controller::from_scenario(sc)?;
    let refused = |e: &dyn std::fmt::Display| SimError::Fmu(e.to_string());
    match sc.plant.kind {
        PlantKind::Cstr | PlantKind::CstrRk4 => run(sc, controller, Emulator::from_scenario(sc)),
        PlantKind::Carma => {
            let plant = CarmaPlant::from_scenario(sc).map_err(|e| refused(&e))?;
            run(sc, controller, plant)
        }
        PlantKind::Fmu => {
            let plant = FmuPlant::from_scenario(sc, None, 0, Box::new(MonotonicClock))
                .map_err(|e| refused(&e))?;
            run(sc, controller, plant)
        }
        PlantKind::Modbus | PlantKind::Opcua => Err(SimError::HardwarePlant {
            kind: sc.plant.kind.as_str(),
        }),
    }
}

/// The plant loop over `plant` and the control loop over `controller`, in lockstep over the
/// in-memory edge, recorded by the monitor's recorder.
fn run<B: ProcessBackend>(
    sc: &Scenario,
    controller: Controller,
    plant: B,
) -> Result<SimResult, SimError> {
    let clock = ManualClock::new(0);
    let mut recorder = Recorder::new(RecorderConfig::new(sc.ts, phi_params(sc)));
    // Every row stays in memory (MAX_SIM_SAMPLES): allocated once, 40 B each.
    recorder.reserve_rows(sc.samples as usize);
    let wire = edge::Wire::shared(recorder);
    let control = ControlLoop::new(
        controller,
        Wake::Event,
        0,
        edge::ControllerIn::new(wire.clone()),
        edge::ControllerOut::new(wire.clone()),
        clock.clone(),
        Box::new(|| false),
    );
    let cfg = PlantLoopConfig::from_scenario(
        sc,
        Timing::Lockstep {
            timeout_ns: SIM_LOCKSTEP_TIMEOUT_NS,
        },
    );
    let mut plant_loop = PlantLoop::new(
        plant,
        edge::PlantIn::new(wire.clone(), control, clock.clone()),
        edge::PlantOut::new(wire.clone()),
        clock,
        Box::new(|| false),
        cfg,
    );
    let outcome = plant_loop.run();
    let (_, mut plant_in, _) = plant_loop.into_parts();
    // The plant's last sample (END_OF_RUN, or DIVERGED) is answered as the live controller
    // answers it: its command completes the last row.
    let answered = plant_in.pump();
    let loop_err = |e: &dyn std::fmt::Display| SimError::Loop(e.to_string());
    let outcome = outcome.map_err(|e| loop_err(&e))?;
    answered.map_err(|e| loop_err(&e))?;
    let mut control = plant_in.into_control();
    control.publish_stats(true).map_err(|e| loop_err(&e))?;
    let mut w = wire.borrow_mut();
    let diverged = match outcome {
        Outcome::Done => None,
        Outcome::Diverged(PlantError::Diverged { t_s, reason, .. }) => Some((t_s, reason)),
        Outcome::Diverged(e) => return Err(loop_err(&e)),
    };
    Ok(SimResult {
        rows: w.recorder.take_rows(),
        indices: w.recorder.indices(),
        diverged_at_s: diverged.as_ref().map(|d| d.0),
        diverged_reason: diverged.map(|d| d.1),
    })
}
