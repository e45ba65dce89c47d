//! The noise and command Diophantine equations solved directly by polynomial division,
//! paper eqs (6) and (8):
//!
//! C = A E + q^-Ny F  (6),     B = A J + q^-(Ny−d) H  (8).
//!
//! This is the classical route UHPC avoids; it is kept as an independent check of the
//! state-space design (`uhpc::predictor_state_space`) and for the design-cost benchmark.
//! E and J are the first Ny and Ny − d terms of the series C/A and B/A; F and H are the
//! remainders `(C − A E) / q^-Ny` and `(B − A J) / q^-(Ny−d)`, formed explicitly.

use super::uhpc::{Predictor, check_horizon};
use crate::DesignError;
use crate::model::Carma;
use crate::poly::Poly;

/// Solve eqs (6) and (8) for horizon `ny >= d` on the model's design A (ΔA for CARIMA).
pub fn predictor_diophantine(model: &Carma, ny: usize) -> Result<Predictor, DesignError> {
    check_horizon(model, ny)?;
    let a = model.design_a();
    let n = a.degree().max(model.b.len()).max(model.c.degree()).max(1);
    let e = Poly::new(model.c.series_div(&a, ny));
    let f = remainder(&(&model.c - &(&a * &e)), ny, n);
    let j = Poly::new(model.b.series_div(&a, ny - model.d));
    let h = remainder(&(&model.b - &(&a * &j)), ny - model.d, n);
    Ok(Predictor { e, f, h, j })
}

/// `(p / q^-shift)` keeping `n` coefficients; the first `shift` coefficients of `p` are
/// analytically zero and dropped.
fn remainder(p: &Poly, shift: usize, n: usize) -> Poly {
    Poly::new((0..n).map(|i| p.coeff(shift + i)).collect::<Vec<_>>())
}

/// Largest residual of eqs (6) and (8) relative to the largest coefficient involved:
/// max(|C − A E − q^-Ny F|) / max(|A|·|E|, |C|), and the same for (8). Used by the tests
/// and the design-cost benchmark.
pub fn residuals(model: &Carma, ny: usize, p: &Predictor) -> (f64, f64) {
    let a = model.design_a();
    let rel = |lhs: &Poly, rhs: &Poly, scale: f64| {
        let diff = lhs - rhs;
        let m = diff.coeffs().iter().fold(0.0f64, |m, v| m.max(v.abs()));
        m / scale.max(f64::MIN_POSITIVE)
    };
    let maxabs = |p: &Poly| p.coeffs().iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let rhs6 = &(&a * &p.e) + &p.f.shifted(ny);
    let s6 = maxabs(&a) * maxabs(&p.e).max(maxabs(&p.f)).max(maxabs(&model.c));
    let rhs8 = &(&a * &p.j) + &p.h.shifted(ny - model.d);
    let s8 = maxabs(&a) * maxabs(&p.j).max(maxabs(&p.h)).max(maxabs(&model.b));
    (rel(&model.c, &rhs6, s6), rel(&model.b, &rhs8, s8))
}
