//! [`FmuPlant`]: a co-simulation FMU behind [`PlantBackend`].
//!
//! - Before the first tick: the parameters and start values of `[plant.fmu]` are set, the
//!   input u is set to `plant.u0`, and the FMU is initialised at t = 0; tick 0 measures
//!   its outputs as initialised.
//! - Tick k ≥ 1 sets u(k−1) on the input and makes `steps_per_period` DoStep calls of
//!   h = Ts / N from t_{k−1} = (k−1)·Ts (the step's start is computed from the tick, never
//!   accumulated), then reads y(k) = output + load(k) + noise(k), with the scenario's load
//!   and noise events as for the emulator.
//! - A DoStep that returns Discard, Error or Fatal, or a non-finite output, is a
//!   divergence: the run ends with the tick, the function, the status and the FMU's last
//!   message (under FMI an instance cannot go on after an error). It is repeated for every
//!   later tick.
//! - The cost of every tick's DoStep calls is recorded (the "plant step" histogram of the
//!   report), and the ticks whose steps took longer than the period are counted.

use std::io::Write;
use std::path::{Path, PathBuf};

use hil_common::Scenario;
use hil_common::clock::Clock;
use hil_common::histogram::{LatencyHistogram, Summary, Unit};
use serde::Serialize;

use super::archive::Unpacked;
use super::bind::{self, BindError, Binding};
use super::hang::HangGuard;
use super::slave::{CallError, LoadError, Slave};
use crate::backend::{Measurement, PlantBackend, PlantError};
use crate::events::EventSchedule;
use crate::noise::OutputNoise;

/// Name of the recorded outputs' file in the run directory.
pub const OUTPUTS_FILE: &str = "fmu_outputs.csv";
/// Name of the FMU plant's report in the run directory.
pub const REPORT_FILE: &str = "fmu.json";

/// Why an FMU plant could not be built.
#[derive(Debug, thiserror::Error)]
pub enum FmuError {
    /// The archive or the mapping was refused.
    #[error(transparent)]
    Bind(#[from] BindError),
    /// The library could not be loaded or instantiated.
    #[error("{path}: {source}")]
    Load {
        /// The archive.
        path: String,
        /// What failed.
        source: LoadError,
    },
    /// A call before the first tick failed.
    #[error("{path}: {action}: {source}")]
    Setup {
        /// The archive.
        path: String,
        /// What the plant was doing (e.g. "setting plant.fmu.parameters.K").
        action: String,
        /// The failed call.
        source: Box<CallError>,
    },
    /// A library of `plant.fmu.preload` could not be loaded.
    #[error("field `plant.fmu.preload` = {path:?}: cannot load: {reason}")]
    Preload {
        /// The library.
        path: String,
        /// The loader's message.
        reason: String,
    },
    /// `fmu_outputs.csv` could not be created.
    #[error("{path}: cannot create: {source}")]
    Outputs {
        /// The file.
        path: String,
        /// The OS error.
        source: std::io::Error,
    },
}

/// What ran: the FMU's identity and the mapping (the head of `fmu.json`).
#[derive(Debug, Clone, Serialize)]
pub struct FmuInfo {
    /// The archive.
    pub file: String,
    /// SHA-256 of the archive.
    pub sha256: String,
    /// "2.0" or "3.0".
    pub fmi_version: String,
    /// Model name.
    pub model_name: String,
    /// Model identifier.
    pub model_identifier: String,
    /// Generating tool.
    pub generation_tool: Option<String>,
    /// GUID (FMI 2) or instantiation token (FMI 3).
    pub guid: String,
    /// The input that receives u.
    pub input: String,
    /// The output read as y.
    pub output: String,
    /// Further recorded outputs.
    pub record: Vec<String>,
    /// DoStep calls per period.
    pub steps_per_period: u32,
    /// Step size of each call, s.
    pub step_size_s: f64,
}

/// How the run ended for the FMU, if it failed.
#[derive(Debug, Clone, Serialize)]
pub struct FmuFailure {
    /// The tick.
    pub k: u64,
    /// The FMI function.
    pub function: String,
    /// Its status, or "non-finite output".
    pub status: String,
    /// The FMU's last log message.
    pub last_log: Option<String>,
}

/// `fmu.json`: what ran, the step cost and how it ended.
#[derive(Debug, Clone, Serialize)]
pub struct FmuReport {
    /// Identity and mapping.
    #[serde(flatten)]
    pub info: FmuInfo,
    /// Cost of each tick's DoStep calls, µs.
    pub plant_step_us: Summary,
    /// Ticks whose DoStep calls took longer than the period.
    pub steps_slower_than_period: u64,
    /// The period the steps are compared with, µs of wall clock (the sampling period over
    /// the time scale; 0 in lockstep and offline).
    pub period_us: f64,
    /// The failure that ended the run, if any.
    pub failure: Option<FmuFailure>,
}

/// A co-simulation FMU as the plant.
pub struct FmuPlant {
    // Dropped first: the guard's thread ends, then the instance is freed and its library
    // unloaded before the unpack directory is removed.
    guard: HangGuard,
    slave: Slave,
    fmu: Unpacked,
    binding: Binding,
    info: FmuInfo,
    ts: f64,
    h: f64,
    steps: u32,
    schedule: EventSchedule,
    noise: OutputNoise,
    next_k: u64,
    failed: Option<PlantError>,
    failure: Option<FmuFailure>,
    clock: Box<dyn Clock + Send>,
    step_cost: LatencyHistogram,
    slower_than_period: u64,
    last_step_ns: u64,
    wall_period_ns: u64,
    values: Vec<f64>,
    vrs: Vec<u32>,
    outputs: Option<(PathBuf, std::io::BufWriter<std::fs::File>)>,
    // Last: unloaded after the FMU's library.
    _preloaded: Vec<libloading::os::unix::Library>,
}

impl std::fmt::Debug for FmuPlant {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FmuPlant")
            .field("info", &self.info)
            .field("next_k", &self.next_k)
            .finish_non_exhaustive()
    }
}

impl FmuPlant {
    /// The FMU plant a validated scenario with `kind = "fmu"` describes, initialised and
    /// ready for tick 0. `out`: the directory of `fmu_outputs.csv` when outputs are
    /// recorded; `wall_period_ns`: the wall-clock period the step cost is compared with
    /// (0: none, in lockstep and offline); `clock` times the DoStep calls.
    pub fn from_scenario(
        sc: &Scenario,
        out: Option<&Path>,
        wall_period_ns: u64,
        clock: Box<dyn Clock + Send>,
    ) -> Result<Self, FmuError> {
        let spec = sc
            .plant
            .fmu
            .as_ref()
            .expect("a validated kind = \"fmu\" scenario has its [plant.fmu] table");
        let (fmu, binding) = bind::open(spec)?;
        let path = fmu.source.display().to_string();
        let mut preloaded = Vec::new();
        for lib in &spec.preload {
            // SAFETY: loading runs the library's initialisers; the scenario names it for the
            // FMU, which runs with the plant's rights anyway.
            let l = unsafe {
                libloading::os::unix::Library::open(
                    Some(lib),
                    libloading::os::unix::RTLD_NOW | libloading::os::unix::RTLD_GLOBAL,
                )
            }
            .map_err(|e| FmuError::Preload {
                path: lib.display().to_string(),
                reason: e.to_string(),
            })?;
            preloaded.push(l);
        }
        let mut slave = Slave::instantiate(&fmu, &binding.library, "plant", spec.logging, true)
            .map_err(|source| FmuError::Load {
                path: path.clone(),
                source,
            })?;
        let setup = |action: String| {
            let path = path.clone();
            move |source| FmuError::Setup {
                path,
                action,
                source: Box::new(source),
            }
        };
        for (var, value) in &binding.settings {
            slave
                .set(var.vr, var.ty, value)
                .map_err(setup(format!("setting `{}`", var.name)))?;
        }
        slave
            .set_real(binding.input.vr, sc.plant.u0)
            .map_err(setup(format!(
                "setting the input `{}` to plant.u0",
                binding.input.name
            )))?;
        slave
            .enter_initialization(0.0)
            .map_err(setup("initialising".into()))?;
        slave
            .exit_initialization()
            .map_err(setup("initialising".into()))?;
        let d = &fmu.description;
        let steps = spec.steps_per_period;
        let h = sc.ts / f64::from(steps);
        let info = FmuInfo {
            file: path.clone(),
            sha256: fmu.sha256.clone(),
            fmi_version: d.fmi_version.as_str().to_string(),
            model_name: d.model_name.clone(),
            model_identifier: binding.model_identifier.clone(),
            generation_tool: d.generation_tool.clone(),
            guid: d.guid.clone(),
            input: binding.input.name.clone(),
            output: binding.output.name.clone(),
            record: binding.record.iter().map(|v| v.name.clone()).collect(),
            steps_per_period: steps,
            step_size_s: h,
        };
        let outputs = match out {
            Some(dir) if !binding.record.is_empty() => {
                let p = dir.join(OUTPUTS_FILE);
                let f = std::fs::File::create(&p).map_err(|source| FmuError::Outputs {
                    path: p.display().to_string(),
                    source,
                })?;
                let mut w = std::io::BufWriter::new(f);
                let head: Vec<&str> = binding.record.iter().map(|v| v.name.as_str()).collect();
                let _ = writeln!(w, "k,t,{}", head.join(","));
                Some((p, w))
            }
            _ => None,
        };
        let mut vrs = vec![binding.output.vr];
        vrs.extend(binding.record.iter().map(|v| v.vr));
        let timeout = spec
            .step_timeout_s
            .unwrap_or_else(|| hil_common::scenario::fmu::default_step_timeout_s(sc.ts));
        Ok(Self {
            guard: HangGuard::start(
                std::time::Duration::from_secs_f64(timeout),
                slave.log_sink(),
            ),
            values: vec![0.0; vrs.len()],
            vrs,
            slave,
            fmu,
            binding,
            info,
            ts: sc.ts,
            h,
            steps,
            schedule: EventSchedule::from_scenario(sc),
            noise: OutputNoise::new(sc.seed),
            next_k: 0,
            failed: None,
            failure: None,
            clock,
            // Up to a minute per tick.
            step_cost: LatencyHistogram::new(60_000_000_000),
            slower_than_period: 0,
            last_step_ns: 0,
            wall_period_ns,
            outputs,
            _preloaded: preloaded,
        })
    }

    /// What ran.
    pub fn info(&self) -> &FmuInfo {
        &self.info
    }

    /// The unpacked FMU.
    pub fn unpacked(&self) -> &Unpacked {
        &self.fmu
    }

    /// The report: identity, step cost, failure.
    pub fn report(&self) -> FmuReport {
        FmuReport {
            info: self.info.clone(),
            plant_step_us: self.step_cost.summary(Unit::Us),
            steps_slower_than_period: self.slower_than_period,
            period_us: self.wall_period_ns as f64 / 1e3,
            failure: self.failure.clone(),
        }
    }

    /// The DoStep cost histogram, ns.
    pub fn step_cost(&self) -> &LatencyHistogram {
        &self.step_cost
    }

    fn fail(
        &mut self,
        k: u64,
        function: &str,
        status: String,
        last_log: Option<String>,
    ) -> PlantError {
        let reason = match &last_log {
            Some(l) => format!("{function} returned {status} (the FMU's last message: {l})"),
            None => format!("{function} returned {status}"),
        };
        self.failure = Some(FmuFailure {
            k,
            function: function.to_string(),
            status,
            last_log,
        });
        let e = PlantError::Diverged {
            k,
            t_s: k as f64 * self.ts,
            reason,
        };
        self.failed = Some(e.clone());
        e
    }

    fn call_failed(&mut self, k: u64, e: CallError) -> PlantError {
        self.fail(
            k,
            e.function,
            e.failure.to_string(),
            e.last_log.map(|l| l.to_string()),
        )
    }

    /// Advance from t_{k−1} to t_k with u held.
    fn advance(&mut self, k: u64, u: f64) -> Result<(), PlantError> {
        if let Err(e) = self.slave.set_real(self.binding.input.vr, u) {
            return Err(self.call_failed(k, e));
        }
        let t0 = (k - 1) as f64 * self.ts;
        let started = self.clock.now_ns();
        self.guard.enter(k);
        for j in 0..self.steps {
            let t = t0 + f64::from(j) * self.h;
            if let Err(e) = self.slave.do_step(t, self.h) {
                self.guard.leave();
                return Err(self.call_failed(k, e));
            }
        }
        self.guard.leave();
        let cost = self.clock.now_ns().saturating_sub(started);
        self.last_step_ns = cost;
        self.step_cost.record(cost);
        if self.wall_period_ns > 0 && cost > self.wall_period_ns {
            self.slower_than_period += 1;
        }
        Ok(())
    }
}

impl PlantBackend for FmuPlant {
    fn tick(&mut self, k: u64, u_prev: f64) -> Result<Measurement, PlantError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        if k != self.next_k {
            return Err(PlantError::OutOfOrder {
                expected: self.next_k,
                got: k,
            });
        }
        if k > 0 {
            if !u_prev.is_finite() {
                let e = PlantError::Diverged {
                    k,
                    t_s: k as f64 * self.ts,
                    reason: format!("input u(k-1) = {u_prev} is not finite"),
                };
                self.failed = Some(e.clone());
                return Err(e);
            }
            self.advance(k, u_prev)?;
        }
        if let Err(e) = self.slave.get_reals(&self.vrs, &mut self.values) {
            return Err(self.call_failed(k, e));
        }
        let raw = self.values[0];
        if !raw.is_finite() {
            let name = self.binding.output.name.clone();
            return Err(self.fail(
                k,
                "the output",
                format!("`{name}` = {raw}, not a finite number"),
                self.slave.last_log().map(|l| l.to_string()),
            ));
        }
        if let Some((_, w)) = &mut self.outputs {
            let _ = write!(w, "{k},{}", k as f64 * self.ts);
            for v in &self.values[1..] {
                let _ = write!(w, ",{v}");
            }
            let _ = writeln!(w);
        }
        self.next_k = k + 1;
        Ok(self
            .schedule
            .measure(&mut self.noise, k, raw, u_prev, [f64::NAN, raw]))
    }

    fn period_s(&self) -> f64 {
        self.ts
    }

    fn last_work_ns(&self) -> u64 {
        self.last_step_ns
    }
}

impl Drop for FmuPlant {
    fn drop(&mut self) {
        if let Some((_, w)) = &mut self.outputs {
            let _ = w.flush();
        }
        if self.failure.is_none() {
            let _ = self.slave.terminate();
        }
    }
}
