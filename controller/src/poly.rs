//! Polynomials in the backward shift operator q^-1.
//!
//! `P(q^-1) = p[0] + p[1] q^-1 + ... + p[n] q^-n`, coefficients q^0 first, as in the paper's
//! eq (1). Evaluation on the unit circle uses q^-1 = e^{-jω}; roots are returned in the
//! z-plane, i.e. the roots of `p[0] z^n + p[1] z^(n-1) + ... + p[n]`, so that `|root| < 1`
//! means stable.

use nalgebra::{Complex, DMatrix, Schur};
use std::fmt;
use std::ops::{Add, Mul, Neg, Sub};

/// QR iterations allowed per root in [`Poly::roots`] (LAPACK's `dhseqr` allows 30).
pub const ROOTS_MAX_ITER_PER_DEGREE: usize = 30;

/// A real polynomial in q^-1.
#[derive(Clone, PartialEq, Default)]
pub struct Poly {
    c: Vec<f64>,
}

impl fmt::Debug for Poly {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "Poly{:?}", self.c)
    }
}

impl Poly {
    /// From coefficients, q^0 first. An empty slice is the zero polynomial.
    pub fn new(coeffs: impl Into<Vec<f64>>) -> Self {
        Self { c: coeffs.into() }
    }

    /// The constant 1.
    pub fn one() -> Self {
        Self::new(vec![1.0])
    }

    /// The zero polynomial (no coefficients).
    pub fn zero() -> Self {
        Self::new(Vec::new())
    }

    /// Δ = 1 − q^-1, the incremental operator of eq (13).
    pub fn delta() -> Self {
        Self::new(vec![1.0, -1.0])
    }

    /// q^-n.
    pub fn shift(n: usize) -> Self {
        let mut c = vec![0.0; n + 1];
        c[n] = 1.0;
        Self::new(c)
    }

    /// Coefficients, q^0 first (as stored: trailing zeros are kept).
    pub fn coeffs(&self) -> &[f64] {
        &self.c
    }

    /// Number of stored coefficients (degree + 1 unless trailing zeros are stored).
    pub fn len(&self) -> usize {
        self.c.len()
    }

    /// No coefficients at all.
    pub fn is_empty(&self) -> bool {
        self.c.is_empty()
    }

    /// Coefficient of q^-i (0 beyond the stored length).
    pub fn coeff(&self, i: usize) -> f64 {
        self.c.get(i).copied().unwrap_or(0.0)
    }

    /// Degree as stored (`len − 1`; 0 for the zero polynomial).
    pub fn degree(&self) -> usize {
        self.c.len().saturating_sub(1)
    }

    /// Value at q^-1 = 1, the static gain.
    pub fn at_one(&self) -> f64 {
        self.c.iter().sum()
    }

    /// Multiply by q^-n.
    pub fn shifted(&self, n: usize) -> Self {
        let mut c = vec![0.0; n];
        c.extend_from_slice(&self.c);
        Self::new(c)
    }

    /// Multiply by a scalar.
    pub fn scaled(&self, k: f64) -> Self {
        Self::new(self.c.iter().map(|v| v * k).collect::<Vec<_>>())
    }

    /// Pad with zeros to at least `n` coefficients.
    pub fn padded(&self, n: usize) -> Self {
        let mut c = self.c.clone();
        if c.len() < n {
            c.resize(n, 0.0);
        }
        Self::new(c)
    }

    /// Drop exactly-zero trailing coefficients.
    pub fn normalized(&self) -> Self {
        self.trimmed(0.0)
    }

    /// Drop trailing coefficients with `|p_i| <= rel_tol · max|p|`.
    ///
    /// Used to remove the analytically-zero tail of UHPC's R (see `design::uhpc`), whose
    /// round-off would otherwise enter the runtime iteration and the roots of R.
    pub fn trimmed(&self, rel_tol: f64) -> Self {
        let scale = self.c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let tol = rel_tol * scale;
        let mut n = self.c.len();
        while n > 0 && self.c[n - 1].abs() <= tol {
            n -= 1;
        }
        Self::new(self.c[..n].to_vec())
    }

    /// Number of coefficients with `|p_i| > rel_tol · max|p|`.
    pub fn count_nonzero(&self, rel_tol: f64) -> usize {
        let scale = self.c.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        self.c.iter().filter(|v| v.abs() > rel_tol * scale).count()
    }

    /// Evaluate at a complex value of q^-1 (Horner).
    pub fn eval_qinv(&self, qinv: Complex<f64>) -> Complex<f64> {
        self.c
            .iter()
            .rev()
            .fold(Complex::new(0.0, 0.0), |acc, &v| acc * qinv + v)
    }

    /// Evaluate on the unit circle at normalized frequency ω (rad/sample): q^-1 = e^{-jω}.
    pub fn eval_freq(&self, omega: f64) -> Complex<f64> {
        self.eval_qinv(Complex::from_polar(1.0, -omega))
    }

    /// Roots in the z-plane (eigenvalues of the companion matrix), trailing zeros dropped.
    ///
    /// Leading zero coefficients (a pure delay q^-m) give no root: they are the m roots at
    /// z = ∞ of the polynomial in q^-1, i.e. nothing in the finite z-plane. Trailing zero
    /// coefficients give roots at z = 0 and are kept.
    pub fn roots(&self) -> Vec<Complex<f64>> {
        let p = self.normalized();
        let c = p.coeffs();
        let first = match c.iter().position(|&v| v != 0.0) {
            Some(i) => i,
            None => return Vec::new(),
        };
        let c = &c[first..];
        let n = c.len() - 1;
        if n == 0 {
            return Vec::new();
        }
        // z^n + (c1/c0) z^(n-1) + ... + cn/c0: companion with the first row −c_i/c0.
        let mut m = DMatrix::<f64>::zeros(n, n);
        for j in 0..n {
            m[(0, j)] = -c[j + 1] / c[0];
        }
        for i in 1..n {
            m[(i, i - 1)] = 1.0;
        }
        // nalgebra's `complex_eigenvalues` iterates without bound, for ever on a matrix with
        // a NaN or an infinity (a law designed with λ = 1e300, say): the same Schur
        // decomposition with LAPACK's cap of 30 QR iterations per eigenvalue, and n NaN roots
        // when it does not converge or the coefficients are not finite.
        let nan = || vec![Complex::new(f64::NAN, f64::NAN); n];
        if m.iter().any(|v| !v.is_finite()) {
            return nan();
        }
        let Some(schur) = Schur::try_new(m, f64::EPSILON, ROOTS_MAX_ITER_PER_DEGREE * n) else {
            return nan();
        };
        let mut r: Vec<Complex<f64>> = schur.complex_eigenvalues().iter().copied().collect();
        r.sort_by(|a, b| b.norm().total_cmp(&a.norm()).then(a.re.total_cmp(&b.re)));
        r
    }

    /// Largest root magnitude (0 for no roots; +∞ if the roots could not be computed).
    pub fn spectral_radius(&self) -> f64 {
        self.roots().iter().fold(0.0, |m, r| {
            if r.norm().is_nan() {
                f64::INFINITY
            } else {
                m.max(r.norm())
            }
        })
    }

    /// Polynomial division of `self` by a monic `a` to `n` terms: the first `n` coefficients
    /// of the power series `self / a` in q^-1 (the impulse response of `self / a`).
    pub fn series_div(&self, a: &Poly, n: usize) -> Vec<f64> {
        assert!(a.coeff(0) != 0.0, "series_div needs a(0) != 0");
        let a0 = a.coeff(0);
        let mut out = vec![0.0; n];
        for i in 0..n {
            let mut v = self.coeff(i);
            for j in 1..=i.min(a.degree()) {
                v -= a.coeff(j) * out[i - j];
            }
            out[i] = v / a0;
        }
        out
    }
}

impl Add for &Poly {
    type Output = Poly;
    fn add(self, o: &Poly) -> Poly {
        let n = self.len().max(o.len());
        Poly::new(
            (0..n)
                .map(|i| self.coeff(i) + o.coeff(i))
                .collect::<Vec<_>>(),
        )
    }
}

impl Sub for &Poly {
    type Output = Poly;
    fn sub(self, o: &Poly) -> Poly {
        let n = self.len().max(o.len());
        Poly::new(
            (0..n)
                .map(|i| self.coeff(i) - o.coeff(i))
                .collect::<Vec<_>>(),
        )
    }
}

impl Mul for &Poly {
    type Output = Poly;
    fn mul(self, o: &Poly) -> Poly {
        if self.is_empty() || o.is_empty() {
            return Poly::zero();
        }
        let mut c = vec![0.0; self.len() + o.len() - 1];
        for (i, a) in self.c.iter().enumerate() {
            for (j, b) in o.c.iter().enumerate() {
                c[i + j] += a * b;
            }
        }
        Poly::new(c)
    }
}

impl Neg for &Poly {
    type Output = Poly;
    fn neg(self) -> Poly {
        self.scaled(-1.0)
    }
}

macro_rules! by_value {
    ($tr:ident, $f:ident) => {
        impl $tr for Poly {
            type Output = Poly;
            fn $f(self, o: Poly) -> Poly {
                (&self).$f(&o)
            }
        }
    };
}
by_value!(Add, add);
by_value!(Sub, sub);
by_value!(Mul, mul);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arithmetic_and_shift() {
        let a = Poly::new([1.0, -1.8419, 0.8422]);
        let da = &Poly::delta() * &a;
        // The paper's ΔA (section 5).
        let want = [1.0, -2.8419, 2.6841, -0.8422];
        for (x, y) in da.coeffs().iter().zip(want) {
            assert!((x - y).abs() < 1e-12);
        }
        assert_eq!(
            Poly::new([1.0, 2.0]).shifted(2).coeffs(),
            &[0.0, 0.0, 1.0, 2.0]
        );
        assert_eq!(
            (&Poly::new([1.0]) - &Poly::new([0.0, 1.0])).coeffs(),
            &[1.0, -1.0]
        );
        assert_eq!(Poly::shift(1).coeffs(), &[0.0, 1.0]);
    }

    #[test]
    fn roots_are_in_the_z_plane() {
        // (1 − 0.5 q^-1)(1 + 0.25 q^-1): roots 0.5 and −0.25.
        let p = &Poly::new([1.0, -0.5]) * &Poly::new([1.0, 0.25]);
        let r = p.roots();
        assert_eq!(r.len(), 2);
        assert!((r[0].re - 0.5).abs() < 1e-12 && r[0].im.abs() < 1e-12);
        assert!((r[1].re + 0.25).abs() < 1e-12);
        // A pure delay adds no finite root.
        assert_eq!(p.shifted(3).roots().len(), 2);
        // Complex pair 0.9 e^{±j0.3}
        let p = Poly::new([1.0, -2.0 * 0.9 * 0.3f64.cos(), 0.81]);
        for z in p.roots() {
            assert!((z.norm() - 0.9).abs() < 1e-12 && (z.arg().abs() - 0.3).abs() < 1e-12);
        }
    }

    #[test]
    fn evaluates_on_the_unit_circle() {
        let p = Poly::new([1.0, -1.0]);
        assert!(p.eval_freq(0.0).norm() < 1e-15);
        assert!((p.eval_freq(std::f64::consts::PI).re - 2.0).abs() < 1e-15);
        let w = 0.7;
        let v = p.eval_freq(w);
        assert!((v - (Complex::new(1.0, 0.0) - Complex::from_polar(1.0, -w))).norm() < 1e-15);
    }

    #[test]
    fn series_division_is_the_impulse_response() {
        // 1 / (1 − 0.5 q^-1) = 1 + 0.5 q^-1 + 0.25 q^-2 + ...
        let s = Poly::one().series_div(&Poly::new([1.0, -0.5]), 4);
        assert_eq!(s, vec![1.0, 0.5, 0.25, 0.125]);
    }

    #[test]
    fn roots_of_non_finite_coefficients_are_nan_not_a_hang() {
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let p = Poly::new([1.0, bad, 0.5, 0.25]);
            let r = p.roots();
            assert_eq!(r.len(), 3);
            assert!(r.iter().all(|z| z.re.is_nan()), "{bad}: {r:?}");
            assert_eq!(p.spectral_radius(), f64::INFINITY);
        }
        // Finite but extreme coefficients still give roots.
        assert_eq!(Poly::new([1.0, f64::MAX, 0.5]).roots().len(), 2);
        // 1e300 / 1e-300 overflows in the companion matrix.
        assert!(Poly::new([1e-300, 1e300, 1.0]).roots()[0].re.is_nan());
    }

    #[test]
    fn trims_only_the_small_tail() {
        let p = Poly::new([2.0, 1e-14, 1.0, 1e-13, -1e-15]);
        assert_eq!(p.trimmed(1e-10).coeffs(), &[2.0, 1e-14, 1.0]);
        assert_eq!(p.count_nonzero(1e-10), 2);
    }
}
