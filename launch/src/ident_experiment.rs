//! Identification experiments: drive the plant with a PRBS (open loop or as a dither around a
//! stabilizing law), record, fit a CARMA model by ELS, validate it on a second data set with
//! R² (eq 38), and write a model file that `hil design --model` and scenarios accept.

use hil_common::Scenario;
use hil_common::error::ConfigError;
use hil_common::scenario::{ExcitationSpec, ModelSpec};
use hil_common::trajectory::TrajectoryRow;
use hil_controller::ident::els::{ElsOptions, els_stretches};
use hil_controller::ident::validate::{failures, predict_one_step, r_squared, simulate};
use hil_controller::ident::{IdentError, Identified, Orders};
use hil_controller::poly::Poly;
use serde::Serialize;

/// Input/output records of one experiment: one or more stretches of consecutive ticks,
/// one after the other (a live run's holes, its bad reads and lost samples, split it).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Records {
    /// u(k).
    pub u: Vec<f64>,
    /// y(k).
    pub y: Vec<f64>,
    /// Where a stretch after the first starts (indices into `u` and `y`, increasing, none
    /// 0); empty for one unbroken record.
    pub breaks: Vec<usize>,
}

impl Records {
    /// One unbroken record.
    pub fn unbroken(u: Vec<f64>, y: Vec<f64>) -> Self {
        Self {
            u,
            y,
            breaks: Vec::new(),
        }
    }

    /// From trajectory rows (u(k) is the command computed at tick k, applied over the next
    /// period, so y(k) responds to u(k−1): delay d = 1).
    pub fn from_rows(rows: &[TrajectoryRow]) -> Self {
        Self::unbroken(
            rows.iter().map(|r| r.u).collect(),
            rows.iter().map(|r| r.y).collect(),
        )
    }

    /// The stretches, as index ranges.
    pub fn stretches(&self) -> Vec<std::ops::Range<usize>> {
        let mut starts = vec![0];
        starts.extend(&self.breaks);
        let mut ends = self.breaks.clone();
        ends.push(self.u.len());
        starts.into_iter().zip(ends).map(|(a, b)| a..b).collect()
    }

    /// The longest stretch, as one unbroken record (the first of equal ones).
    pub fn longest(&self) -> Records {
        let s = self
            .stretches()
            .into_iter()
            .rev()
            .max_by_key(|s| s.len())
            .unwrap_or(0..0);
        Self::unbroken(self.u[s.clone()].to_vec(), self.y[s].to_vec())
    }

    /// Split at sample `n` into (first, rest).
    pub fn split(&self, n: usize) -> (Records, Records) {
        let n = n.min(self.u.len());
        (
            Records {
                u: self.u[..n].to_vec(),
                y: self.y[..n].to_vec(),
                breaks: self.breaks.iter().copied().filter(|&b| b < n).collect(),
            },
            Records {
                u: self.u[n..].to_vec(),
                y: self.y[n..].to_vec(),
                breaks: self
                    .breaks
                    .iter()
                    .filter(|&&b| b > n)
                    .map(|b| b - n)
                    .collect(),
            },
        )
    }
}

/// PRBS amplitude of `hil identify` when neither `--amplitude` nor the scenario's
/// `[excitation]` sets one, units of u.
pub const DEFAULT_AMPLITUDE: f64 = 0.2;
/// Samples per PRBS bit when neither `--hold` nor the scenario's `[excitation]` sets it.
pub const DEFAULT_HOLD: u32 = 4;
/// PRBS seed when neither `--seed` nor the scenario's `[excitation]` sets it.
pub const DEFAULT_SEED: u32 = 3;

/// The excitation flags of `hil identify` as given on the command line (`None`, `false`:
/// not given).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct ExcitationFlags {
    /// `--amplitude A`, units of u.
    pub amplitude: Option<f64>,
    /// `--hold N`, samples per PRBS bit.
    pub hold: Option<u32>,
    /// `--seed S`.
    pub seed: Option<u32>,
    /// `--open-loop`.
    pub open_loop: bool,
    /// `--offset U`, units of u.
    pub offset: Option<f64>,
}

impl ExcitationFlags {
    /// The experiment's excitation: each flag given replaces its field of the scenario's
    /// `[excitation]` (`scenario`), the others keep the scenario's values, and without the
    /// table they take [`DEFAULT_AMPLITUDE`], [`DEFAULT_HOLD`], [`DEFAULT_SEED`], closed
    /// loop. `--offset` on a closed-loop experiment is refused: the law sets u there, and
    /// the offset would be ignored.
    pub fn resolve(&self, scenario: Option<ExcitationSpec>) -> Result<ExcitationSpec, ConfigError> {
        let base = scenario.unwrap_or(ExcitationSpec {
            amplitude: DEFAULT_AMPLITUDE,
            hold: DEFAULT_HOLD,
            seed: DEFAULT_SEED,
            open_loop: false,
            offset: None,
        });
        let x = ExcitationSpec {
            amplitude: self.amplitude.unwrap_or(base.amplitude),
            hold: self.hold.unwrap_or(base.hold),
            seed: self.seed.unwrap_or(base.seed),
            open_loop: self.open_loop || base.open_loop,
            offset: self.offset.or(base.offset),
        };
        if let Some(o) = self.offset
            && !x.open_loop
        {
            return Err(ConfigError::invalid(
                "command line",
                "--offset",
                o.to_string(),
                "sets the level of u of an open-loop experiment, and this one is closed loop (the law sets u; add --open-loop, or open_loop = true in [excitation])",
            ));
        }
        Ok(x)
    }
}

/// The estimation and validation experiments for a scenario: the validation run uses the
/// next PRBS seed and the reference scaled by 1.05 (operating points close to, but not equal
/// to, those of the estimation run, as in the paper's section 5).
pub fn experiments(
    sc: &Scenario,
    excitation: ExcitationSpec,
) -> Result<(Records, Records), String> {
    let (est, val) = experiment_scenarios(sc, excitation);
    let run = |s: &Scenario| -> Result<Records, String> {
        let r = crate::offline_sim::simulate(s).map_err(|e| e.to_string())?;
        if let (Some(t), Some(why)) = (r.diverged_at_s, r.diverged_reason) {
            return Err(format!(
                "the experiment diverged at t = {t:.1} s ({why}); lower the amplitude or stabilize the loop"
            ));
        }
        Ok(Records::from_rows(&r.rows))
    };
    Ok((run(&est)?, run(&val)?))
}

/// The two scenarios of an experiment: estimation (the excitation as given) and validation
/// (next PRBS seed, reference × 1.05).
pub fn experiment_scenarios(sc: &Scenario, excitation: ExcitationSpec) -> (Scenario, Scenario) {
    let mut est = sc.clone();
    est.excitation = Some(excitation);
    let mut val = est.clone();
    val.excitation = Some(ExcitationSpec {
        seed: excitation.seed.wrapping_add(1),
        ..excitation
    });
    for s in &mut val.reference.steps {
        s.value *= 1.05;
    }
    (est, val)
}

/// How one live experiment went (from its `report.json`): a deadline miss means the plant
/// held the previous command instead of the recorded one, a bad-quality sample is a y the
/// fit cannot use; both bias or shorten the data.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunHealth {
    /// `estimation` or `validation`.
    pub run: String,
    /// Ticks the run was to have.
    pub expected_samples: u64,
    /// Deadline misses.
    pub deadline_misses: u64,
    /// Sensor samples of bad quality (failed or implausible reads).
    pub bad_quality_samples: u64,
    /// Samples lost in transport.
    pub lost_samples: u64,
    /// Samples the fit kept: every tick with a good reading and its command.
    pub samples_kept: usize,
    /// How many stretches of consecutive ticks they make (a hole splits them).
    pub stretches: usize,
}

impl RunHealth {
    /// Share of the expected ticks that missed their deadline or read badly.
    pub fn faulty_fraction(&self) -> f64 {
        (self.deadline_misses + self.bad_quality_samples) as f64
            / self.expected_samples.max(1) as f64
    }

    /// A sentence for the reader: what went wrong in this run, if anything.
    pub fn describe(&self) -> String {
        format!(
            "the {} run had {} deadline misses and {} bad-quality samples in {} ticks ({} lost); {} good samples in {} stretches were kept",
            self.run,
            self.deadline_misses,
            self.bad_quality_samples,
            self.expected_samples,
            self.lost_samples,
            self.samples_kept,
            self.stretches
        )
    }
}

/// Share of faulty ticks (misses + bad reads) above which an estimate is flagged unreliable.
pub const FAULTY_FRACTION_WARNING: f64 = 0.005;

/// What `identify.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct IdentReport {
    /// A, q^0 first.
    pub a: Vec<f64>,
    /// B.
    pub b: Vec<f64>,
    /// C.
    pub c: Vec<f64>,
    /// Delay, samples.
    pub d: usize,
    /// Roots of A, B, C in the z-plane, [re, im].
    pub roots_a: Vec<[f64; 2]>,
    /// Roots of B.
    pub roots_b: Vec<[f64; 2]>,
    /// Roots of C.
    pub roots_c: Vec<[f64; 2]>,
    /// R² (eq 38) of the one-step-ahead CARMA predictor on the validation set.
    pub r2_prediction: f64,
    /// R² of the free-run simulation A ŷ = q^-d B u on the validation set.
    pub r2_simulation: f64,
    /// Residual variance σ̂².
    pub noise_variance: f64,
    /// The validations the model fails: `one_step` (R² below
    /// `hil_controller::ident::validate::MIN_R2_PREDICTION`), `free_run` (below
    /// `MIN_R2_SIMULATION`); each is also a warning.
    pub failed_validations: Vec<&'static str>,
    /// Estimation and validation samples.
    pub samples: [usize; 2],
    /// Problems a user must know about.
    pub warnings: Vec<String>,
    /// Live experiments: how each run went (empty offline).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub runs: Vec<RunHealth>,
    /// Validation data and the two model outputs, for the plot (not serialized).
    #[serde(skip)]
    pub validation: (Vec<f64>, Vec<f64>, Vec<f64>),
}

impl IdentReport {
    /// The model file content (`hil design --model` and a scenario's `[model]`).
    pub fn model_spec(&self) -> ModelSpec {
        ModelSpec {
            a: self.a.clone(),
            b: self.b.clone(),
            c: self.c.clone(),
            d: self.d,
            incremental: true,
        }
    }
}

fn roots(p: &[f64]) -> Vec<[f64; 2]> {
    Poly::new(p.to_vec())
        .roots()
        .iter()
        .map(|r| [r.re, r.im])
        .collect()
}

/// Fit on every stretch of `est`, validate on the longest stretch of `val` (the one-step
/// predictor and the free run need an unbroken record).
pub fn fit(
    est: &Records,
    val: &Records,
    orders: Orders,
    opt: ElsOptions,
) -> Result<IdentReport, IdentError> {
    let m: Identified = els_stretches(&est.u, &est.y, &est.stretches(), orders, opt)?;
    let val = &val.longest();
    hil_controller::ident::check_data(&val.u, &val.y, orders)?;
    let lag = orders.lag();
    let pred = predict_one_step(&m, &val.u, &val.y);
    let sim = simulate(&m, &val.u, &val.y);
    let r2p = r_squared(&val.y, &pred, lag);
    let r2s = r_squared(&val.y, &sim, lag);
    let mut warnings = Vec::new();
    let rc = roots(&m.c);
    if let Some(r) = rc
        .iter()
        .map(|[a, b]| (a * a + b * b).sqrt())
        .find(|&r| r >= 1.0)
    {
        warnings.push(format!(
            "C has a root of magnitude {r:.4} on or outside the unit circle: the predictor of eq (11) would be unstable and `hil design` refuses this model; use nc = 0 or more data"
        ));
    }
    let mean = est.u.iter().sum::<f64>() / est.u.len() as f64;
    let var_u = est.u.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / est.u.len() as f64;
    let snr = var_u / m.noise_variance.max(1e-300);
    let max_rel_se = m
        .param_variance
        .iter()
        .zip(m.a.iter().skip(1).chain(&m.b).chain(m.c.iter().skip(1)))
        .map(|(v, th)| v.sqrt() / th.abs().max(1e-3))
        .fold(0.0f64, f64::max);
    if max_rel_se > 0.5 {
        warnings.push(format!(
            "the data do not excite the plant enough: a parameter has a standard error of {:.0} % of its value (input variance {var_u:.3e}, residual variance {:.3e}); raise the amplitude or the number of samples",
            100.0 * max_rel_se,
            m.noise_variance
        ));
    } else if snr < 1e-3 {
        warnings.push(format!(
            "the input variance {var_u:.3e} is tiny against the residual variance {:.3e}",
            m.noise_variance
        ));
    }
    let failed = failures(r2p, r2s);
    warnings.extend(failed.iter().map(ToString::to_string));
    Ok(IdentReport {
        roots_a: roots(&m.a),
        roots_b: roots(&m.b),
        roots_c: rc,
        a: m.a,
        b: m.b,
        c: m.c,
        d: orders.d,
        r2_prediction: r2p,
        r2_simulation: r2s,
        noise_variance: m.noise_variance,
        failed_validations: failed.iter().map(|f| f.name()).collect(),
        samples: [est.u.len(), val.u.len()],
        warnings,
        runs: Vec::new(),
        validation: (val.y.clone(), pred, sim),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const TABLE: ExcitationSpec = ExcitationSpec {
        amplitude: 0.2,
        hold: 4,
        seed: 3,
        open_loop: false,
        offset: None,
    };

    #[test]
    fn each_excitation_flag_given_replaces_its_field_of_the_scenarios_table() {
        let none = ExcitationFlags::default();
        assert_eq!(none.resolve(Some(TABLE)).unwrap(), TABLE);
        let x = ExcitationFlags {
            hold: Some(8),
            seed: Some(11),
            open_loop: true,
            offset: Some(2.5),
            ..none
        }
        .resolve(Some(TABLE))
        .unwrap();
        assert_eq!(
            x,
            ExcitationSpec {
                amplitude: 0.2,
                hold: 8,
                seed: 11,
                open_loop: true,
                offset: Some(2.5),
            }
        );
        // Without the table: the defaults, the flags over them.
        let x = ExcitationFlags {
            amplitude: Some(0.5),
            ..none
        }
        .resolve(None)
        .unwrap();
        assert_eq!(
            (x.amplitude, x.hold, x.seed, x.open_loop),
            (0.5, 4, 3, false)
        );
        // A scenario's open loop stays open without the flag, and takes --offset.
        let open = ExcitationSpec {
            open_loop: true,
            offset: Some(1.0),
            ..TABLE
        };
        let x = ExcitationFlags {
            offset: Some(-0.5),
            ..none
        }
        .resolve(Some(open))
        .unwrap();
        assert_eq!((x.open_loop, x.offset), (true, Some(-0.5)));
    }

    #[test]
    fn an_offset_on_a_closed_loop_experiment_is_refused() {
        let e = ExcitationFlags {
            offset: Some(2.5),
            ..Default::default()
        }
        .resolve(Some(TABLE))
        .unwrap_err()
        .to_string();
        assert!(
            e.starts_with("command line: field `--offset` = 2.5: ") && e.contains("--open-loop"),
            "{e}"
        );
    }
}
