//! [`CarmaPlant`]: a linear CARMA model as the plant (`[plant] kind = "carma"`), read from a
//! model file such as the `model.toml` that `hil identify` writes, so that a controller
//! designed from an identification can be rehearsed against the model before it meets the
//! real plant.
//!
//! The model, in the deviations ỹ = y − y_offset and ũ = u − u_offset from the operating
//! point of `[plant.carma]` (both 0 by default; `hil identify` fits raw data):
//!
//! ```text
//! A(q⁻¹) ỹ(k) = q⁻ᵈ B(q⁻¹) ũ(k) + C(q⁻¹) e(k)
//! ỹ(k) = − Σ_{i=1..na} a_i ỹ(k−i) + Σ_{j=0..nb} b_j ũ(k−d−j) + e(k) + Σ_{i=1..nc} c_i e(k−i)
//! ```
//!
//! with e(k) white Gaussian of variance σ² (`plant.carma.noise_variance`, else the file's
//! `noise_variance`, else 0), seeded (`plant.carma.seed`, else the scenario's `seed`) on its
//! own ChaCha stream ([`E_STREAM`]) and drawn once per tick k ≥ 1 while σ² > 0.
//!
//! Ticks, as [`PlantBackend`] documents them:
//! - tick 0 returns y(0) = y_offset: the model at rest, ỹ(j) = 0 and e(j) = 0 for j ≤ 0;
//!   the inputs before the start are u(j) = `plant.u0` for j < 0 (so with u0 ≠ u_offset the
//!   model starts off its equilibrium);
//! - tick k ≥ 1 applies u(k−1) (held over [t_{k−1}, t_k]: d ≥ 1, so y(k) depends on
//!   u(k−d) and earlier only) and returns y(k);
//! - the measurement is y(k) = y_offset + ỹ(k) + load(k) + noise(k), with the scenario's
//!   load and noise events as for the emulator; [`Measurement::x`] is [NaN, y_offset + ỹ(k)].
//!
//! A non-finite input or model output, or a model output outside `plant.x2_range`, is a
//! divergence, repeated for every later tick. The model's `incremental` flag is a design
//! choice (the law integrates), not part of the plant: it is ignored here. A may be
//! unstable (the plant of an unstable operating point); C must be stable (checked when the
//! file is loaded).

use std::path::{Path, PathBuf};

use hil_common::Scenario;
use hil_common::error::ConfigError;
use hil_common::scenario::{ModelFile, ModelSpec};

use crate::backend::{Measurement, PlantBackend, PlantError};
use crate::events::EventSchedule;
use crate::noise::OutputNoise;

/// The ChaCha stream of e(k): the output noise of the scenario's events is stream 0 of the
/// scenario's seed, so with the default seed the two are independent sequences.
pub const E_STREAM: u64 = 1;

/// Why a CARMA plant could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CarmaError {
    /// The model file could not be read.
    #[error(
        "field `plant.carma.file` = {path:?}: cannot read: {reason} (a relative file is taken \
         from the scenario file's directory)"
    )]
    Read {
        /// The file, as resolved.
        path: String,
        /// The OS error.
        reason: String,
    },
    /// The model file was read but refused (malformed, non-monic A or C, unstable C, ...).
    #[error("field `plant.carma.file`: {0}")]
    Model(ConfigError),
}

/// The polynomials of an identified CARMA model, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct CarmaModel {
    /// A(q⁻¹), monic, q⁰ first.
    pub a: Vec<f64>,
    /// B(q⁻¹), q⁰ first.
    pub b: Vec<f64>,
    /// C(q⁻¹), monic, roots strictly inside the unit circle.
    pub c: Vec<f64>,
    /// Delay d ≥ 1, samples.
    pub d: usize,
    /// The file's `noise_variance` (the residual variance of the identification), units
    /// of y².
    pub file_noise_variance: Option<f64>,
}

/// Whether every root of the monic p(z⁻¹) = 1 + p₁z⁻¹ + … + pₙz⁻ⁿ (the roots of
/// zⁿ + p₁zⁿ⁻¹ + … + pₙ) lies strictly inside the unit circle: the Schur–Cohn step-down
/// test, |k_m| < 1 for each reflection coefficient k_m. Non-finite coefficients fail.
pub fn is_schur_stable(p: &[f64]) -> bool {
    let mut a = p.to_vec();
    while a.len() > 1 {
        let n = a.len() - 1;
        // The step-down keeps a[0] (a₀ − k·aₙ over 1 − k² is a₀ again).
        let k = a[n] / a[0];
        // NaN fails too.
        if !k.is_finite() || k.abs() >= 1.0 {
            return false;
        }
        let den = 1.0 - k * k;
        a = (0..n).map(|i| (a[i] - k * a[n - i]) / den).collect();
    }
    true
}

impl CarmaModel {
    /// The model of a validated [`ModelSpec`], if its C is stable; `origin` names the file
    /// in the refusal.
    pub fn new(
        spec: &ModelSpec,
        file_noise_variance: Option<f64>,
        origin: &str,
    ) -> Result<Self, ConfigError> {
        if !is_schur_stable(&spec.c) {
            return Err(ConfigError::invalid(
                origin,
                "model.c",
                format!("{:?}", spec.c),
                "must have every root strictly inside the unit circle (Schur–Cohn test): the C \
                 of a CARMA model is the minimum-phase factor of its noise, and `hil design` \
                 refuses such a model too; identify again with a lower nc or more data",
            ));
        }
        if let Some(v) = file_noise_variance
            && !(v.is_finite() && v >= 0.0)
        {
            return Err(ConfigError::invalid(
                origin,
                "noise_variance",
                v.to_string(),
                "must be a finite variance >= 0 (units of y²)",
            ));
        }
        Ok(Self {
            a: spec.a.clone(),
            b: spec.b.clone(),
            c: spec.c.clone(),
            d: spec.d,
            file_noise_variance,
        })
    }

    /// Read and check a model file ([`ModelFile::parse`], then [`CarmaModel::new`]).
    pub fn load(path: &Path) -> Result<Self, CarmaError> {
        let origin = path.display().to_string();
        let text = hil_common::config::read::read_config(path, &origin).map_err(|e| match e {
            ConfigError::Io { reason, .. } => CarmaError::Read {
                path: origin.clone(),
                reason,
            },
            e => CarmaError::Model(e),
        })?;
        let file = ModelFile::parse(&text, &origin).map_err(CarmaError::Model)?;
        Self::new(&file.model, file.noise_variance, &origin).map_err(CarmaError::Model)
    }

    /// Orders (na, nb, nc).
    pub fn orders(&self) -> (usize, usize, usize) {
        (self.a.len() - 1, self.b.len() - 1, self.c.len() - 1)
    }

    /// How many past inputs the difference equation reads: ũ(k−1) … ũ(k−d−nb).
    pub fn input_lags(&self) -> usize {
        self.d + self.b.len() - 1
    }

    /// ỹ(k) by the difference equation (a pure function of the model and the past):
    /// `y_past[i−1]` = ỹ(k−i) for i = 1..=na, `u_past[j]` = ũ(k−1−j) for
    /// j = 0..[`Self::input_lags`], `e` = e(k), `e_past[i−1]` = e(k−i) for i = 1..=nc.
    ///
    /// ```
    /// use hil_plant::carma::CarmaModel;
    /// // y(k) = 0.5 y(k−1) + u(k−1): after a unit input at k − 1, from rest.
    /// let m = CarmaModel { a: vec![1.0, -0.5], b: vec![1.0], c: vec![1.0], d: 1, file_noise_variance: None };
    /// assert_eq!(m.output(&[0.0], &[1.0], 0.0, &[]), 1.0);
    /// assert_eq!(m.output(&[1.0], &[0.0], 0.0, &[]), 0.5);
    /// ```
    ///
    /// # Panics
    /// If a slice is shorter than the model needs.
    pub fn output(&self, y_past: &[f64], u_past: &[f64], e: f64, e_past: &[f64]) -> f64 {
        let mut y = 0.0;
        for (ai, yi) in self.a[1..].iter().zip(&y_past[..self.a.len() - 1]) {
            y -= ai * yi;
        }
        for (bj, uj) in self.b.iter().zip(&u_past[self.d - 1..self.input_lags()]) {
            y += bj * uj;
        }
        y += e;
        for (ci, ei) in self.c[1..].iter().zip(&e_past[..self.c.len() - 1]) {
            y += ci * ei;
        }
        y
    }
}

/// Push `v` as the newest entry of a most-recent-first history of fixed length.
fn push(history: &mut [f64], v: f64) {
    if let Some(last) = history.len().checked_sub(1) {
        history.copy_within(..last, 1);
        history[0] = v;
    }
}

/// A CARMA model behind [`PlantBackend`] (see the module docs).
#[derive(Debug, Clone)]
pub struct CarmaPlant {
    model: CarmaModel,
    file: PathBuf,
    ts: f64,
    y_offset: f64,
    u_offset: f64,
    variance: f64,
    seed: u64,
    x2_range: [f64; 2],
    schedule: EventSchedule,
    noise: OutputNoise,
    e_noise: OutputNoise,
    /// ỹ(k−1) … ỹ(k−na).
    y_past: Vec<f64>,
    /// ũ(k−1) … ũ(k−d−nb) once tick k pushed u(k−1); `plant.u0` − u_offset before.
    u_past: Vec<f64>,
    /// e(k−1) … e(k−nc).
    e_past: Vec<f64>,
    next_k: u64,
    failed: Option<PlantError>,
}

impl CarmaPlant {
    /// The plant of a validated scenario with `kind = "carma"`: its model file read and
    /// checked.
    pub fn from_scenario(sc: &Scenario) -> Result<Self, CarmaError> {
        let spec = sc
            .plant
            .carma
            .as_ref()
            .expect("a validated kind = \"carma\" scenario has its [plant.carma] table");
        let model = CarmaModel::load(&spec.file)?;
        Ok(Self::with_model(sc, model))
    }

    /// The plant of a validated scenario with `kind = "carma"` on an already loaded model
    /// (the file named by the scenario is not read).
    pub fn with_model(sc: &Scenario, model: CarmaModel) -> Self {
        let spec = sc
            .plant
            .carma
            .as_ref()
            .expect("a validated kind = \"carma\" scenario has its [plant.carma] table");
        let variance = spec
            .noise_variance
            .or(model.file_noise_variance)
            .unwrap_or(0.0);
        let seed = spec.seed.unwrap_or(sc.seed);
        let u_rest = sc.plant.u0 - spec.u_offset;
        Self {
            y_past: vec![0.0; model.a.len() - 1],
            u_past: vec![u_rest; model.input_lags()],
            e_past: vec![0.0; model.c.len() - 1],
            file: spec.file.clone(),
            ts: sc.ts,
            y_offset: spec.y_offset,
            u_offset: spec.u_offset,
            variance,
            seed,
            x2_range: sc.plant.x2_range,
            schedule: EventSchedule::from_scenario(sc),
            noise: OutputNoise::new(sc.seed),
            e_noise: OutputNoise::with_stream(seed, E_STREAM),
            next_k: 0,
            failed: None,
            model,
        }
    }

    /// The model.
    pub fn model(&self) -> &CarmaModel {
        &self.model
    }

    /// The model file.
    pub fn file(&self) -> &Path {
        &self.file
    }

    /// The variance σ² of e(k) in force, units of y².
    pub fn noise_variance(&self) -> f64 {
        self.variance
    }

    /// The seed of e(k).
    pub fn seed(&self) -> u64 {
        self.seed
    }

    fn diverged(&mut self, k: u64, reason: String) -> PlantError {
        let e = PlantError::Diverged {
            k,
            t_s: k as f64 * self.ts,
            reason,
        };
        self.failed = Some(e.clone());
        e
    }
}

impl PlantBackend for CarmaPlant {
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
        let dev = if k == 0 {
            0.0
        } else {
            if !u_prev.is_finite() {
                return Err(self.diverged(k, format!("input u(k-1) = {u_prev} is not finite")));
            }
            push(&mut self.u_past, u_prev - self.u_offset);
            let e = self.e_noise.sample(self.variance);
            let dev = self
                .model
                .output(&self.y_past, &self.u_past, e, &self.e_past);
            push(&mut self.y_past, dev);
            push(&mut self.e_past, e);
            dev
        };
        let y_model = self.y_offset + dev;
        let [lo, hi] = self.x2_range;
        if !y_model.is_finite() {
            return Err(self.diverged(k, format!("the model's output y = {y_model} is not finite")));
        }
        if !(lo <= y_model && y_model <= hi) {
            return Err(self.diverged(
                k,
                format!("the model's output y = {y_model:.6e} left plant.x2_range [{lo}, {hi}]"),
            ));
        }
        self.next_k = k + 1;
        Ok(self
            .schedule
            .measure(&mut self.noise, k, y_model, u_prev, [f64::NAN, y_model]))
    }

    fn period_s(&self) -> f64 {
        self.ts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `kind = "carma"` scenario with `extra` after its `[plant.carma]` table's `file`
    /// (the file is not read: the tests build the plant with [`CarmaPlant::with_model`]).
    fn scenario(top: &str, carma: &str, extra: &str) -> Scenario {
        scenario_with_events(top, carma, extra, "")
    }

    fn scenario_with_events(top: &str, carma: &str, extra: &str, events: &str) -> Scenario {
        let text = format!(
            "{top}[controller]\nlaw = \"uhpc\"\nny = 15\nlambda = 15\n\
             [plant]\nkind = \"carma\"\n{extra}[plant.carma]\nfile = \"unused.toml\"\n{carma}{events}"
        );
        Scenario::from_toml_str(&text, "carma-test.toml").unwrap()
    }

    fn model(a: &[f64], b: &[f64], c: &[f64], d: usize) -> CarmaModel {
        CarmaModel {
            a: a.to_vec(),
            b: b.to_vec(),
            c: c.to_vec(),
            d,
            file_noise_variance: None,
        }
    }

    /// The paper's identified CSTR model (section 5).
    fn paper() -> CarmaModel {
        let m = ModelSpec::default();
        CarmaModel::new(&m, None, "paper").unwrap()
    }

    #[test]
    fn the_difference_equation_reads_each_lag_once() {
        // y(k) = 1.4 y(k−1) − 0.45 y(k−2) + 2 u(k−2) + 3 u(k−3) + e(k) + 0.5 e(k−1).
        let m = model(&[1.0, -1.4, 0.45], &[2.0, 3.0], &[1.0, 0.5], 2);
        assert_eq!(m.input_lags(), 3);
        assert_eq!(m.orders(), (2, 1, 1));
        let y = m.output(&[10.0, 100.0], &[1000.0, 1.0, 0.1], 0.01, &[0.2]);
        let expect = 1.4 * 10.0 - 0.45 * 100.0 + 2.0 * 1.0 + 3.0 * 0.1 + 0.01 + 0.5 * 0.2;
        assert!((y - expect).abs() < 1e-12, "{y} vs {expect}");
    }

    #[test]
    fn impulse_response_of_a_known_second_order_model_noise_free() {
        // A = (1 − 0.9q⁻¹)(1 − 0.5q⁻¹), B = 1 + 0.3q⁻¹, d = 2: with g(m) = (0.9^m − 0.5^m) / 0.4
        // the response of 1/A to an impulse at 0, y(k) = g(k − 1) + 0.3 g(k − 2).
        let sc = scenario("", "", "");
        let mut p = CarmaPlant::with_model(&sc, model(&[1.0, -1.4, 0.45], &[1.0, 0.3], &[1.0], 2));
        let g = |m: i64| {
            if m <= 0 {
                0.0
            } else {
                (0.9f64.powi(m as i32) - 0.5f64.powi(m as i32)) / 0.4
            }
        };
        let m0 = p.tick(0, 0.0).unwrap();
        assert_eq!(
            (m0.k, m0.y, m0.x[1], m0.noise, m0.disturbance),
            (0, 0.0, 0.0, 0.0, 0.0)
        );
        for k in 1..60u64 {
            let u = if k == 1 { 1.0 } else { 0.0 }; // u(0) = 1, applied at tick 1
            let m = p.tick(k, u).unwrap();
            let expect = g(k as i64 - 1) + 0.3 * g(k as i64 - 2);
            assert!((m.y - expect).abs() < 1e-12, "k = {k}: {} vs {expect}", m.y);
            assert_eq!((m.u_applied, m.y), (u, m.x[1]));
        }
        assert_eq!(p.noise_variance(), 0.0);
    }

    #[test]
    fn the_paper_model_from_rest_at_u0_with_offsets() {
        // u(j) = u0 = 0.5 before the start, u_offset 0.5: at rest; y(0) = y_offset. Then a
        // unit step of ũ from u(0) on: ỹ(1) = b0, ỹ(2) = 1.8419 b0 + b0 + b1, ...
        let sc = scenario(
            "",
            "y_offset = 2.0\nu_offset = 0.5\nnoise_variance = 0.0\n",
            "u0 = 0.5\n",
        );
        let mut p = CarmaPlant::with_model(&sc, paper());
        assert_eq!(p.tick(0, 0.5).unwrap().y, 2.0);
        let (a1, a2, b0, b1) = (-1.8419, 0.8422, 0.09, -0.0888);
        let (mut y1, mut y2) = (0.0, 0.0);
        for k in 1..200u64 {
            let u_k2 = if k >= 2 { 1.0 } else { 0.0 }; // ũ(k − 2)
            let dev = -a1 * y1 - a2 * y2 + b0 * 1.0 + b1 * u_k2;
            let m = p.tick(k, 1.5).unwrap();
            assert!((m.y - (2.0 + dev)).abs() < 1e-12, "k = {k}");
            (y2, y1) = (y1, dev);
        }
        // u0 off the operating point: the model moves with no input change at all.
        let sc = scenario("", "u_offset = 0.5\n", "u0 = 1.0\n");
        let mut p = CarmaPlant::with_model(&sc, paper());
        assert_eq!(p.tick(0, 1.0).unwrap().y, 0.0);
        assert!((p.tick(1, 1.0).unwrap().y - (b0 + b1) * 0.5).abs() < 1e-15);
    }

    /// Sample mean and variance (n − 1) of `v`.
    fn moments(v: &[f64]) -> (f64, f64) {
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        (
            mean,
            v.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1.0),
        )
    }

    #[test]
    fn the_noise_sequence_has_the_set_variance_over_1e5_samples() {
        // A = 1, u = 0: y = C e, of variance σ²(1 + c1² + c2²). The sample variance of
        // n = 1e5 draws of a Gaussian MA(2) has a relative standard deviation of
        // √(2(1 + 2ρ1² + 2ρ2²)/n): 0.45 % for C = 1, 0.62 % for C = 1 + 0.8q⁻¹ + 0.5q⁻²
        // (ρ1 = 0.635, ρ2 = 0.265). 2.5 % is four of those: a correct generator fails it
        // for about one seed in 10⁴, a variance off by C's factor 1.89 or by √σ² never.
        let n = 100_000u64;
        for (c, factor) in [(vec![1.0], 1.0), (vec![1.0, 0.8, 0.5], 1.89)] {
            let sc = scenario("seed = 5\n", "noise_variance = 0.01\n", "");
            let mut p = CarmaPlant::with_model(&sc, model(&[1.0], &[1.0], &c, 1));
            assert_eq!(p.seed(), 5);
            let ys: Vec<f64> = (0..=n).map(|k| p.tick(k, 0.0).unwrap().y).collect();
            assert_eq!(ys[0], 0.0, "no draw at tick 0");
            let (mean, var) = moments(&ys[1..]);
            let set = 0.01 * factor;
            assert!(
                ((var - set) / set).abs() < 0.025,
                "C = {c:?}: {var} vs {set}"
            );
            // Within 4 standard errors σ·|C(1)|/√n of 0.
            let c1: f64 = c.iter().sum();
            assert!(mean.abs() < 4.0 * 0.1 * c1 / (n as f64).sqrt(), "{mean}");
        }
    }

    #[test]
    fn noise_defaults_to_the_file_then_zero_and_is_seeded_apart_from_the_events() {
        let sc = scenario("seed = 9\n", "", "");
        let mut m = paper();
        m.file_noise_variance = Some(0.004);
        let p = CarmaPlant::with_model(&sc, m.clone());
        assert_eq!((p.noise_variance(), p.seed()), (0.004, 9));
        let p = CarmaPlant::with_model(&scenario("", "noise_variance = 0.0\nseed = 3\n", ""), m);
        assert_eq!((p.noise_variance(), p.seed()), (0.0, 3));
        assert_eq!(CarmaPlant::with_model(&sc, paper()).noise_variance(), 0.0);
        // e(k) and an output noise event of the same seed and variance are different
        // sequences (streams 1 and 0); each run of a scenario is the same.
        let both = scenario_with_events(
            "seed = 9\n",
            "noise_variance = 0.01\n",
            "",
            "[[events]]\nkind = \"noise\"\nt = 0.0\nvariance = 0.01\n",
        );
        let run = |s: &Scenario| {
            let mut p = CarmaPlant::with_model(s, model(&[1.0], &[1.0], &[1.0], 1));
            (0..50u64)
                .map(|k| p.tick(k, 0.0).unwrap())
                .collect::<Vec<_>>()
        };
        let a = run(&both);
        let values =
            |r: &[Measurement]| r.iter().map(|m| (m.y, m.x[1], m.noise)).collect::<Vec<_>>();
        assert_eq!(
            values(&a),
            values(&run(&both)),
            "x[0] is NaN: compared without it"
        );
        let mut ev = OutputNoise::new(9);
        let mut e = OutputNoise::with_stream(9, E_STREAM);
        assert_eq!(a[0].y, a[0].noise, "tick 0: the output noise only");
        assert_eq!(a[0].noise, ev.sample(0.01));
        for m in &a[1..] {
            assert_eq!(m.noise, ev.sample(0.01));
            assert_eq!(m.x[1], e.sample(0.01));
            assert_ne!(m.noise, m.x[1]);
            assert_eq!(m.y, m.x[1] + m.noise);
        }
    }

    #[test]
    fn loads_apply_as_for_the_emulator() {
        let sc = scenario_with_events(
            "",
            "",
            "",
            "[[events]]\nkind = \"load\"\nt = 3.0\nvalue = 0.25\n",
        );
        let mut p = CarmaPlant::with_model(&sc, paper());
        for k in 0..20u64 {
            let m = p.tick(k, 0.0).unwrap();
            let load = if k >= 10 { 0.25 } else { 0.0 };
            assert_eq!((m.disturbance, m.y), (load, m.x[1] + load), "k = {k}");
        }
    }

    #[test]
    fn non_finite_or_out_of_range_output_diverges_and_stays_diverged() {
        let sc = scenario("", "", "");
        let mut p = CarmaPlant::with_model(&sc, paper());
        p.tick(0, 0.0).unwrap();
        let err = p.tick(1, f64::INFINITY).unwrap_err();
        assert!(
            matches!(&err, PlantError::Diverged { k: 1, reason, .. } if reason.contains("input")),
            "{err}"
        );
        assert_eq!(p.tick(2, 0.0), Err(err));
        // An unstable A grows until it leaves x2_range.
        let mut p = CarmaPlant::with_model(&sc, model(&[1.0, -2.0], &[1.0], &[1.0], 1));
        p.tick(0, 0.0).unwrap();
        let mut k = 1;
        let err = loop {
            match p.tick(k, 1.0) {
                Ok(_) => k += 1,
                Err(e) => break e,
            }
        };
        // y(k) = 2^k − 1 > 50 first at k = 6.
        assert_eq!(k, 6);
        assert!(
            err.to_string().contains("left plant.x2_range [-50, 50]"),
            "{err}"
        );
        // An output beyond any range is not finite: a huge input makes y = inf.
        let sc = scenario("", "", "x2_range = [-1e308, 1e308]\n");
        let mut p = CarmaPlant::with_model(&sc, model(&[1.0], &[1e300], &[1.0], 1));
        p.tick(0, 0.0).unwrap();
        let err = p.tick(1, 1e300).unwrap_err();
        assert!(err.to_string().contains("y = inf is not finite"), "{err}");
        // An offset outside the range fails at tick 0.
        let sc = scenario("", "y_offset = 300.0\n", "");
        let err = CarmaPlant::with_model(&sc, paper())
            .tick(0, 0.0)
            .unwrap_err();
        assert!(matches!(err, PlantError::Diverged { k: 0, .. }), "{err}");
    }

    #[test]
    fn ticks_must_come_in_order() {
        let mut p = CarmaPlant::with_model(&scenario("", "", ""), paper());
        assert_eq!(
            p.tick(1, 0.0),
            Err(PlantError::OutOfOrder {
                expected: 0,
                got: 1
            })
        );
        p.tick(0, 0.0).unwrap();
        assert_eq!(
            p.tick(0, 0.0),
            Err(PlantError::OutOfOrder {
                expected: 1,
                got: 0
            })
        );
        assert!((p.tick(1, 1.0).unwrap().y - 0.09).abs() < 1e-15);
        assert_eq!(p.period_s(), 0.3);
    }

    #[test]
    fn schur_cohn_finds_roots_outside_the_unit_circle() {
        assert!(is_schur_stable(&[1.0]));
        assert!(is_schur_stable(&[1.0, -0.5]));
        assert!(is_schur_stable(&ModelSpec::default().c));
        assert!(is_schur_stable(&[1.0, 0.0, 0.25])); // ±0.5j
        assert!(is_schur_stable(&[1.0, 0.8, 0.5])); // |r|² = 0.5
        assert!(is_schur_stable(&[1.0, -1.89, 0.891])); // 0.99 and 0.9
        assert!(is_schur_stable(&[1.0, 0.5, 0.0, 0.0])); // roots at 0
        assert!(!is_schur_stable(&[1.0, -2.0]));
        assert!(!is_schur_stable(&[1.0, -1.0])); // on the circle
        assert!(!is_schur_stable(&[1.0, -2.5, 1.0])); // 2 and 0.5
        assert!(!is_schur_stable(&[1.0, -2.01, 1.01])); // 1.01 and 1
        assert!(!is_schur_stable(&[1.0, 0.0, 1.5625])); // ±1.25j
        assert!(!is_schur_stable(&[1.0, f64::NAN]));
        // Third order, one root outside: (1 − 0.5q⁻¹)(1 − 0.2q⁻¹)(1 − 1.1q⁻¹).
        assert!(!is_schur_stable(&[1.0, -1.8, 0.87, -0.11]));
        assert!(is_schur_stable(&[1.0, -1.6, 0.73, -0.09])); // 0.5, 0.2, 0.9
    }

    #[test]
    fn the_model_file_is_checked_and_named() {
        let dir = tempfile::tempdir().unwrap();
        let f = |name: &str, text: &str| {
            let p = dir.path().join(name);
            std::fs::write(&p, text).unwrap();
            p
        };
        let ok = f(
            "ok.toml",
            "a = [1.0, -1.8419, 0.8422]\nb = [0.09, -0.0888]\nc = [1.0, -0.0681, -0.0401]\nd = 1\nnoise_variance = 0.0048\n",
        );
        let m = CarmaModel::load(&ok).unwrap();
        assert_eq!(
            (m.file_noise_variance, m.orders()),
            (Some(0.0048), (2, 1, 2))
        );
        let missing = dir.path().join("nope.toml");
        let e = CarmaModel::load(&missing).unwrap_err().to_string();
        assert!(
            e.starts_with(&format!(
                "field `plant.carma.file` = {:?}: cannot read:",
                missing.display().to_string()
            )),
            "{e}"
        );
        let e = CarmaModel::load(&f("bad.toml", "a = [1.0\n"))
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("field `plant.carma.file`: ") && e.contains("bad.toml"),
            "{e}"
        );
        let e = CarmaModel::load(&f("a.toml", "a = [2.0, -0.5]\nb = [1.0]\n"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("a.toml: field `model.a[0]` = 2: must be 1 (monic"),
            "{e}"
        );
        let e = CarmaModel::load(&f(
            "c.toml",
            "a = [1.0, -0.5]\nb = [1.0]\nc = [1.0, -2.5, 1.0]\n",
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("c.toml: field `model.c` = [1.0, -2.5, 1.0]: must have every root strictly inside the unit circle"),
            "{e}"
        );
        let e = CarmaModel::load(&f(
            "v.toml",
            "a = [1.0]\nb = [1.0]\nnoise_variance = -1.0\n",
        ))
        .unwrap_err()
        .to_string();
        assert!(
            e.contains("v.toml: field `noise_variance` = -1: must be a finite variance >= 0"),
            "{e}"
        );
    }
}
