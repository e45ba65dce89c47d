//! Upper bounds on the sizes a user controls in the design path (horizons, model orders,
//! delays, identification orders), so that every design and its analysis finishes in about
//! a second and a few hundred MiB at most, and an out-of-range size is refused with an error
//! naming the field, the value and the limit instead of aborting on an allocation or
//! running for minutes.
//!
//! What each size costs (n: state dimension, max(deg ΔA, len B, deg C) <= order + 1):
//!
//! - UHPC/GMV/MV (`design::uhpc`): Ny matrix-vector products of size n, O(Ny·n²) time and a
//!   few vectors of Ny coefficients (E, J, R as written); the analysis works on R with its
//!   analytically-zero tail trimmed, whose length does not depend on Ny.
//! - GPC (`design::gpc`): the Ny×Nu step-response matrix G and its transpose, GᵀG (Nu×Nu,
//!   O(Ny·Nu²) time) and its Cholesky factor (O(Nu³)); the analysis evaluates the Ny preview
//!   gains T on the 8,193 frequencies of its grid, O(Ny) per frequency.
//! - The model: the roots of C and of the closed-loop characteristic polynomial (degree
//!   about order + delay) are eigenvalues of companion matrices, O(degree³).
//! - Identification (`ident`): θ has na + nb + 1 + nc parameters; ELS updates their
//!   covariance matrix at every sample, O(params²) per sample.
//!
//! The times below are wall clock of the release `hil design` (design and analysis) on the
//! 2-core development machine while a release build ran beside it, the memory its peak
//! resident set; "order-20 models" are A of order 20, B of 21 coefficients, d = 1 or 100.
//!
//! The constants of the scenario's sizes are defined in `hil_common::scenario::limits`, so
//! that every process refuses a scenario past them when it reads it (the monitor sizes its
//! index window from Ny and d without designing); they are re-exported here.

use crate::DesignError;
use crate::model::Carma;

pub use hil_common::scenario::limits::{
    MAX_DELAY, MAX_GPC_NY, MAX_GPC_NY_NU, MAX_MODEL_ORDER, MAX_NY,
};

/// Largest identification order of each polynomial (`--na`, `--nb`, `--nc`).
pub const MAX_IDENT_ORDER: usize = MAX_MODEL_ORDER;

/// `field (flag) = value: at most limit`.
fn too_large(
    field: &str,
    flag: Option<&'static str>,
    value: impl ToString,
    limit: impl ToString,
    reason: impl Into<String>,
) -> DesignError {
    DesignError::TooLarge {
        field: field.into(),
        flag,
        value: value.to_string(),
        limit: limit.to_string(),
        reason: reason.into(),
    }
}

/// UHPC/GMV/MV horizon: Ny <= [`MAX_NY`].
pub fn check_uhpc_horizon(ny: usize) -> Result<(), DesignError> {
    if ny > MAX_NY {
        return Err(too_large(
            "controller.ny",
            Some("--ny"),
            ny,
            MAX_NY,
            "MAX_NY: the design takes O(Ny) time and memory; R's tail beyond the model's orders is zero for every Ny, so the law hardly changes at such horizons",
        ));
    }
    Ok(())
}

/// GPC horizons: Ny <= [`MAX_GPC_NY`] and Ny·Nu <= [`MAX_GPC_NY_NU`]; `nu_defaulted` tells
/// that Nu was not given and took the value of Ny.
pub fn check_gpc_horizons(ny: usize, nu: usize, nu_defaulted: bool) -> Result<(), DesignError> {
    if ny > MAX_GPC_NY {
        return Err(too_large(
            "controller.ny",
            Some("--ny"),
            ny,
            MAX_GPC_NY,
            "MAX_GPC_NY: GPC's preview gains have Ny coefficients, evaluated at every frequency of the analysis",
        ));
    }
    let max_nu = MAX_GPC_NY_NU / ny.max(1);
    if nu > max_nu {
        let why = format!(
            "MAX_GPC_NY_NU: GPC's matrix G is Ny×Nu and Ny·Nu must be <= {MAX_GPC_NY_NU}, so Nu <= {max_nu} for Ny = {ny}{}",
            if nu_defaulted {
                "; Nu defaults to Ny: give a smaller Nu"
            } else {
                ""
            }
        );
        return Err(too_large("controller.nu", Some("--nu"), nu, max_nu, why));
    }
    Ok(())
}

/// Orders of A, B, C at most [`MAX_MODEL_ORDER`], the delay at most [`MAX_DELAY`].
pub fn check_model(a_len: usize, b_len: usize, c_len: usize, d: usize) -> Result<(), DesignError> {
    for (field, len) in [("model.a", a_len), ("model.b", b_len), ("model.c", c_len)] {
        let order = len.saturating_sub(1);
        if order > MAX_MODEL_ORDER {
            return Err(too_large(
                field,
                None,
                format!("order {order} ({len} coefficients)"),
                format!("order {MAX_MODEL_ORDER}"),
                "MAX_MODEL_ORDER: the design is O(Ny·order²) and the analysis finds the roots of polynomials of about that degree",
            ));
        }
    }
    if d > MAX_DELAY {
        return Err(too_large(
            "model.d",
            None,
            d,
            MAX_DELAY,
            "MAX_DELAY: GMV's horizon is the delay and the closed loop's degree grows with it",
        ));
    }
    Ok(())
}

/// [`check_model`] on a built model (its fields are public, so a model need not come
/// through `Carma::from_spec`).
pub fn check_carma(model: &Carma) -> Result<(), DesignError> {
    check_model(model.a.len(), model.b.len(), model.c.len(), model.d)
}
