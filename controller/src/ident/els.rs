//! Extended recursive least squares (ELS) for CARMA models A y = q^-d B u + C ξ.
//!
//! Regressor φ(k) = [−y(k−1) … −y(k−na), u(k−d) … u(k−d−nb), ε(k−1) … ε(k−nc)] where ε are
//! the a-posteriori residuals standing in for the unmeasured ξ; θ = [a, b, c]. With
//! forgetting factor λ_f ∈ (0, 1] and P(0) = p0·I:
//!
//! K = P φ / (λ_f + φᵀ P φ),  θ ← θ + K (y(k) − φᵀ θ),  P ← (P − K φᵀ P) / λ_f,
//! ε(k) = y(k) − φ(k)ᵀ θ(k).
//!
//! The data are optionally detrended (their means removed) first; the paper's model is
//! identified on raw data, which is the default.
//!
//! Live data have holes (a failed read, a lost sample): [`els_stretches`] runs the same
//! recursion over several stretches of consecutive ticks, one after the other, with no
//! regressor reaching across a hole; each stretch spends its first `lag` samples on
//! filling φ. The paper identifies on one unbroken record; on one stretch the two are the
//! same computation.

use super::{IdentError, Identified, Orders, check_data};
use nalgebra::{DMatrix, DVector};

/// Options of the estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ElsOptions {
    /// Forgetting factor λ_f ∈ (0, 1] (1: no forgetting).
    pub forgetting: f64,
    /// Initial covariance P(0) = p0·I, p0 > 0.
    pub p0: f64,
    /// Passes over the data (the C estimate improves with a second pass over short data);
    /// 0 counts as 1, at most [`MAX_ELS_PASSES`].
    pub passes: usize,
}

/// Largest number of ELS passes over the data ([`ElsOptions::passes`]); each costs
/// O(samples · params²).
pub const MAX_ELS_PASSES: usize = 100;

impl Default for ElsOptions {
    fn default() -> Self {
        Self {
            forgetting: 1.0,
            p0: 1e4,
            passes: 2,
        }
    }
}

/// Run ELS over (u, y), one unbroken record.
pub fn els(
    u: &[f64],
    y: &[f64],
    orders: Orders,
    opt: ElsOptions,
) -> Result<Identified, IdentError> {
    let whole = 0..u.len();
    els_stretches(u, y, std::slice::from_ref(&whole), orders, opt)
}

/// Run ELS over the stretches `stretches` of (u, y): ranges of indices, each a run of
/// consecutive ticks, in order and not overlapping. Stretches no longer than the model's
/// lag add nothing. The data must hold enough: `lag + 10 · params` samples, where each
/// stretch counts with its length less the lag (on one stretch, [`check_data`]'s rule).
pub fn els_stretches(
    u: &[f64],
    y: &[f64],
    stretches: &[std::ops::Range<usize>],
    orders: Orders,
    opt: ElsOptions,
) -> Result<Identified, IdentError> {
    let lag = orders.lag();
    if let Some((i, s)) = stretches.iter().enumerate().find(|(i, s)| {
        s.start > s.end || s.end > u.len() || (*i > 0 && s.start < stretches[i - 1].end)
    }) {
        return Err(IdentError::Invalid {
            field: "stretches",
            value: format!("{i}: {s:?}"),
            reason: "must be ordered, not overlapping ranges within the data",
        });
    }
    let usable: usize = stretches.iter().map(|s| s.len().saturating_sub(lag)).sum();
    // The checks of one record (orders, lengths, finite values, input variance) on the
    // data, and its length rule on what the stretches make usable (data too short as a
    // whole are too short in stretches too).
    match check_data(u, y, orders) {
        Ok(()) | Err(IdentError::TooShort { .. }) => {}
        Err(e) => return Err(e),
    }
    let need = lag + 10 * orders.n_params();
    if usable + lag < need {
        return Err(IdentError::TooShort {
            n: (usable + lag).min(u.len()),
            params: orders.n_params(),
            need,
        });
    }
    if !(opt.forgetting > 0.0 && opt.forgetting <= 1.0) {
        return Err(IdentError::Invalid {
            field: "forgetting",
            value: opt.forgetting.to_string(),
            reason: "must be in (0, 1]",
        });
    }
    if !(opt.p0.is_finite() && opt.p0 > 0.0) {
        return Err(IdentError::Invalid {
            field: "p0",
            value: opt.p0.to_string(),
            reason: "must be > 0",
        });
    }
    if opt.passes > MAX_ELS_PASSES {
        return Err(IdentError::Invalid {
            field: "passes",
            value: opt.passes.to_string(),
            reason: "at most MAX_ELS_PASSES = 100",
        });
    }
    let n = orders.n_params();
    let mut theta = DVector::<f64>::zeros(n);
    let mut p = DMatrix::<f64>::identity(n, n) * opt.p0;
    let mut eps = vec![0.0; y.len()];
    let mut phi = DVector::<f64>::zeros(n);
    for pass in 0..opt.passes.max(1) {
        if pass > 0 {
            // Restart the covariance, keep θ and the residual history of the last pass.
            p = DMatrix::identity(n, n) * opt.p0;
        }
        for k in stretches.iter().flat_map(|s| s.start + lag..s.end) {
            regressor(&mut phi, u, y, &eps, k, orders);
            let pphi = &p * &phi;
            let denom = opt.forgetting + phi.dot(&pphi);
            let gain = &pphi / denom;
            let err = y[k] - phi.dot(&theta);
            theta += &gain * err;
            p = (&p - &gain * pphi.transpose()) / opt.forgetting;
            // keep P symmetric against round-off
            p = (&p + p.transpose()) * 0.5;
            eps[k] = y[k] - phi.dot(&theta);
        }
    }
    let sse: f64 = stretches
        .iter()
        .flat_map(|s| s.start + lag..s.end)
        .map(|k| eps[k] * eps[k])
        .sum();
    let sigma2 = sse / usable.saturating_sub(n).max(1) as f64;
    let var = (0..n).map(|i| sigma2 * p[(i, i)]).collect();
    Ok(Identified::from_theta(
        orders,
        theta.as_slice(),
        sigma2,
        var,
    ))
}

fn regressor(phi: &mut DVector<f64>, u: &[f64], y: &[f64], eps: &[f64], k: usize, o: Orders) {
    let mut j = 0;
    for i in 1..=o.na {
        phi[j] = -y[k - i];
        j += 1;
    }
    for i in 0..=o.nb {
        phi[j] = u[k - o.d - i];
        j += 1;
    }
    for i in 1..=o.nc {
        phi[j] = eps[k - i];
        j += 1;
    }
}
