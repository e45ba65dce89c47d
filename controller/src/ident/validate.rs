//! Validation of an identified model by the multiple correlation index R² (paper eq 38):
//! R² = 1 − Σ (y − ŷ)² / Σ (y − ȳ)².
//!
//! Two model outputs ŷ are offered: the one-step-ahead predictor of the CARMA model,
//! C ŷ(k|k−1) = (C − A) y(k) + q^-d B u(k) (what ELS minimizes; the paper does not say which
//! it used), and the free-run simulation A ŷ = q^-d B u, which ignores every measured y and
//! is much harder to satisfy on a plant with an unstable operating point.

use super::Identified;

/// R² of eq (38) of `yhat` against `y` over samples `from..`.
pub fn r_squared(y: &[f64], yhat: &[f64], from: usize) -> f64 {
    let y = &y[from..];
    let yhat = &yhat[from..];
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let ss_res: f64 = y.iter().zip(yhat).map(|(a, b)| (a - b) * (a - b)).sum();
    let ss_tot: f64 = y.iter().map(|a| (a - mean) * (a - mean)).sum();
    1.0 - ss_res / ss_tot
}

/// One-step-ahead prediction of the CARMA model over (u, y); the first `lag` samples are
/// copied from y.
pub fn predict_one_step(m: &Identified, u: &[f64], y: &[f64]) -> Vec<f64> {
    let o = m.orders;
    let lag = o.lag();
    let mut yhat = y.to_vec();
    // ŷ(k) = −Σ a_i y(k−i) + Σ b_i u(k−d−i) + Σ c_i (y(k−i) − ŷ(k−i))
    for k in lag..y.len() {
        let mut v = 0.0;
        for i in 1..m.a.len() {
            v -= m.a[i] * y[k - i];
        }
        for (i, b) in m.b.iter().enumerate() {
            v += b * u[k - o.d - i];
        }
        for i in 1..m.c.len() {
            v += m.c[i] * (y[k - i] - yhat[k - i]);
        }
        yhat[k] = v;
    }
    yhat
}

/// Free-run simulation A ŷ = q^-d B u from the first `lag` measured samples.
pub fn simulate(m: &Identified, u: &[f64], y: &[f64]) -> Vec<f64> {
    let o = m.orders;
    let lag = o.lag();
    let mut yhat = y.to_vec();
    for k in lag..y.len() {
        let mut v = 0.0;
        for i in 1..m.a.len() {
            v -= m.a[i] * yhat[k - i];
        }
        for (i, b) in m.b.iter().enumerate() {
            v += b * u[k - o.d - i];
        }
        yhat[k] = v;
    }
    yhat
}

/// Least R² (eq 38) of the one-step-ahead predictor on the validation set for a model to
/// pass its validation (below it the model is not adequate).
pub const MIN_R2_PREDICTION: f64 = 0.8;

/// Least R² of the free-run simulation on the validation set for a model to pass its
/// free-run validation: below 0 the simulation is further from the data than their mean.
pub const MIN_R2_SIMULATION: f64 = 0.0;

/// A validation an identified model fails.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ValidationFailure {
    /// The one-step-ahead predictor's R² is below [`MIN_R2_PREDICTION`] (or not a number).
    Prediction {
        /// Its R².
        r2: f64,
    },
    /// The free-run simulation's R² is below [`MIN_R2_SIMULATION`] (or not a number).
    FreeRun {
        /// Its R².
        r2: f64,
    },
}

impl ValidationFailure {
    /// `one_step` or `free_run`: which validation failed.
    pub fn name(&self) -> &'static str {
        match self {
            ValidationFailure::Prediction { .. } => "one_step",
            ValidationFailure::FreeRun { .. } => "free_run",
        }
    }
}

impl std::fmt::Display for ValidationFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            ValidationFailure::Prediction { r2 } => write!(
                f,
                "the model fails its validation: R² = {r2:.4} of the one-step-ahead prediction on the validation set is below {MIN_R2_PREDICTION} (MIN_R2_PREDICTION); the model is not adequate"
            ),
            ValidationFailure::FreeRun { r2 } => write!(
                f,
                "the model fails its free-run validation: R² = {r2:.4} of the simulation A ŷ = q⁻ᵈ B u on the validation set is below {MIN_R2_SIMULATION} (MIN_R2_SIMULATION: further from the data than their mean); without the measured y it does not reproduce the plant, so a simulation from it (a `[plant] kind = \"carma\"` plant, an open-loop prediction) departs from the plant's own response"
            ),
        }
    }
}

/// The validations failed by a model whose one-step-ahead and free-run R² are
/// `r2_prediction` and `r2_simulation` (empty: it passes both). A NaN R² (validation data
/// without variance, or a model that blows up) fails.
pub fn failures(r2_prediction: f64, r2_simulation: f64) -> Vec<ValidationFailure> {
    let mut out = Vec::new();
    if r2_prediction.is_nan() || r2_prediction < MIN_R2_PREDICTION {
        out.push(ValidationFailure::Prediction { r2: r2_prediction });
    }
    if r2_simulation.is_nan() || r2_simulation < MIN_R2_SIMULATION {
        out.push(ValidationFailure::FreeRun { r2: r2_simulation });
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_model_below_either_bound_fails_that_validation_and_nan_fails() {
        assert_eq!(failures(0.9938, 0.5), vec![]);
        assert_eq!(failures(0.8, 0.0), vec![], "the bounds themselves pass");
        // The CSTR's identification: one step ahead fine, the free run far off.
        let f = failures(0.9938, -7.2057);
        assert_eq!(f, vec![ValidationFailure::FreeRun { r2: -7.2057 }]);
        assert_eq!(f[0].name(), "free_run");
        let text = f[0].to_string();
        assert!(
            text.contains("fails its free-run validation") && text.contains("R² = -7.2057"),
            "{text}"
        );
        let f = failures(0.4113, -212.37);
        assert_eq!(f.len(), 2);
        assert!(f[0].to_string().contains("R² = 0.4113"), "{}", f[0]);
        assert_eq!(failures(f64::NAN, f64::NAN).len(), 2);
    }

    #[test]
    fn r_squared_of_a_perfect_fit_is_one_and_of_the_mean_zero() {
        let y = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(r_squared(&y, &y, 0), 1.0);
        assert_eq!(r_squared(&y, &[2.5; 4], 0), 0.0);
    }
}
