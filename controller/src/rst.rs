//! A control law in canonical RST form (paper eqs 22-23 and Fig 1):
//!
//! incremental: R(q^-1) Δu(k) = T y_r − S(q^-1) y(k)   (eq 23)
//! positional:  R(q^-1) u(k)  = T y_r − S(q^-1) y(k)   (eq 22)
//!
//! The reference side takes two forms: a filter T(q^-1) applied to y_r(k + lead)
//! (UHPC/GMV/MV read y_r(k+d), PID reads y_r(k)), or GPC's preview gains on
//! y_r(k+1) … y_r(k+Ny).

use crate::poly::Poly;
use hil_common::scenario::LawKind;

/// How the reference enters the law.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReferenceForm {
    /// Σ_i t_i · y_r(k + lead − i), i = 0 .. len(T) − 1.
    Filter {
        /// Preview of the reference in samples (d for UHPC/GMV/MV, 0 for PID).
        lead: usize,
    },
    /// Σ_{j=1}^{Ny} t_{j−1} · y_r(k + j) (GPC's free-response gains).
    Preview,
}

/// Relative tolerance below which a trailing coefficient of UHPC's R counts as an
/// analytically-zero term carrying only round-off (see [`RstLaw::r`]); beyond
/// `design::uhpc::r_len` coefficients the tail is dropped by structure whatever its size.
pub const TRIM_REL_TOL: f64 = 1e-9;

/// PID gains (continuous-time parametrization, discretized in `design::pid`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PidGains {
    /// Proportional gain, dimensionless.
    pub kp: f64,
    /// Integral gain, 1/s.
    pub ki: f64,
    /// Derivative gain, s.
    pub kd: f64,
    /// Derivative filter time constant, s (None: unfiltered).
    pub tf: Option<f64>,
}

/// A designed law.
#[derive(Debug, Clone, PartialEq)]
pub struct RstLaw {
    /// Which law.
    pub law: LawKind,
    /// Output horizon Ny, samples (d for GMV/MV/PID).
    pub ny: usize,
    /// Control horizon Nu (GPC; equals Ny otherwise).
    pub nu: usize,
    /// Control weighting λ, dimensionless.
    pub lambda: f64,
    /// Model delay d, samples.
    pub d: usize,
    /// Δu form (eq 23) or u form (eq 22).
    pub incremental: bool,
    /// R as applied: R as written with its analytically-zero tail trimmed (UHPC: cut to
    /// `design::uhpc::r_len` coefficients, then `|r_i| <= TRIM_REL_TOL · max|r|`).
    pub r: Poly,
    /// R as written, e.g. HE + λC − q^-d FJ for UHPC with all its Ny + n − 1 coefficients.
    pub r_full: Poly,
    /// S(q^-1).
    pub s: Poly,
    /// T: filter coefficients or preview gains, see [`ReferenceForm`].
    pub t: Poly,
    /// How `t` is applied.
    pub reference: ReferenceForm,
    /// PID gains behind the polynomials (PID only).
    pub pid: Option<PidGains>,
}

impl RstLaw {
    /// The controller denominator acting on u: Δ·R (incremental) or R.
    pub fn r_on_u(&self, r: &Poly) -> Poly {
        if self.incremental {
            &Poly::delta() * r
        } else {
            r.clone()
        }
    }

    /// The paper's parameter count (Table 4): coefficients of R·Δ + of S + of T as written.
    pub fn parameters(&self) -> usize {
        self.r_on_u(&self.r_full).len() + self.s.len() + self.t.len()
    }

    /// The same count with R's analytically-zero tail trimmed: the coefficients the runtime
    /// iteration really uses.
    pub fn parameters_effective(&self) -> usize {
        self.r_on_u(&self.r).len() + self.s.normalized().len() + self.t.normalized().len()
    }

    /// Reference taps as (offset from k, coefficient): the law uses Σ c · y_r(k + offset).
    pub fn reference_taps(&self) -> Vec<(i64, f64)> {
        match self.reference {
            ReferenceForm::Filter { lead } => self
                .t
                .coeffs()
                .iter()
                .enumerate()
                .map(|(i, &c)| (lead as i64 - i as i64, c))
                .collect(),
            ReferenceForm::Preview => self
                .t
                .coeffs()
                .iter()
                .enumerate()
                .map(|(j, &c)| (j as i64 + 1, c))
                .collect(),
        }
    }

    /// The reference side as a polynomial in q^-1 times q^lead: returns (coefficients on
    /// y_r(k + lead − i), lead). GPC's preview is mapped to lead = Ny, reversed.
    pub fn reference_filter(&self) -> (Poly, i64) {
        match self.reference {
            ReferenceForm::Filter { lead } => (self.t.clone(), lead as i64),
            ReferenceForm::Preview => {
                let mut c: Vec<f64> = self.t.coeffs().to_vec();
                c.reverse();
                (Poly::new(c), self.t.len() as i64)
            }
        }
    }
}
