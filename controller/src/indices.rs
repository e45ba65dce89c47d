//! Performance indices of a closed-loop run: ISE, IAE, ISU, TVC (paper eqs 33-36) and the
//! variances of Δu, u, y and of the generalized output φ (paper Table 2).
//!
//! The generalized output. Eq (2) with the minimum-order choice P = T = 1, Q = λ (acting on
//! Δu in the incremental law) is φ(k+Ny) = y(k+Ny) − y_r(k+d) + λ·Δu(k). Its realized value
//! over a recorded run is therefore
//!
//! φ(k) = y(k) − y_r(k − Ny + d) + λ·Δu(k − Ny),  for k >= Ny,
//!
//! which is what [`IndexAccumulator`] accumulates (samples k < Ny are not counted in var_phi).
//! (The paper writes `+T y_r − Q u` in eq (2); with that sign the minimization would reward
//! tracking error, so we read it as the usual `P y − T y_r + Q u`.) For GPC the same
//! definition is used with its Ny and λ; for PID, λ = 0 and Ny = d.
//!
//! Variances are population variances (divide by n), accumulated with Welford's method so
//! that the monitor can compute them live over hours without loss of precision.

use hil_common::trajectory::TrajectoryRow;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// The indices of one run (all sums over k = 1..n as in eqs 33-36; dimensionless units of y, u).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
pub struct PerformanceIndices {
    /// Σ e(k)², e = y_r − y (eq 33).
    pub ise: f64,
    /// Σ |e(k)| (eq 34).
    pub iae: f64,
    /// Σ u(k)² (eq 35).
    pub isu: f64,
    /// Σ |Δu(k)| (eq 36).
    pub tvc: f64,
    /// Variance of Δu.
    pub var_du: f64,
    /// Variance of u.
    pub var_u: f64,
    /// Variance of y.
    pub var_y: f64,
    /// Variance of the generalized output φ (see module doc).
    pub var_phi: f64,
    /// Number of samples accumulated.
    pub samples: u64,
}

/// (λ, Ny, d) of the generalized output φ used for `var_phi` (see the module doc); the
/// scenario's are given by [`crate::law::phi_params`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PhiParams {
    /// Control weighting λ, dimensionless.
    pub lambda: f64,
    /// Prediction horizon Ny, samples.
    pub ny: usize,
    /// Delay d, samples.
    pub d: usize,
}

/// Running mean and variance (Welford).
#[derive(Debug, Clone, Copy, Default)]
struct Welford {
    n: u64,
    mean: f64,
    m2: f64,
}

impl Welford {
    fn push(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }
    fn variance(&self) -> f64 {
        if self.n == 0 {
            0.0
        } else {
            self.m2 / self.n as f64
        }
    }
}

/// Accumulates [`PerformanceIndices`] one sample at a time (live in the monitor, or over a
/// finished trajectory).
#[derive(Debug, Clone)]
pub struct IndexAccumulator {
    lambda: f64,
    ny: usize,
    d: usize,
    ise: f64,
    iae: f64,
    isu: f64,
    tvc: f64,
    du: Welford,
    u: Welford,
    y: Welford,
    phi: Welford,
    /// Last Ny + 1 rows, newest at the back.
    window: VecDeque<TrajectoryRow>,
}

/// Rows of the φ window allocated up front; more are allocated as they come.
const WINDOW_PREALLOC: usize = 4096;

impl IndexAccumulator {
    /// An empty accumulator for φ with `phi` (Ny is raised to d if below it).
    pub fn new(phi: PhiParams) -> Self {
        let PhiParams { lambda, ny, d } = phi;
        let ny = ny.max(d);
        Self {
            lambda,
            ny,
            d,
            ise: 0.0,
            iae: 0.0,
            isu: 0.0,
            tvc: 0.0,
            du: Welford::default(),
            u: Welford::default(),
            y: Welford::default(),
            phi: Welford::default(),
            // Grown as rows come (a scenario's Ny is bounded when it is read, but a
            // PhiParams can be built by hand).
            window: VecDeque::with_capacity(ny.saturating_add(1).min(WINDOW_PREALLOC)),
        }
    }

    /// Add sample k (rows must come in order of k).
    pub fn push(&mut self, row: &TrajectoryRow) {
        let e = row.y_r - row.y;
        self.ise += e * e;
        self.iae += e.abs();
        self.isu += row.u * row.u;
        self.tvc += row.du.abs();
        self.du.push(row.du);
        self.u.push(row.u);
        self.y.push(row.y);
        if self.window.len() == self.ny + 1 {
            self.window.pop_front();
        }
        self.window.push_back(*row);
        if self.window.len() == self.ny + 1 {
            // window[0] is k − Ny; k − Ny + d is index d.
            let phi = row.y - self.window[self.d].y_r + self.lambda * self.window[0].du;
            self.phi.push(phi);
        }
    }

    /// The indices so far.
    pub fn finish(&self) -> PerformanceIndices {
        PerformanceIndices {
            ise: self.ise,
            iae: self.iae,
            isu: self.isu,
            tvc: self.tvc,
            var_du: self.du.variance(),
            var_u: self.u.variance(),
            var_y: self.y.variance(),
            var_phi: self.phi.variance(),
            samples: self.u.n,
        }
    }

    /// Indices of a whole trajectory.
    pub fn over(rows: &[TrajectoryRow], phi: PhiParams) -> PerformanceIndices {
        let mut acc = Self::new(phi);
        rows.iter().for_each(|r| acc.push(r));
        acc.finish()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(k: u64, y_r: f64, y: f64, u: f64, du: f64) -> TrajectoryRow {
        TrajectoryRow {
            t: k as f64 * 0.3,
            y_r,
            y,
            u,
            du,
        }
    }

    #[test]
    fn sums_follow_eqs_33_to_36() {
        let rows = [
            row(0, 1.0, 0.0, 0.5, 0.5),
            row(1, 1.0, 2.0, -0.5, -1.0),
            row(2, 1.0, 1.5, 1.0, 1.5),
        ];
        let ix = IndexAccumulator::over(
            &rows,
            PhiParams {
                lambda: 0.0,
                ny: 1,
                d: 1,
            },
        );
        assert_eq!(ix.ise, 1.0 + 1.0 + 0.25);
        assert_eq!(ix.iae, 1.0 + 1.0 + 0.5);
        assert_eq!(ix.isu, 0.25 + 0.25 + 1.0);
        assert_eq!(ix.tvc, 0.5 + 1.0 + 1.5);
        // var of y = {0, 2, 1.5}: mean 7/6
        let m = 3.5 / 3.0;
        let v = ((0.0 - m) * (0.0 - m) + (2.0 - m) * (2.0 - m) + (1.5 - m) * (1.5 - m)) / 3.0;
        assert!((ix.var_y - v).abs() < 1e-15);
        assert_eq!(ix.samples, 3);
    }

    #[test]
    fn phi_uses_the_aligned_generalized_output() {
        // λ = 2, Ny = 2, d = 1: φ(k) = y(k) − y_r(k−1) + 2·Δu(k−2).
        let rows = [
            row(0, 1.0, 0.0, 0.0, 1.0),
            row(1, 2.0, 0.0, 0.0, 0.0),
            row(2, 3.0, 5.0, 0.0, 0.0), // φ(2) = 5 − 2 + 2·1 = 5
            row(3, 3.0, 1.0, 0.0, 0.0), // φ(3) = 1 − 3 + 0 = −2
        ];
        let ix = IndexAccumulator::over(
            &rows,
            PhiParams {
                lambda: 2.0,
                ny: 2,
                d: 1,
            },
        );
        // variance of {5, −2} = 12.25
        assert!((ix.var_phi - 12.25).abs() < 1e-12, "{}", ix.var_phi);
    }
}
