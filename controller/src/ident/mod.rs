//! System identification: from recorded input/output data to a CARMA model
//! A y = q^-d B u + C ξ (paper eq 1) that `design` accepts (the paper's section 5 identified
//! its model with extended recursive least squares on 1400 samples, validated on another
//! 1400 with R² = 0.9886, eq 38).
//!
//! - [`els`]: extended recursive least squares (A, B and C), forgetting factor, initial
//!   covariance;
//! - [`arx`]: batch least squares of the ARX model (C = 1), the baseline;
//! - [`validate`]: R² of eq (38) for one-step-ahead prediction and free-run simulation;
//! - [`prbs`]: the excitation signal.

pub mod arx;
pub mod els;
pub mod prbs;
pub mod validate;

use thiserror::Error;

/// Model structure: orders and delay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Orders {
    /// Order of A (number of a_i after the leading 1).
    pub na: usize,
    /// Order of B (b_0 … b_nb: nb + 1 coefficients).
    pub nb: usize,
    /// Order of C (number of c_i after the leading 1; 0 for ARX).
    pub nc: usize,
    /// Delay d >= 1, samples.
    pub d: usize,
}

impl Orders {
    /// Number of parameters θ = [a_1 … a_na, b_0 … b_nb, c_1 … c_nc] (saturating: orders
    /// beyond [`check_orders`]' limits do not overflow before they are refused).
    pub fn n_params(&self) -> usize {
        self.na
            .saturating_add(self.nb)
            .saturating_add(1)
            .saturating_add(self.nc)
    }
    /// Samples of history a regressor needs (saturating, as [`Self::n_params`]).
    pub fn lag(&self) -> usize {
        self.na.max(self.d.saturating_add(self.nb)).max(self.nc)
    }
}

/// Data that cannot be identified from.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IdentError {
    /// Input and output lengths differ.
    #[error("u has {u} samples but y has {y}")]
    LengthMismatch {
        /// Samples of u.
        u: usize,
        /// Samples of y.
        y: usize,
    },
    /// Too few samples for the number of parameters.
    #[error("{n} samples are too few to identify {params} parameters (need at least {need})")]
    TooShort {
        /// Samples given.
        n: usize,
        /// Parameters.
        params: usize,
        /// Samples needed.
        need: usize,
    },
    /// A sample is NaN or infinite.
    #[error("{signal}[{k}] = {value} is not a finite number")]
    NotFinite {
        /// `u` or `y`.
        signal: &'static str,
        /// Sample index.
        k: usize,
        /// The value.
        value: f64,
    },
    /// The input does not excite the plant (constant or nearly so).
    #[error("the input is constant (variance {variance:e}): it does not excite the plant")]
    ConstantInput {
        /// Variance of u.
        variance: f64,
    },
    /// An order or the delay is larger than the identification accepts
    /// ([`crate::limits::MAX_IDENT_ORDER`], [`crate::limits::MAX_DELAY`]).
    #[error("field `{field}` ({flag}) = {value}: at most {limit} ({reason})")]
    TooLarge {
        /// Option name (`na`, `nb`, `nc`, `d`).
        field: &'static str,
        /// The command-line flag of `hil identify` that sets it.
        flag: &'static str,
        /// Its value.
        value: usize,
        /// The largest accepted value.
        limit: usize,
        /// Which limit and why.
        reason: &'static str,
    },
    /// The orders or options are out of range.
    #[error("field `{field}` = {value}: {reason}")]
    Invalid {
        /// Option name.
        field: &'static str,
        /// Its value.
        value: String,
        /// What is wrong.
        reason: &'static str,
    },
}

/// Orders at most [`crate::limits::MAX_IDENT_ORDER`] and the delay at most
/// [`crate::limits::MAX_DELAY`], checked before anything is sized from them.
pub fn check_orders(orders: Orders) -> Result<(), IdentError> {
    use crate::limits::{MAX_DELAY, MAX_IDENT_ORDER};
    const ORDER: &str = "MAX_IDENT_ORDER: ELS updates a covariance matrix of (na + nb + 1 + nc)² entries at every sample, and the design accepts models up to this order";
    for (field, flag, value, limit, reason) in [
        ("na", "--na", orders.na, MAX_IDENT_ORDER, ORDER),
        ("nb", "--nb", orders.nb, MAX_IDENT_ORDER, ORDER),
        ("nc", "--nc", orders.nc, MAX_IDENT_ORDER, ORDER),
        (
            "d",
            "--d",
            orders.d,
            MAX_DELAY,
            "MAX_DELAY: the design accepts delays up to this many samples",
        ),
    ] {
        if value > limit {
            return Err(IdentError::TooLarge {
                field,
                flag,
                value,
                limit,
                reason,
            });
        }
    }
    Ok(())
}

/// Check data before any fit: orders within their limits ([`check_orders`]), equal
/// lengths, finite, enough samples, a varying input.
pub fn check_data(u: &[f64], y: &[f64], orders: Orders) -> Result<(), IdentError> {
    check_orders(orders)?;
    if u.len() != y.len() {
        return Err(IdentError::LengthMismatch {
            u: u.len(),
            y: y.len(),
        });
    }
    if orders.d == 0 {
        return Err(IdentError::Invalid {
            field: "d",
            value: "0".into(),
            reason: "the delay must be >= 1",
        });
    }
    for (signal, s) in [("u", u), ("y", y)] {
        if let Some((k, &v)) = s.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(IdentError::NotFinite {
                signal,
                k,
                value: v,
            });
        }
    }
    let need = orders.lag() + 10 * orders.n_params();
    if u.len() < need {
        return Err(IdentError::TooShort {
            n: u.len(),
            params: orders.n_params(),
            need,
        });
    }
    let mean = u.iter().sum::<f64>() / u.len() as f64;
    let var = u.iter().map(|v| (v - mean) * (v - mean)).sum::<f64>() / u.len() as f64;
    let scale = u.iter().fold(0.0f64, |m, v| m.max(v.abs())).max(1.0);
    if var <= 1e-12 * scale * scale {
        return Err(IdentError::ConstantInput { variance: var });
    }
    Ok(())
}

/// An identified model with what the report shows.
#[derive(Debug, Clone, PartialEq)]
pub struct Identified {
    /// Structure.
    pub orders: Orders,
    /// A(q^-1), monic, q^0 first.
    pub a: Vec<f64>,
    /// B(q^-1), q^0 first.
    pub b: Vec<f64>,
    /// C(q^-1), monic (just [1] for ARX).
    pub c: Vec<f64>,
    /// Variance of the residuals (estimate of σ² of ξ).
    pub noise_variance: f64,
    /// Diagonal of the parameter covariance σ̂²·P, for standard errors.
    pub param_variance: Vec<f64>,
}

impl Identified {
    /// θ split into (A, B, C) polynomials.
    pub(crate) fn from_theta(
        orders: Orders,
        theta: &[f64],
        noise_variance: f64,
        param_variance: Vec<f64>,
    ) -> Self {
        let mut a = vec![1.0];
        a.extend_from_slice(&theta[..orders.na]);
        let b = theta[orders.na..orders.na + orders.nb + 1].to_vec();
        let mut c = vec![1.0];
        c.extend_from_slice(&theta[orders.na + orders.nb + 1..]);
        Self {
            orders,
            a,
            b,
            c,
            noise_variance,
            param_variance,
        }
    }
}
