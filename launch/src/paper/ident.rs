//! The identification of the paper's section 5, regenerated: ELS on the CSTR emulator with
//! the experiment of `scenarios/identify.toml` (what `hil identify scenarios/identify.toml`
//! runs), next to the paper's printed A, B, C and R² (pure: no file is read or written).
//!
//! The paper's own model is also scored on our validation data with the same one-step-ahead
//! predictor and R² (eq 38), so the two models are compared on the same samples.

use hil_common::Scenario;
use hil_controller::ident::els::ElsOptions;
use hil_controller::ident::validate::{predict_one_step, r_squared};
use hil_controller::ident::{Identified, Orders};

use super::printed;
use crate::ident_experiment::{IdentReport, experiments, fit};

/// The structure the paper identifies: na = 2, nb = 1, nc = 2, d = 1 (`hil identify`'s
/// defaults).
pub const ORDERS: Orders = Orders {
    na: 2,
    nb: 1,
    nc: 2,
    d: 1,
};

/// The identification and the paper's model scored on the same validation data.
#[derive(Debug, Clone)]
pub struct Identification {
    /// Our ELS fit and its validation (as `hil identify` reports it).
    pub ours: IdentReport,
    /// R² (eq 38) of the paper's printed A, B, C as a one-step-ahead predictor of our
    /// validation data.
    pub paper_model_r2: f64,
    /// Estimation and validation samples.
    pub samples: [usize; 2],
    /// Validation data: t (s), measured y, our one-step prediction, the paper's model's.
    pub validation: Vec<(f64, f64, f64, f64)>,
}

/// Run the experiment of `sc` (its `[excitation]`) on the emulator, fit ELS with `hil
/// identify`'s default options and score the paper's model on the validation run.
pub fn identification(sc: &Scenario) -> Result<Identification, String> {
    let x = sc
        .excitation
        .ok_or_else(|| format!("{}: no [excitation]", sc.name))?;
    let (est, val) = experiments(sc, x)?;
    // The same fit as `hil identify` (its defaults: forgetting 1, P(0) = 1e4, two passes).
    let ours = fit(&est, &val, ORDERS, ElsOptions::default()).map_err(|e| e.to_string())?;
    let paper = Identified {
        orders: ORDERS,
        a: printed::IDENT_A.to_vec(),
        b: printed::IDENT_B.to_vec(),
        c: printed::IDENT_C.to_vec(),
        noise_variance: 0.0,
        param_variance: Vec::new(),
    };
    let theirs = predict_one_step(&paper, &val.u, &val.y);
    let paper_model_r2 = r_squared(&val.y, &theirs, ORDERS.lag());
    let (y, pred, _) = &ours.validation;
    let validation = y
        .iter()
        .zip(pred)
        .zip(&theirs)
        .enumerate()
        .map(|(k, ((y, p), q))| (k as f64 * sc.ts, *y, *p, *q))
        .collect();
    Ok(Identification {
        samples: ours.samples,
        ours,
        paper_model_r2,
        validation,
    })
}
