//! The offline simulator: the same controller and plant code the live processes run, in one
//! process, deterministic, in the order fixed by `docs/timing.md`:
//!
//! ```text
//! u_prev = u(−1) = plant.u0
//! for k in 0 .. N:
//!     y(k)  = plant.tick(k, u_prev)      // x(k) = f(x(k−1), u(k−1)), then measure
//!     u(k)  = controller.step(k, y(k))   // one RST iteration
//!     u_prev = guard(u(k))               // the plant's actuator guard: clamp to plant.u_range
//! ```
//!
//! A lockstep run of the live stack performs exactly these calls in the same order, so its
//! trajectory equals this one bit for bit.

#[cfg(test)]
mod golden;

use hil_common::Scenario;
use hil_common::trajectory::TrajectoryRow;
use hil_controller::indices::{IndexAccumulator, PerformanceIndices};
use hil_controller::{Controller, DesignError, phi_params};
use hil_plant::PlantError;
use hil_plant::watchdog::Watchdog;
use serde::Serialize;

/// Why a scenario cannot be simulated offline.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    /// The plant is hardware (`plant.kind = "modbus"`): there is nothing to simulate offline.
    #[error(
        "field `plant.kind` = \"modbus\": a hardware plant cannot be simulated offline: run it \
         with `hil run`, or simulate a copy of the scenario with kind = \"cstr\""
    )]
    HardwarePlant,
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

/// Run a validated scenario.
///
/// The plant is the built-in CSTR, the scenario's FMU or its CARMA model
/// ([`hil_plant::software`]). A Modbus
/// plant (`plant.kind = "modbus"`) is refused ([`SimError::HardwarePlant`]): it is
/// the hardware, there is nothing to simulate offline.
pub fn simulate(sc: &Scenario) -> Result<SimResult, SimError> {
    if !sc.plant.kind.is_emulated() {
        return Err(SimError::HardwarePlant);
    }
    if sc.samples > MAX_SIM_SAMPLES {
        return Err(SimError::TooManySamples {
            samples: sc.samples,
        });
    }
    let mut controller = Controller::from_scenario(sc)?;
    let mut plant =
        hil_plant::software::from_scenario(sc, None).map_err(|e| SimError::Fmu(e.to_string()))?;
    let mut acc = IndexAccumulator::new(phi_params(sc));
    let mut rows = Vec::with_capacity(sc.samples as usize);
    let mut u_prev = sc.plant.u0;
    let [lo, hi] = sc
        .plant
        .u_range
        .unwrap_or([f64::NEG_INFINITY, f64::INFINITY]);
    let mut guard = Watchdog::new(sc.plant.watchdog, lo, hi, sc.plant.u0);
    let mut diverged = None;
    for k in 0..sc.samples {
        let m = match plant.tick(k, u_prev) {
            Ok(m) => m,
            Err(PlantError::Diverged { t_s, reason, .. }) => {
                diverged = Some((t_s, reason));
                break;
            }
            Err(e) => unreachable!("ticks are issued in order: {e}"),
        };
        // As the live controller does: the law's memory follows what the plant applied.
        controller.note_applied(m.u_applied);
        let out = controller.step(k, m.y);
        let row = TrajectoryRow {
            t: sc.time_of(k),
            y_r: out.y_r,
            y: m.y,
            u: out.u,
            du: out.du,
        };
        acc.push(&row);
        rows.push(row);
        // The plant's guard, as in the live plant process: the command is applied at the
        // next tick, clamped to plant.u_range (no-op without a range).
        u_prev = guard.decide(k + 1, Some(out.u), u_prev).u;
    }
    Ok(SimResult {
        rows,
        indices: acc.finish(),
        diverged_at_s: diverged.as_ref().map(|d| d.0),
        diverged_reason: diverged.map(|d| d.1),
    })
}
