//! Control design: from a CARMA/CARIMA model and a tuning to an [`RstLaw`].
//!
//! - [`uhpc`]: UHPC through state space (eqs 15-21); GMV (Ny = d) and MV (Ny = d, λ = 0)
//!   are its special cases;
//! - [`diophantine`]: the same polynomials from eqs (6) and (8) by division (cross-check);
//! - [`gpc`]: GPC (C = 1) for comparison;
//! - [`pid`]: incremental PID.

pub mod diophantine;
pub mod gpc;
pub mod pid;
pub mod statespace;
pub mod uhpc;

use crate::DesignError;
use crate::model::Carma;
use crate::rst::{PidGains, ReferenceForm, RstLaw, TRIM_REL_TOL};
use hil_common::scenario::{ControllerSpec, LawKind};

/// UHPC (eqs 12/14) for horizon `ny >= d` and weighting `lambda >= 0`, designed through the
/// state space (eqs 15-21); `law` labels the result (Uhpc, Gmv or Mv).
pub fn design_uhpc(
    model: &Carma,
    ny: usize,
    lambda: f64,
    law: LawKind,
) -> Result<RstLaw, DesignError> {
    check_lambda(lambda)?;
    let p = uhpc::predictor_state_space(model, ny)?;
    let r_full = uhpc::r_polynomial(&p, &model.c, lambda, model.d);
    let r = uhpc::r_applied(&r_full, model, TRIM_REL_TOL);
    if r.coeff(0).abs() < 1e-300 {
        return Err(DesignError::field(
            "controller.lambda",
            lambda,
            "the law has r0 = h0 + λ = 0 and cannot be solved for Δu(k); use λ > 0",
        ));
    }
    Ok(RstLaw {
        law,
        ny,
        nu: ny,
        lambda,
        d: model.d,
        incremental: model.incremental,
        r,
        r_full,
        s: p.f,
        t: model.c.clone(),
        reference: ReferenceForm::Filter { lead: model.d },
        pid: None,
    })
}

fn check_lambda(lambda: f64) -> Result<(), DesignError> {
    if !(lambda.is_finite() && lambda >= 0.0) {
        return Err(DesignError::field(
            "controller.lambda",
            lambda,
            "must be a finite number >= 0",
        ));
    }
    Ok(())
}

/// Design the law a scenario's controller table asks for; `ts` is the period (s, for PID).
///
/// A law that cannot be applied in double precision is refused ([`check_numbers`]): R, S
/// and T are never NaN or infinite, and r0, which Δu(k) is divided by, is not lost in the
/// round-off of the other coefficients.
pub fn design(model: &Carma, spec: &ControllerSpec, ts: f64) -> Result<RstLaw, DesignError> {
    let law = design_law(model, spec, ts)?;
    check_numbers(&law)?;
    Ok(law)
}

/// Largest |coefficient of R, S or T| / |r0| of a law that is designed (see
/// [`check_numbers`]); `hil_controller::diagnose` warns from 10^-2 of it.
pub const MAX_R0_RATIO: f64 = 1e12;

/// Refuse a law with a coefficient of R (as written or applied), S or T that is not finite
/// (a model or a λ so large that the design overflows), or whose r0 is below
/// 1/[`MAX_R0_RATIO`] of its largest coefficient: the law computes Δu(k) as a sum of terms
/// up to that many times larger than r0·Δu(k), so its round-off, not the model, decides
/// Δu(k), and the closed loop's roots computed from it are not those of the loop it runs.
pub fn check_numbers(law: &RstLaw) -> Result<(), DesignError> {
    let tuning = || format!("{} Ny = {} λ = {}", law.law.as_str(), law.ny, law.lambda);
    for (name, p) in [
        ("R", &law.r),
        ("R as written", &law.r_full),
        ("S", &law.s),
        ("T", &law.t),
    ] {
        if let Some((i, v)) = p.coeffs().iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(DesignError::field(
                "controller",
                tuning(),
                format!(
                    "the design overflows double precision ({name} has coefficient {i} = {v}): the model's coefficients or λ are too large; scale the model (y and u in other units) or lower λ"
                ),
            ));
        }
    }
    let r0 = law.r.coeff(0).abs();
    let biggest = [&law.r, &law.s, &law.t]
        .iter()
        .flat_map(|p| p.coeffs().iter())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    if biggest > MAX_R0_RATIO * r0 {
        return Err(DesignError::field(
            "controller",
            tuning(),
            format!(
                "the law's r0 = {:e} is {:.1e} times smaller than its largest coefficient ({biggest:e}), beyond {MAX_R0_RATIO:e} (MAX_R0_RATIO): Δu(k) = (T y_r − S y − …)/r0 would be round-off; use λ > 0 (or a larger one), or a shorter horizon",
                law.r.coeff(0),
                biggest / r0
            ),
        ));
    }
    Ok(())
}

fn design_law(model: &Carma, spec: &ControllerSpec, ts: f64) -> Result<RstLaw, DesignError> {
    let need_ny = |name: &str| {
        spec.ny.ok_or_else(|| {
            DesignError::field(
                "controller.ny",
                "missing",
                format!("{name} needs a horizon Ny >= d = {}", model.d),
            )
        })
    };
    match spec.law {
        LawKind::Uhpc => design_uhpc(model, need_ny("uhpc")?, spec.lambda, LawKind::Uhpc),
        LawKind::Gmv | LawKind::Mv => {
            if let Some(ny) = spec.ny
                && ny != model.d
            {
                return Err(DesignError::field(
                    "controller.ny",
                    ny,
                    format!(
                        "{} fixes Ny = d = {}; use uhpc for longer horizons",
                        spec.law.as_str(),
                        model.d
                    ),
                ));
            }
            if spec.law == LawKind::Mv && spec.lambda != 0.0 {
                return Err(DesignError::field(
                    "controller.lambda",
                    spec.lambda,
                    "mv fixes λ = 0; use gmv for λ > 0",
                ));
            }
            design_uhpc(model, model.d, spec.lambda, spec.law)
        }
        LawKind::Gpc => {
            check_lambda(spec.lambda)?;
            let ny = need_ny("gpc")?;
            if spec.nu.is_none() && ny >= model.d {
                crate::limits::check_gpc_horizons(ny, ny, true)?;
            }
            gpc::design_gpc(model, ny, spec.nu.unwrap_or(ny), spec.lambda)
        }
        LawKind::Pid => {
            // A gain that is not given keeps the GMV-derived default's value (so `kp = 0.1`
            // alone changes Kp only); with all three given the default is not computed.
            let gains = match (spec.kp, spec.ki, spec.kd) {
                (Some(kp), Some(ki), Some(kd)) => PidGains {
                    kp,
                    ki,
                    kd,
                    tf: spec.tf,
                },
                (kp, ki, kd) => {
                    let lambda = if spec.lambda > 0.0 {
                        spec.lambda
                    } else {
                        pid::DEFAULT_PID_GMV_LAMBDA
                    };
                    let g = pid::gmv_derived_gains(model, lambda, ts)?;
                    PidGains {
                        kp: kp.unwrap_or(g.kp),
                        ki: ki.unwrap_or(g.ki),
                        kd: kd.unwrap_or(g.kd),
                        tf: spec.tf,
                    }
                }
            };
            pid::design_pid(gains, ts, model.d)
        }
    }
}
