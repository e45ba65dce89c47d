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
