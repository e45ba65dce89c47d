//! Discrete incremental PID in RST form.
//!
//! Velocity form with backward differences and an optional first-order derivative filter
//! (time constant Tf, s), all terms acting on the error e = y_r − y:
//!
//! (1 − a q^-1) Δu(k) = [Kp Δ (1 − a q^-1) + Ki Ts (1 − a q^-1) + Kd/(Tf + Ts) Δ²] e(k),
//! a = Tf / (Tf + Ts).
//!
//! Without the filter (a = 0) this is R = 1, S = T = s0 + s1 q^-1 + s2 q^-2 with
//! s0 = Kp + Ki Ts + Kd/Ts, s1 = −Kp − 2 Kd/Ts, s2 = Kd/Ts: the 2 + 3 + 3 = 8 coefficients
//! of the paper's Table 4.
//!
//! Default gains. The paper gives none. When no gains are given we derive them from the
//! GMV design (the GMV-PID of Coelho, Araújo and Silveira 2014, the paper's ref [13]): for a
//! second-order model GMV's S = F has exactly three coefficients, and replacing GMV's R by
//! its static gain R(1) turns Δu = (C y_r − F y)/R into the PID S = T = F / R(1), offset-free
//! since C(1) = F(1). The GMV is taken at the paper's GMV weighting λ = 15 (Fig 9) unless the
//! scenario gives λ > 0.

use crate::DesignError;
use crate::design::uhpc::{predictor_state_space, r_polynomial};
use crate::model::Carma;
use crate::poly::Poly;
use crate::rst::{PidGains, ReferenceForm, RstLaw};
use hil_common::scenario::LawKind;

/// The paper's GMV weighting (Fig 9), used for the GMV-derived default PID.
pub const DEFAULT_PID_GMV_LAMBDA: f64 = 15.0;

/// RST polynomials of a PID with sampling period `ts` (s).
pub fn design_pid(g: PidGains, ts: f64, d: usize) -> Result<RstLaw, DesignError> {
    for (name, v) in [
        ("controller.kp", g.kp),
        ("controller.ki", g.ki),
        ("controller.kd", g.kd),
    ] {
        if !v.is_finite() {
            return Err(DesignError::field(name, v, "must be finite"));
        }
    }
    let tf = g.tf.unwrap_or(0.0);
    if !(tf.is_finite() && tf >= 0.0) {
        return Err(DesignError::field(
            "controller.tf",
            tf,
            "must be >= 0 seconds",
        ));
    }
    let a = tf / (tf + ts);
    let filt = Poly::new([1.0, -a]);
    let delta = Poly::delta();
    let p = (&delta * &filt).scaled(g.kp);
    let i = filt.scaled(g.ki * ts);
    let dd = (&delta * &delta).scaled(g.kd / (tf + ts));
    let s = &(&p + &i) + &dd;
    let r = if g.tf.is_some() { filt } else { Poly::one() };
    Ok(RstLaw {
        law: LawKind::Pid,
        ny: d,
        nu: d,
        lambda: 0.0,
        d,
        incremental: true,
        r: r.clone(),
        r_full: r,
        t: s.clone(),
        s,
        reference: ReferenceForm::Filter { lead: 0 },
        pid: Some(g),
    })
}

/// Gains of the GMV-derived PID (module doc) for weighting `lambda`.
pub fn gmv_derived_gains(model: &Carma, lambda: f64, ts: f64) -> Result<PidGains, DesignError> {
    let p = predictor_state_space(model, model.d)?;
    let r = r_polynomial(&p, &model.c, lambda, model.d);
    let f = p.f.normalized();
    if f.len() > 3 || !model.incremental {
        return Err(DesignError::field(
            "controller.kp",
            "none",
            format!(
                "the GMV-derived default PID needs an incremental second-order model (S = F with 3 coefficients, here {}); give kp, ki and kd",
                f.len()
            ),
        ));
    }
    let r1 = r.at_one();
    let s: Vec<f64> = (0..3).map(|i| f.coeff(i) / r1).collect();
    if !(r1.is_finite() && s.iter().all(|v| v.is_finite())) {
        return Err(DesignError::field(
            "controller.kp",
            "none",
            format!(
                "the GMV-derived default PID divides S by R(1) = {r1:e} of the GMV law at λ = {lambda}, which gives no finite gains on this model; give kp, ki and kd"
            ),
        ));
    }
    Ok(PidGains {
        kp: -s[1] - 2.0 * s[2],
        ki: (s[0] + s[1] + s[2]) / ts,
        kd: s[2] * ts,
        tf: None,
    })
}
