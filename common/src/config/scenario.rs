//! Scenario files: what one run computes (model, law, tuning, plant, reference, events).
//!
//! A scenario is TOML. Every field has a paper default except the controller law, so that
//! `fig4.toml` is a dozen lines. [`Scenario::from_toml_str`] parses and validates; every
//! error names the file, the field and the bad value.
//!
//! Timing convention (the one of `docs/timing.md`): an event time `t` (seconds) takes
//! effect at the first sample `k` with `k·Ts >= t` (see [`tick_of`]).

use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::config::error::ConfigError;
use crate::config::modbus_map::ModbusSpec;

/// Sampling period of the paper's CSTR design model, seconds (section 5).
pub const PAPER_TS: f64 = 0.3;

/// The first sample index `k` with `k·ts >= t` (both in seconds).
///
/// A relative tolerance of 1e-9 of a period absorbs the round-off of `t / ts`
/// (so that 150 s at 0.3 s is k = 500, not 501).
pub fn tick_of(t: f64, ts: f64) -> u64 {
    if t <= 0.0 {
        return 0;
    }
    (t / ts - 1e-9).ceil().max(0.0) as u64
}

/// Time of sample k for period `ts`, seconds: k·Ts rounded to the nanosecond (so that
/// 814 · 0.3 is 244.2, not 244.20000000000002). Every `t` column uses it.
pub fn sample_time(k: u64, ts: f64) -> f64 {
    (k as f64 * ts * 1e9).round() / 1e9
}

/// One run of the stack or of the offline simulator.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Free-form name, used in reports.
    #[serde(default = "default_name")]
    pub name: String,
    /// Sampling period, seconds.
    #[serde(default = "default_ts")]
    pub ts: f64,
    /// Number of samples N to run (k = 0..N-1).
    #[serde(default = "default_samples")]
    pub samples: u64,
    /// Seed of the output-noise generator.
    #[serde(default)]
    pub seed: u64,
    /// Design model the controller is computed from (defaults to the paper's CSTR model).
    #[serde(default)]
    pub model: ModelSpec,
    /// Control law and tuning.
    pub controller: ControllerSpec,
    /// The plant (emulator parameters and initial state).
    #[serde(default)]
    pub plant: PlantSpec,
    /// Reference schedule.
    #[serde(default)]
    pub reference: ReferenceSpec,
    /// Disturbances, noise and parameter changes.
    #[serde(default)]
    pub events: Vec<Event>,
    /// Excitation for identification experiments (none by default).
    #[serde(default)]
    pub excitation: Option<ExcitationSpec>,
}

/// A PRBS added to the actuator command for identification experiments.
///
/// `open_loop = false` (default) adds it as a dither to the output of the stabilizing law;
/// `open_loop = true` replaces the law: u(k) = `offset` + PRBS(k).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExcitationSpec {
    /// Amplitude A: the PRBS takes the values ±A (units of u).
    pub amplitude: f64,
    /// Samples each PRBS bit is held (>= 1); longer holds excite lower frequencies.
    #[serde(default = "default_hold")]
    pub hold: u32,
    /// Seed of the shift register (any value; 0 is mapped to 1).
    #[serde(default = "default_prbs_seed")]
    pub seed: u32,
    /// Replace the law by offset + PRBS.
    #[serde(default)]
    pub open_loop: bool,
    /// Open-loop level of u (default: plant.u0).
    #[serde(default)]
    pub offset: Option<f64>,
}

fn default_hold() -> u32 {
    5
}
fn default_prbs_seed() -> u32 {
    1
}

fn default_name() -> String {
    "unnamed".into()
}
fn default_ts() -> f64 {
    PAPER_TS
}
fn default_samples() -> u64 {
    2000
}

/// CARMA/CARIMA design model `A y = q^-d B u + C ξ` (paper eq 1 / eq 13).
///
/// Coefficients are in powers of q^-1, q^0 first; `a[0]` and `c[0]` must be 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// A(q^-1), monic, q^0 first.
    pub a: Vec<f64>,
    /// B(q^-1), q^0 first (b[0] != 0 unless the delay is folded in).
    pub b: Vec<f64>,
    /// C(q^-1), monic, roots inside the unit circle.
    #[serde(default = "one")]
    pub c: Vec<f64>,
    /// Delay d >= 1, samples.
    #[serde(default = "one_usize")]
    pub d: usize,
    /// Incremental (CARIMA, eq 13) design: the law computes Δu (default true).
    #[serde(default = "yes")]
    pub incremental: bool,
}

fn one() -> Vec<f64> {
    vec![1.0]
}
fn one_usize() -> usize {
    1
}
fn yes() -> bool {
    true
}

impl Default for ModelSpec {
    /// The paper's identified CSTR model (section 5, Ts = 0.3 s).
    fn default() -> Self {
        Self {
            a: vec![1.0, -1.8419, 0.8422],
            b: vec![0.0900, -0.0888],
            c: vec![1.0, -0.0681, -0.0401],
            d: 1,
            incremental: true,
        }
    }
}

/// The control laws the stack offers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum LawKind {
    /// Unrestricted horizon predictive control (eqs 12/14, designed by eqs 15-21).
    Uhpc,
    /// Generalized predictive control (Clarke, Mohtadi, Tuffs 1987), C = 1.
    Gpc,
    /// Generalized minimum variance: UHPC with Ny = d.
    Gmv,
    /// Minimum variance: UHPC with Ny = d and λ = 0.
    Mv,
    /// Discrete incremental PID in RST form.
    Pid,
}

impl ControllerSpec {
    /// A law with horizon `ny` and weighting `lambda`, everything else at its default (no
    /// PID gains, no limits, unstable designs refused).
    pub fn new(law: LawKind, ny: Option<usize>, lambda: f64) -> Self {
        Self {
            law,
            ny,
            nu: None,
            lambda,
            kp: None,
            ki: None,
            kd: None,
            tf: None,
            limits: Limits::default(),
            allow_unstable: false,
        }
    }
}

impl LawKind {
    /// Lower-case name as used in files and on the command line.
    pub fn as_str(self) -> &'static str {
        match self {
            LawKind::Uhpc => "uhpc",
            LawKind::Gpc => "gpc",
            LawKind::Gmv => "gmv",
            LawKind::Mv => "mv",
            LawKind::Pid => "pid",
        }
    }
}

impl std::str::FromStr for LawKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.to_ascii_lowercase().as_str() {
            "uhpc" => Ok(LawKind::Uhpc),
            "gpc" => Ok(LawKind::Gpc),
            "gmv" => Ok(LawKind::Gmv),
            "mv" => Ok(LawKind::Mv),
            "pid" => Ok(LawKind::Pid),
            other => Err(format!(
                "unknown law `{other}` (expected uhpc, gpc, gmv, mv or pid)"
            )),
        }
    }
}

/// Law and tuning.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ControllerSpec {
    /// Which law.
    pub law: LawKind,
    /// Output prediction horizon Ny >= d, samples (UHPC, GPC). GMV/MV force Ny = d.
    #[serde(default)]
    pub ny: Option<usize>,
    /// Control horizon Nu <= Ny, samples (GPC only; defaults to Ny as in the paper).
    #[serde(default)]
    pub nu: Option<usize>,
    /// Control weighting λ >= 0, dimensionless (UHPC, GPC, GMV).
    #[serde(default)]
    pub lambda: f64,
    /// PID proportional gain (dimensionless); without kp/ki/kd the GMV-derived default is used.
    #[serde(default)]
    pub kp: Option<f64>,
    /// PID integral gain, 1/s.
    #[serde(default)]
    pub ki: Option<f64>,
    /// PID derivative gain, s.
    #[serde(default)]
    pub kd: Option<f64>,
    /// PID derivative filter time constant, s (none: unfiltered, the paper's 8-parameter form).
    #[serde(default)]
    pub tf: Option<f64>,
    /// Actuator limits applied by the RST runtime (with anti-windup).
    #[serde(default)]
    pub limits: Limits,
    /// Run a tuning whose closed loop on the design model is unstable (refused by default).
    #[serde(default)]
    pub allow_unstable: bool,
}

/// Actuator limits in engineering units of u. Absent means unlimited.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Limits {
    /// Lowest u.
    pub u_min: Option<f64>,
    /// Highest u.
    pub u_max: Option<f64>,
    /// Largest |Δu| per sample.
    pub du_max: Option<f64>,
}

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
}

impl PlantKind {
    /// Whether the plant is software (it can run offline, in `hil simulate`).
    pub fn is_emulated(self) -> bool {
        !matches!(self, PlantKind::Modbus)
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
    /// it is the plausibility range of the measured y: a reading outside it is flagged
    /// `OUT_OF_RANGE`.
    #[serde(default = "default_x2_range")]
    pub x2_range: [f64; 2],
    /// The device and its register map (`kind = "modbus"` only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modbus: Option<ModbusSpec>,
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
    /// wait for us), `slip` for the emulator (a scaled run then measures the software, not
    /// the host's stalls).
    pub fn default_for(kind: PlantKind) -> Self {
        match kind {
            PlantKind::Modbus => Self::Skip,
            PlantKind::Cstr | PlantKind::CstrRk4 => Self::Slip,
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

impl PlantSpec {
    /// The overrun policy in force: the scenario's, or the kind's default.
    pub fn overrun_policy(&self) -> OverrunPolicy {
        self.overrun
            .unwrap_or_else(|| OverrunPolicy::default_for(self.kind))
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
            modbus: None,
            u_range: None,
            watchdog: WatchdogSpec::default(),
            overrun: None,
        }
    }
}

/// A step of the reference: from time `t` (s) on, y_r = `value`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Step {
    /// Time the step takes effect, seconds.
    pub t: f64,
    /// Reference value from then on (units of y).
    pub value: f64,
}

/// Piecewise-constant reference schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// Steps in increasing time; the first applies from t = 0 whatever its time.
    pub steps: Vec<Step>,
}

impl Default for ReferenceSpec {
    /// The project's standard sequence: 1.0 on [0, 150) s, 3.0 on [150, 400) s, 5.0 after.
    fn default() -> Self {
        Self {
            steps: vec![
                Step { t: 0.0, value: 1.0 },
                Step {
                    t: 150.0,
                    value: 3.0,
                },
                Step {
                    t: 400.0,
                    value: 5.0,
                },
            ],
        }
    }
}

/// Something that happens to the plant or its measurement at a time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Event {
    /// Output load disturbance d_o added to the measured output from `t` on (it stays on).
    /// Either an absolute `value`, or `fraction_of_setpoint` × y_r at the event's sample
    /// (the paper: +20 % of the setpoint at 244 s).
    Load {
        /// Seconds.
        t: f64,
        /// Absolute step, units of y.
        #[serde(default)]
        value: Option<f64>,
        /// Fraction of the reference at the event sample, dimensionless.
        #[serde(default)]
        fraction_of_setpoint: Option<f64>,
    },
    /// Zero-mean Gaussian output noise of the given variance from `t` on.
    Noise {
        /// Seconds.
        t: f64,
        /// Variance σ², units of y squared (the paper: 0.005).
        variance: f64,
    },
    /// The CSTR parameters change at `t` (the paper's Fig 10).
    ParamChange {
        /// Seconds.
        t: f64,
        /// New D_a.
        da: f64,
        /// New φ_a.
        phi: f64,
        /// New B_a.
        b: f64,
        /// New β_a.
        beta: f64,
    },
}

impl Event {
    /// Time of the event, seconds.
    pub fn time(&self) -> f64 {
        match *self {
            Event::Load { t, .. } | Event::Noise { t, .. } | Event::ParamChange { t, .. } => t,
        }
    }
}

/// The reference y_r(k) for every integer k (preview-capable: the schedule is known).
///
/// Before the start it equals y_r(0); beyond the last step it holds the last value.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceSchedule {
    /// (first tick, value), ticks strictly increasing, first tick 0.
    steps: Vec<(u64, f64)>,
}

impl ReferenceSchedule {
    /// Build from a validated spec and the period (s).
    pub fn new(spec: &ReferenceSpec, ts: f64) -> Self {
        let mut steps: Vec<(u64, f64)> = Vec::with_capacity(spec.steps.len());
        for (i, s) in spec.steps.iter().enumerate() {
            let k = if i == 0 { 0 } else { tick_of(s.t, ts) };
            match steps.last_mut() {
                Some(last) if last.0 == k => last.1 = s.value,
                _ => steps.push((k, s.value)),
            }
        }
        if steps.is_empty() {
            steps.push((0, 0.0));
        }
        Self { steps }
    }

    /// A schedule that is constant at `value`.
    pub fn constant(value: f64) -> Self {
        Self {
            steps: vec![(0, value)],
        }
    }

    /// y_r(k); k < 0 gives y_r(0).
    pub fn at(&self, k: i64) -> f64 {
        if k <= 0 {
            return self.steps[0].1;
        }
        let k = k as u64;
        let idx = self.steps.partition_point(|&(t, _)| t <= k);
        self.steps[idx - 1].1
    }
}

impl Scenario {
    /// Parse and validate a TOML scenario; `origin` names the file in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Self, ConfigError> {
        let sc: Scenario = toml::from_str(text).map_err(|e| ConfigError::parse(origin, &e))?;
        sc.validate(origin)?;
        Ok(sc)
    }

    /// Read, parse and validate a scenario file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let origin = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ConfigError::io(&origin, &e))?;
        Self::from_toml_str(&text, &origin)
    }

    /// Time of sample k, seconds: k·Ts rounded to the nanosecond (so that 814 · 0.3 prints
    /// as 244.2). The simulator and the monitor both use it for the `t` column.
    pub fn time_of(&self, k: u64) -> f64 {
        sample_time(k, self.ts)
    }

    /// The reference schedule in ticks.
    pub fn reference_schedule(&self) -> ReferenceSchedule {
        ReferenceSchedule::new(&self.reference, self.ts)
    }

    /// Check every field; the error names file, field and value.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, value: String, why: &str| {
            Err(ConfigError::invalid(origin, field, value, why))
        };
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return bad(
                "ts",
                self.ts.to_string(),
                "must be a positive number of seconds",
            );
        }
        if self.samples == 0 {
            return bad("samples", "0".into(), "must be at least 1");
        }
        self.model.validate(origin)?;
        let c = &self.controller;
        if !(c.lambda.is_finite() && c.lambda >= 0.0) {
            return bad(
                "controller.lambda",
                c.lambda.to_string(),
                "must be a finite number >= 0",
            );
        }
        if let Some(ny) = c.ny
            && ny < self.model.d
        {
            return bad(
                "controller.ny",
                ny.to_string(),
                &format!("must be >= the delay d = {}", self.model.d),
            );
        }
        if let (Some(nu), ny) = (c.nu, c.ny) {
            if nu == 0 {
                return bad("controller.nu", "0".into(), "must be >= 1");
            }
            if let Some(ny) = ny
                && nu > ny
            {
                return bad(
                    "controller.nu",
                    nu.to_string(),
                    &format!("must be <= ny = {ny}"),
                );
            }
        }
        for (name, v) in [("kp", c.kp), ("ki", c.ki), ("kd", c.kd)] {
            if let Some(v) = v
                && !v.is_finite()
            {
                return bad(
                    &format!("controller.{name}"),
                    v.to_string(),
                    "must be finite",
                );
            }
        }
        if let Some(tf) = c.tf
            && !(tf.is_finite() && tf > 0.0)
        {
            return bad("controller.tf", tf.to_string(), "must be > 0 seconds");
        }
        c.limits.validate(origin)?;
        self.plant.validate(origin)?;
        if self.reference.steps.is_empty() {
            return bad("reference.steps", "[]".into(), "needs at least one step");
        }
        let mut last_t = f64::NEG_INFINITY;
        for (i, s) in self.reference.steps.iter().enumerate() {
            if !s.value.is_finite() {
                return bad(
                    &format!("reference.steps[{i}].value"),
                    s.value.to_string(),
                    "must be finite",
                );
            }
            if !s.t.is_finite() || s.t < last_t || s.t < 0.0 {
                return bad(
                    &format!("reference.steps[{i}].t"),
                    s.t.to_string(),
                    "times must be finite, >= 0 and non-decreasing",
                );
            }
            last_t = s.t;
        }
        if let Some(x) = &self.excitation {
            if !(x.amplitude.is_finite() && x.amplitude > 0.0) {
                return bad(
                    "excitation.amplitude",
                    x.amplitude.to_string(),
                    "must be a positive number",
                );
            }
            if x.hold == 0 {
                return bad("excitation.hold", "0".into(), "must be >= 1 sample");
            }
            if let Some(o) = x.offset
                && !o.is_finite()
            {
                return bad("excitation.offset", o.to_string(), "must be finite");
            }
        }
        for (i, e) in self.events.iter().enumerate() {
            let t = e.time();
            if !(t.is_finite() && t >= 0.0) {
                return bad(
                    &format!("events[{i}].t"),
                    t.to_string(),
                    "must be >= 0 seconds",
                );
            }
            match *e {
                Event::Load {
                    value,
                    fraction_of_setpoint,
                    ..
                } => match (value, fraction_of_setpoint) {
                    (Some(v), None) | (None, Some(v)) if v.is_finite() => {}
                    (Some(_), Some(_)) => {
                        return bad(
                            &format!("events[{i}]"),
                            "value and fraction_of_setpoint".into(),
                            "a load takes one of value or fraction_of_setpoint, not both",
                        );
                    }
                    (None, None) => {
                        return bad(
                            &format!("events[{i}]"),
                            "no magnitude".into(),
                            "a load needs value or fraction_of_setpoint",
                        );
                    }
                    (v, f) => {
                        return bad(
                            &format!("events[{i}].value"),
                            format!("{:?}", v.or(f)),
                            "must be finite",
                        );
                    }
                },
                Event::Noise { variance, .. } => {
                    if !(variance.is_finite() && variance >= 0.0) {
                        return bad(
                            &format!("events[{i}].variance"),
                            variance.to_string(),
                            "must be >= 0",
                        );
                    }
                }
                Event::ParamChange {
                    da, phi, b, beta, ..
                } => {
                    CstrParams { da, phi, b, beta }.validate(origin, &format!("events[{i}]"))?;
                }
            }
        }
        Ok(())
    }
}

impl ModelSpec {
    /// Check monic A and C, non-empty B, d >= 1, finite coefficients.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        for (name, p) in [
            ("model.a", &self.a),
            ("model.b", &self.b),
            ("model.c", &self.c),
        ] {
            if p.is_empty() {
                return Err(ConfigError::invalid(
                    origin,
                    name,
                    "[]".into(),
                    "needs at least one coefficient",
                ));
            }
            if let Some(v) = p.iter().find(|v| !v.is_finite()) {
                return Err(ConfigError::invalid(
                    origin,
                    name,
                    v.to_string(),
                    "coefficients must be finite",
                ));
            }
        }
        for (name, p) in [("model.a", &self.a), ("model.c", &self.c)] {
            if (p[0] - 1.0).abs() > 1e-12 {
                return Err(ConfigError::invalid(
                    origin,
                    &format!("{name}[0]"),
                    p[0].to_string(),
                    "must be 1 (monic polynomial in q^-1)",
                ));
            }
        }
        if self.b.iter().all(|&v| v == 0.0) {
            return Err(ConfigError::invalid(
                origin,
                "model.b",
                format!("{:?}", self.b),
                "must not be all zero",
            ));
        }
        if self.d == 0 {
            return Err(ConfigError::invalid(
                origin,
                "model.d",
                "0".into(),
                "the delay must be >= 1 sample",
            ));
        }
        Ok(())
    }
}

impl Limits {
    /// Check that limits are ordered and the rate limit is positive.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        for (name, v) in [
            ("u_min", self.u_min),
            ("u_max", self.u_max),
            ("du_max", self.du_max),
        ] {
            if let Some(v) = v
                && v.is_nan()
            {
                return Err(ConfigError::invalid(
                    origin,
                    &format!("controller.limits.{name}"),
                    v.to_string(),
                    "must be a number",
                ));
            }
        }
        if let (Some(lo), Some(hi)) = (self.u_min, self.u_max)
            && lo > hi
        {
            return Err(ConfigError::invalid(
                origin,
                "controller.limits.u_min",
                lo.to_string(),
                &format!("must be <= u_max = {hi}"),
            ));
        }
        if let Some(r) = self.du_max
            && r <= 0.0
        {
            return Err(ConfigError::invalid(
                origin,
                "controller.limits.du_max",
                r.to_string(),
                "must be > 0",
            ));
        }
        Ok(())
    }
}

impl CstrParams {
    /// All four parameters finite and positive; `at` prefixes the field names.
    pub fn validate(&self, origin: &str, at: &str) -> Result<(), ConfigError> {
        for (name, v) in [
            ("da", self.da),
            ("phi", self.phi),
            ("b", self.b),
            ("beta", self.beta),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::invalid(
                    origin,
                    &format!("{at}.{name}"),
                    v.to_string(),
                    "must be a positive number",
                ));
            }
        }
        Ok(())
    }
}

impl PlantSpec {
    /// Check parameters, initial state, sub-steps and ranges.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        self.params.validate(origin, "plant.params")?;
        if let Some([lo, hi]) = self.u_range {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(ConfigError::invalid(
                    origin,
                    "plant.u_range",
                    format!("[{lo}, {hi}]"),
                    "must be [low, high] with finite low < high",
                ));
            }
            if !(lo..=hi).contains(&self.u0) {
                return Err(ConfigError::invalid(
                    origin,
                    "plant.u0",
                    self.u0.to_string(),
                    &format!("must lie in plant.u_range [{lo}, {hi}]"),
                ));
            }
        }
        if self.watchdog.periods == 0 {
            return Err(ConfigError::invalid(
                origin,
                "plant.watchdog.periods",
                "0".into(),
                "must be >= 1 period",
            ));
        }
        if self.watchdog.hold && self.watchdog.safe_value.is_some() {
            return Err(ConfigError::invalid(
                origin,
                "plant.watchdog.hold",
                "true".into(),
                "give either hold = true or a safe_value, not both",
            ));
        }
        if self.watchdog.hold && self.u_range.is_none() {
            return Err(ConfigError::invalid(
                origin,
                "plant.watchdog.hold",
                "true".into(),
                "holding the last value is safe only within an actuator range: set plant.u_range",
            ));
        }
        if let Some(v) = self.watchdog.safe_value {
            let inside = self.u_range.is_none_or(|[lo, hi]| (lo..=hi).contains(&v));
            if !v.is_finite() || !inside {
                return Err(ConfigError::invalid(
                    origin,
                    "plant.watchdog.safe_value",
                    v.to_string(),
                    "must be finite and inside plant.u_range",
                ));
            }
        }
        for (i, v) in self.x0.iter().enumerate() {
            if !v.is_finite() {
                return Err(ConfigError::invalid(
                    origin,
                    &format!("plant.x0[{i}]"),
                    v.to_string(),
                    "must be finite",
                ));
            }
        }
        if !self.u0.is_finite() {
            return Err(ConfigError::invalid(
                origin,
                "plant.u0",
                self.u0.to_string(),
                "must be finite",
            ));
        }
        if self.substeps == 0 {
            return Err(ConfigError::invalid(
                origin,
                "plant.substeps",
                "0".into(),
                "must be >= 1",
            ));
        }
        for (name, r) in [
            ("plant.x1_range", self.x1_range),
            ("plant.x2_range", self.x2_range),
        ] {
            if r[0].partial_cmp(&r[1]) != Some(std::cmp::Ordering::Less) {
                return Err(ConfigError::invalid(
                    origin,
                    name,
                    format!("{r:?}"),
                    "must be [low, high] with low < high",
                ));
            }
        }
        match (self.kind, &self.modbus) {
            (PlantKind::Modbus, Some(m)) => m.validate(origin, "plant.modbus")?,
            (PlantKind::Modbus, None) => {
                return Err(ConfigError::invalid(
                    origin,
                    "plant.modbus",
                    "(missing)".into(),
                    "kind = \"modbus\" needs a [plant.modbus] table (host, port, register map)",
                ));
            }
            (kind, Some(_)) => {
                return Err(ConfigError::invalid(
                    origin,
                    "plant.modbus",
                    "(a table)".into(),
                    &format!(
                        "is read only with kind = \"modbus\", not {:?}",
                        toml_name(kind)
                    ),
                ));
            }
            (_, None) => {}
        }
        Ok(())
    }
}

fn toml_name(kind: PlantKind) -> &'static str {
    match kind {
        PlantKind::Cstr => "cstr",
        PlantKind::CstrRk4 => "cstr-rk4",
        PlantKind::Modbus => "modbus",
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn event_times_map_to_the_first_sample_at_or_after() {
        assert_eq!(tick_of(150.0, 0.3), 500);
        assert_eq!(tick_of(244.0, 0.3), 814);
        assert_eq!(tick_of(400.0, 0.3), 1334);
        assert_eq!(tick_of(0.0, 0.3), 0);
        assert_eq!(tick_of(0.3, 0.3), 1);
        assert_eq!(tick_of(0.31, 0.3), 2);
    }

    #[test]
    fn reference_holds_before_and_after_the_schedule() {
        let r = ReferenceSchedule::new(&ReferenceSpec::default(), 0.3);
        assert_eq!(r.at(-5), 1.0);
        assert_eq!(r.at(499), 1.0);
        assert_eq!(r.at(500), 3.0);
        assert_eq!(r.at(1333), 3.0);
        assert_eq!(r.at(1334), 5.0);
        assert_eq!(r.at(1_000_000), 5.0);
    }

    #[test]
    fn minimal_scenario_takes_paper_defaults() {
        let sc = Scenario::from_toml_str(
            "[controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10\n",
            "x.toml",
        )
        .unwrap();
        assert_eq!(sc.model, ModelSpec::default());
        assert_eq!(sc.samples, 2000);
        assert_eq!(sc.ts, 0.3);
    }

    #[test]
    fn a_modbus_plant_needs_its_table_and_only_it_takes_one() {
        let head = "[controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10\n";
        let e = Scenario::from_toml_str(&format!("{head}[plant]\nkind = \"modbus\"\n"), "m.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("m.toml: field `plant.modbus` = (missing)"),
            "{e}"
        );
        let map = "[plant.modbus]\nhost = \"127.0.0.1\"\nport = 5020\ntimeout_ms = 20\n\
                   backoff_initial_ms = 50\nbackoff_max_ms = 1000\nu_min = -2.0\nu_max = 8.0\n\
                   y = { kind = \"input\", address = 0, type = \"f32\" }\n\
                   u = { kind = \"holding\", address = 0, type = \"f32\" }\n\
                   heartbeat = { kind = \"holding\", address = 10 }\n";
        let sc = Scenario::from_toml_str(
            &format!("{head}[plant]\nkind = \"modbus\"\n{map}"),
            "m.toml",
        )
        .unwrap();
        assert_eq!(sc.plant.kind, PlantKind::Modbus);
        assert!(!sc.plant.kind.is_emulated());
        assert_eq!(sc.plant.modbus.as_ref().unwrap().port, 5020);
        let e = Scenario::from_toml_str(&format!("{head}{map}"), "m.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`plant.modbus`") && e.contains("\"cstr\""),
            "{e}"
        );
        let e = Scenario::from_toml_str(
            &format!(
                "{head}[plant]\nkind = \"modbus\"\n{}",
                map.replace(
                    "type = \"f32\" }\nheartbeat",
                    "type = \"f32\", scale = 0.0 }\nheartbeat"
                )
            ),
            "m.toml",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("field `plant.modbus.u.scale` = 0"), "{e}");
    }

    #[test]
    fn errors_name_file_field_and_value() {
        let e = Scenario::from_toml_str("[controller]\nlaw = \"uhpc\"\nny = 0\n", "bad.toml")
            .unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("bad.toml") && msg.contains("controller.ny") && msg.contains('0'),
            "{msg}"
        );
        let e = Scenario::from_toml_str("[controller]\nlaw = \"uhpc\"\nlambda = -1\n", "bad.toml")
            .unwrap_err();
        assert!(e.to_string().contains("controller.lambda") && e.to_string().contains("-1"));
        let e = Scenario::from_toml_str("[controller]\nlaw = \"fuzzy\"\n", "bad.toml").unwrap_err();
        assert!(e.to_string().contains("fuzzy"), "{e}");
        let e = Scenario::from_toml_str(
            "[controller]\nlaw = \"gpc\"\n[model]\na = [2.0, 1.0]\nb = [1.0]\n",
            "m.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("model.a[0]"), "{e}");
        let e = Scenario::from_toml_str(
            "samples = 10\ntypo = 1\n[controller]\nlaw = \"gpc\"\n",
            "t.toml",
        )
        .unwrap_err();
        assert!(e.to_string().contains("typo"), "{e}");
    }
}
