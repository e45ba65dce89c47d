//! The design entry point (`hil design`, a scenario's `[controller]`): law, horizons, λ and
//! model coefficients from the bytes. The design returns a law or a typed error, never
//! panics, never puts NaN or ±∞ in R, S or T; a horizon, order or delay past its limit
//! (`hil_controller::limits`) is refused with `DesignError::TooLarge`; the section-4
//! analysis of an accepted law does not panic.
//!
//! Horizons within the limits are kept below [`MAX_FUZZ_NY`] so that one input costs
//! milliseconds (the limits themselves are sized for about a second in a release build,
//! `hil_controller::limits`); the inputs past the limits exercise the refusals.

use hil_common::scenario::{ControllerSpec, LawKind, ModelSpec};
use hil_controller::DesignError;
use hil_controller::analysis::analyze;
use hil_controller::limits::{MAX_DELAY, MAX_GPC_NY, MAX_MODEL_ORDER, MAX_NY};
use hil_controller::{Carma, design::design as design_law};

use crate::bytes::Bytes;

/// Largest horizon a fuzzed design within the limits uses, samples.
pub const MAX_FUZZ_NY: usize = 400;

fn poly(b: &mut Bytes, monic: bool) -> Vec<f64> {
    let len = 1 + usize::from(b.u8()) % (MAX_MODEL_ORDER + 3);
    let mut p: Vec<f64> = (0..len).map(|_| b.number()).collect();
    if monic && !b.u8().is_multiple_of(8) {
        p[0] = 1.0;
    }
    p
}

fn horizon(b: &mut Bytes, d: usize, limit: usize) -> (usize, bool) {
    match b.u8() % 8 {
        0 => (limit + 1 + usize::from(b.u16()), true),
        1 => (usize::from(b.u16()) % (MAX_FUZZ_NY + 1), false),
        _ => (d + usize::from(b.u8()) % 32, false),
    }
}

/// One design and its analysis from the bytes.
pub fn design(data: &[u8]) {
    let mut b = Bytes::new(data);
    let law = match b.u8() % 5 {
        0 => LawKind::Uhpc,
        1 => LawKind::Gpc,
        2 => LawKind::Gmv,
        3 => LawKind::Mv,
        _ => LawKind::Pid,
    };
    let d = 1 + usize::from(b.u8()) % (MAX_DELAY + 10);
    let spec = ModelSpec {
        a: poly(&mut b, true),
        b: poly(&mut b, false),
        c: poly(&mut b, true),
        d,
        incremental: !b.u8().is_multiple_of(4),
    };
    let limit = if law == LawKind::Gpc {
        MAX_GPC_NY
    } else {
        MAX_NY
    };
    let (ny, over) = horizon(&mut b, d, limit);
    let nu = match b.u8() % 4 {
        0 => None,
        _ => Some(1 + usize::from(b.u16()) % ny.clamp(1, MAX_FUZZ_NY)),
    };
    let nu = if law == LawKind::Gpc && nu.is_none() && !over {
        Some(ny.clamp(1, MAX_FUZZ_NY))
    } else {
        nu
    };
    let lambda = b.number();
    let pid = |b: &mut Bytes| b.u8().is_multiple_of(2).then(|| b.number());
    let cspec = ControllerSpec {
        nu,
        kp: pid(&mut b),
        ki: pid(&mut b),
        kd: pid(&mut b),
        tf: pid(&mut b),
        ..ControllerSpec::new(law, Some(ny), lambda)
    };
    let ts = match b.u8() % 4 {
        0 => b.number(),
        _ => 0.3,
    };

    let Ok(model) = Carma::from_spec(&spec) else {
        return;
    };
    if cspec.validate("fuzz", model.d).is_err() {
        return;
    }
    let designed = design_law(&model, &cspec, ts);
    if over && matches!(law, LawKind::Uhpc | LawKind::Gpc) && ny >= model.d {
        assert!(
            matches!(designed, Err(DesignError::TooLarge { .. })),
            "{law:?} with Ny = {ny} past its limit {limit}: {designed:?}"
        );
    }
    let Ok(rst) = designed else {
        return;
    };
    for (name, p) in [
        ("R", &rst.r),
        ("R as written", &rst.r_full),
        ("S", &rst.s),
        ("T", &rst.t),
    ] {
        assert!(
            p.coeffs().iter().all(|v| v.is_finite()),
            "{law:?} Ny = {ny} λ = {lambda} on {spec:?}: {name} = {:?}",
            p.coeffs()
        );
    }
    let _ = analyze(&model, &rst);
}
