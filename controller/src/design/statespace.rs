//! Observable canonical state-space form of the CARMA/CARIMA model, paper eqs (15)-(16):
//!
//! x(k) = 𝐀 x(k−1) + 𝐁 u(k−d) + 𝚪 ξ(k−1),   y(k) = 𝐂 x(k) + ξ(k).
//!
//! With the design polynomial A (ΔA for CARIMA) = 1 + a1 q^-1 + ... and n = max(deg A,
//! deg B + 1, deg C): 𝐀 has −a_i in its first column and ones on the superdiagonal,
//! 𝐁 = [b0 … b_{n−1}]ᵀ, 𝐂 = [1 0 … 0] and 𝚪_i = c_i − a_i. This reproduces the paper's
//! nominal and augmented matrices of section 5.

use crate::poly::Poly;
use nalgebra::{DMatrix, DVector};

/// 𝐀, 𝐁, 𝐂, 𝚪 of eqs (15)-(16).
#[derive(Debug, Clone, PartialEq)]
pub struct StateSpace {
    /// n×n state matrix.
    pub a: DMatrix<f64>,
    /// n×1 input vector.
    pub b: DVector<f64>,
    /// 1×n output row.
    pub c: DMatrix<f64>,
    /// n×1 noise (Kalman gain) vector.
    pub gamma: DVector<f64>,
}

impl StateSpace {
    /// Build from the design polynomials A (monic), B, C (monic).
    pub fn observable_canonical(a: &Poly, b: &Poly, c: &Poly) -> Self {
        let a = a.normalized();
        let b = b.normalized();
        let c = c.normalized();
        let n = a.degree().max(b.len()).max(c.degree()).max(1);
        let mut am = DMatrix::zeros(n, n);
        for i in 0..n {
            am[(i, 0)] = -a.coeff(i + 1);
            if i + 1 < n {
                am[(i, i + 1)] = 1.0;
            }
        }
        let bv = DVector::from_fn(n, |i, _| b.coeff(i));
        let mut cm = DMatrix::zeros(1, n);
        cm[(0, 0)] = 1.0;
        let gamma = DVector::from_fn(n, |i, _| c.coeff(i + 1) - a.coeff(i + 1));
        Self {
            a: am,
            b: bv,
            c: cm,
            gamma,
        }
    }

    /// State dimension n.
    pub fn order(&self) -> usize {
        self.b.len()
    }
}
