//! Linearisation of the CSTR (eq 37 and its continuous-time model) and closed-form
//! eigenvalues of 2x2 matrices, for the stability of the static characteristic (Fig 2).
//!
//! With r = Da (1 - x1) e(x2), e(x2) = exp(x2/(1 + x2/φ)) and
//! e'(x2) = e(x2) / (1 + x2/φ)², the continuous Jacobian is
//!
//! ```text
//! J = [ -1 - Da e          Da (1 - x1) e'            ]
//!     [ -B Da e            -(1 + β) + B Da (1 - x1) e' ]
//! ```
//!
//! and the Jacobian of the discrete map of eq (37) is I + Ts J (all entries dimensionless
//! per unit time, Ts in the same time unit).

use hil_common::scenario::CstrParams;

use crate::cstr::{CstrState, arrhenius};

/// A 2x2 matrix, row-major: `m[row][col]`.
pub type Mat2 = [[f64; 2]; 2];

/// A possibly complex eigenvalue re + i·im.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Eigenvalue {
    /// Real part.
    pub re: f64,
    /// Imaginary part.
    pub im: f64,
}

impl Eigenvalue {
    /// |λ|.
    pub fn modulus(self) -> f64 {
        self.re.hypot(self.im)
    }
}

/// Jacobian ∂f/∂x of the continuous-time CSTR at state `x` (independent of u), 1/time.
pub fn continuous_jacobian(x: CstrState, p: &CstrParams) -> Mat2 {
    let e = arrhenius(x.x2, p.phi);
    let s = 1.0 + x.x2 / p.phi;
    let de = e / (s * s);
    let q = p.da * (1.0 - x.x1) * de;
    [
        [-1.0 - p.da * e, q],
        [-p.b * p.da * e, -(1.0 + p.beta) + p.b * q],
    ]
}

/// Jacobian ∂x(k)/∂x(k-1) of the discrete map of eq (37) with period `ts`: I + Ts J.
pub fn discrete_jacobian(x: CstrState, p: &CstrParams, ts: f64) -> Mat2 {
    let j = continuous_jacobian(x, p);
    [
        [1.0 + ts * j[0][0], ts * j[0][1]],
        [ts * j[1][0], 1.0 + ts * j[1][1]],
    ]
}

/// Both eigenvalues of a 2x2 matrix in closed form: tr/2 ± sqrt(tr²/4 - det).
///
/// Real pairs are returned largest first; complex pairs with the positive imaginary part
/// first.
pub fn eigenvalues(m: Mat2) -> [Eigenvalue; 2] {
    let half_tr = 0.5 * (m[0][0] + m[1][1]);
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let disc = half_tr * half_tr - det;
    if disc >= 0.0 {
        let r = disc.sqrt();
        [
            Eigenvalue {
                re: half_tr + r,
                im: 0.0,
            },
            Eigenvalue {
                re: half_tr - r,
                im: 0.0,
            },
        ]
    } else {
        let w = (-disc).sqrt();
        [
            Eigenvalue { re: half_tr, im: w },
            Eigenvalue {
                re: half_tr,
                im: -w,
            },
        ]
    }
}

/// Spectral radius max |λ| of a 2x2 matrix.
pub fn spectral_radius(m: Mat2) -> f64 {
    let [a, b] = eigenvalues(m);
    a.modulus().max(b.modulus())
}

/// Largest real part of the eigenvalues of a 2x2 matrix.
pub fn spectral_abscissa(m: Mat2) -> f64 {
    let [a, b] = eigenvalues(m);
    a.re.max(b.re)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cstr::derivative;

    #[test]
    fn closed_form_eigenvalues() {
        let [a, b] = eigenvalues([[2.0, 0.0], [0.0, -3.0]]);
        assert_eq!((a.re, a.im, b.re, b.im), (2.0, 0.0, -3.0, 0.0));
        // Rotation by 90° scaled by 2: ±2i.
        let [a, b] = eigenvalues([[0.0, -2.0], [2.0, 0.0]]);
        assert_eq!((a.re, a.im, b.re, b.im), (0.0, 2.0, 0.0, -2.0));
        assert_eq!(spectral_radius([[0.0, -2.0], [2.0, 0.0]]), 2.0);
        // [[1, 2], [3, 4]]: (5 ± sqrt(33)) / 2.
        let [a, b] = eigenvalues([[1.0, 2.0], [3.0, 4.0]]);
        assert!((a.re - (5.0 + 33f64.sqrt()) / 2.0).abs() < 1e-14);
        assert!((b.re - (5.0 - 33f64.sqrt()) / 2.0).abs() < 1e-14);
        assert_eq!(spectral_abscissa([[1.0, 2.0], [3.0, 4.0]]), a.re);
    }

    #[test]
    fn analytic_jacobian_matches_finite_differences() {
        let p = CstrParams::default();
        let x = CstrState { x1: 0.4, x2: 2.5 };
        let j = continuous_jacobian(x, &p);
        let h = 1e-6;
        for (col, (d1, d2)) in [(h, 0.0), (0.0, h)].into_iter().enumerate() {
            let xp = CstrState {
                x1: x.x1 + d1,
                x2: x.x2 + d2,
            };
            let xm = CstrState {
                x1: x.x1 - d1,
                x2: x.x2 - d2,
            };
            let (fp1, fp2) = derivative(xp, 0.3, &p);
            let (fm1, fm2) = derivative(xm, 0.3, &p);
            assert!((j[0][col] - (fp1 - fm1) / (2.0 * h)).abs() < 1e-7);
            assert!((j[1][col] - (fp2 - fm2) / (2.0 * h)).abs() < 1e-7);
        }
        let d = discrete_jacobian(x, &p, 0.3);
        assert!((d[0][0] - (1.0 + 0.3 * j[0][0])).abs() < 1e-15);
        assert!((d[1][0] - 0.3 * j[1][0]).abs() < 1e-15);
    }
}
