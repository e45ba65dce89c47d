//! The CSTR of the paper's section 5: the discrete model of eq (37), the continuous-time
//! model it discretises, and an RK4 integrator of the latter.
//!
//! All quantities are dimensionless (the normalised model of Hernandez and Arkun 1993, the paper's
//! ref \[41\]): x1 is the reactant concentration, x2 the reactor temperature, u the cooling
//! jacket temperature. Time is in the units of the sampling period Ts; the stack runs it as
//! seconds (Ts = 0.3 s), which is how the paper uses it.
//!
//! Continuous-time model:
//!
//! ```text
//! dx1/dt = -x1 + Da (1 - x1) e(x2)
//! dx2/dt = -(1 + β) x2 + β u + B Da (1 - x1) e(x2)
//! e(x2)  = exp(x2 / (1 + x2/φ))
//! ```
//!
//! Eq (37) is its explicit-Euler discretisation with step Ts.

use hil_common::scenario::CstrParams;

/// CSTR state (x1, x2): dimensionless concentration and temperature.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CstrState {
    /// Dimensionless reactant concentration x1.
    pub x1: f64,
    /// Dimensionless reactor temperature x2 (the measured output y = x2 of eq 37).
    pub x2: f64,
}

impl CstrState {
    /// State from `[x1, x2]`.
    pub fn from_array(x: [f64; 2]) -> Self {
        Self { x1: x[0], x2: x[1] }
    }

    /// `[x1, x2]`.
    pub fn to_array(self) -> [f64; 2] {
        [self.x1, self.x2]
    }

    /// Both components finite.
    pub fn is_finite(self) -> bool {
        self.x1.is_finite() && self.x2.is_finite()
    }
}

/// The Arrhenius factor e(x2) = exp(x2 / (1 + x2/φ)) of eq (37), dimensionless.
///
/// Defined for 1 + x2/φ > 0 (x2 > -φ); the model has no meaning below.
pub fn arrhenius(x2: f64, phi: f64) -> f64 {
    (x2 / (1.0 + x2 / phi)).exp()
}

/// The reaction rate term Da (1 - x1) e(x2) shared by both equations of eq (37).
pub fn reaction_rate(x: CstrState, p: &CstrParams) -> f64 {
    p.da * (1.0 - x.x1) * arrhenius(x.x2, p.phi)
}

/// One sample of the paper's discrete CSTR, eq (37): x(k) = f(x(k-1), u(k-1)).
///
/// ```text
/// r     = Da (1 - x1(k-1)) exp(x2(k-1) / (1 + x2(k-1)/φ))
/// x1(k) = x1(k-1) - Ts x1(k-1) + Ts r
/// x2(k) = x2(k-1) - Ts x2(k-1) (1 + β) + Ts β u(k-1) + Ts B r
/// ```
///
/// The paper prints `Ts β u(k)` in the x2 equation. That is a typo: eq (37) is the explicit
/// Euler step of the continuous model, whose right-hand side is evaluated at k-1, and the
/// paper's own identified model has delay d = 1 (B(q^-1) = 0.0900 - 0.0888 q^-1 acting on
/// q^-1 u); with u(k) the plant would have a direct feed-through and d = 0. So the input is
/// u(k-1), held over [t_{k-1}, t_k].
///
/// `ts` is the sampling period (time units of the model, seconds in the stack). The result
/// is bit-reproducible: the shared term r is computed once and every sum is evaluated left
/// to right exactly as written above (no fused multiply-add, no reassociation).
pub fn step_discrete(x: CstrState, u_prev: f64, p: &CstrParams, ts: f64) -> CstrState {
    let r = reaction_rate(x, p);
    let x1 = x.x1 - ts * x.x1 + ts * r;
    let x2 = x.x2 - ts * x.x2 * (1.0 + p.beta) + ts * p.beta * u_prev + ts * p.b * r;
    CstrState { x1, x2 }
}

/// Right-hand side (dx1/dt, dx2/dt) of the continuous-time CSTR whose Euler
/// discretisation is eq (37); units 1/time (1/s in the stack).
pub fn derivative(x: CstrState, u: f64, p: &CstrParams) -> (f64, f64) {
    let r = reaction_rate(x, p);
    let dx1 = -x.x1 + r;
    let dx2 = -(1.0 + p.beta) * x.x2 + p.beta * u + p.b * r;
    (dx1, dx2)
}

/// One sampling period `ts` of the continuous-time CSTR (the model behind eq 37),
/// integrated by classic fourth-order Runge-Kutta with `substeps` equal sub-steps and the
/// input `u_held` held constant over the period (zero-order hold).
///
/// `substeps == 0` is treated as 1.
pub fn step_rk4(x: CstrState, u_held: f64, p: &CstrParams, ts: f64, substeps: u32) -> CstrState {
    let n = substeps.max(1);
    let h = ts / f64::from(n);
    let mut s = x;
    for _ in 0..n {
        let (a1, a2) = derivative(s, u_held, p);
        let (b1, b2) = derivative(
            CstrState {
                x1: s.x1 + 0.5 * h * a1,
                x2: s.x2 + 0.5 * h * a2,
            },
            u_held,
            p,
        );
        let (c1, c2) = derivative(
            CstrState {
                x1: s.x1 + 0.5 * h * b1,
                x2: s.x2 + 0.5 * h * b2,
            },
            u_held,
            p,
        );
        let (d1, d2) = derivative(
            CstrState {
                x1: s.x1 + h * c1,
                x2: s.x2 + h * c2,
            },
            u_held,
            p,
        );
        s = CstrState {
            x1: s.x1 + h / 6.0 * (a1 + 2.0 * b1 + 2.0 * c1 + d1),
            x2: s.x2 + h / 6.0 * (a2 + 2.0 * b2 + 2.0 * c2 + d2),
        };
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    const TS: f64 = 0.3;

    fn nominal() -> CstrParams {
        CstrParams::default()
    }

    #[test]
    fn first_sample_from_rest_by_hand() {
        // r = 0.072 · 1 · e^0 = 0.072; x1 = 0.3·0.072; x2 = 0.3·8·0.072.
        let x = step_discrete(CstrState { x1: 0.0, x2: 0.0 }, 0.0, &nominal(), TS);
        assert_eq!(x.x1, 0.3 * 0.072);
        assert!((x.x1 - 0.0216).abs() < 1e-15);
        assert!((x.x2 - 0.1728).abs() < 1e-15);
        // The input enters only through Ts β u(k-1): u = 1 adds 0.3·0.3 to x2.
        let xu = step_discrete(CstrState { x1: 0.0, x2: 0.0 }, 1.0, &nominal(), TS);
        assert_eq!(xu.x1, x.x1);
        assert!((xu.x2 - (0.1728 + 0.09)).abs() < 1e-15);
    }

    #[test]
    fn second_and_third_samples_match_an_independent_evaluation() {
        // Values from an independent double-precision evaluation of eq (37).
        let p = nominal();
        let x1 = step_discrete(CstrState { x1: 0.0, x2: 0.0 }, 0.0, &p, TS);
        let x2 = step_discrete(x1, 0.0, &p, TS);
        let x3 = step_discrete(x2, 0.0, &p, TS);
        assert!((x2.x1 - 0.040_202_651_127_976_46).abs() < 1e-15);
        assert!((x2.x2 - 0.306_069_209_023_811_7).abs() < 1e-15);
        assert!((x3.x1 - 0.056_167_391_765_136_88).abs() < 1e-15);
        assert!((x3.x2 - 0.410_906_505_308_952).abs() < 1e-15);
    }

    #[test]
    fn discrete_step_is_bit_reproducible() {
        let p = nominal();
        let run = || {
            let mut x = CstrState { x1: 0.2, x2: 1.5 };
            let mut bits = Vec::new();
            for k in 0..500 {
                x = step_discrete(x, 0.1 * f64::from(k % 7), &p, TS);
                bits.push((x.x1.to_bits(), x.x2.to_bits()));
            }
            bits
        };
        assert_eq!(run(), run());
    }

    #[test]
    fn discrete_step_is_the_euler_step_of_the_derivative() {
        let p = nominal();
        let x = CstrState { x1: 0.3, x2: 2.2 };
        let (d1, d2) = derivative(x, 0.4, &p);
        let e = step_discrete(x, 0.4, &p, TS);
        assert!((e.x1 - (x.x1 + TS * d1)).abs() < 1e-14);
        assert!((e.x2 - (x.x2 + TS * d2)).abs() < 1e-14);
    }

    #[test]
    fn rk4_converges_and_differs_from_euler() {
        let p = nominal();
        let x0 = CstrState { x1: 0.0, x2: 0.0 };
        let (mut a, mut b, mut e) = (x0, x0, x0);
        for _ in 0..400 {
            a = step_rk4(a, 0.0, &p, TS, 200);
            b = step_rk4(b, 0.0, &p, TS, 400);
            e = step_discrete(e, 0.0, &p, TS);
        }
        assert!((a.x1 - b.x1).abs() < 1e-9, "{a:?} {b:?}");
        assert!((a.x2 - b.x2).abs() < 1e-9, "{a:?} {b:?}");
        // After one period Euler is O(Ts²) away from the exact flow.
        let a1 = step_rk4(x0, 0.0, &p, TS, 400);
        let e1 = step_discrete(x0, 0.0, &p, TS);
        assert!((a1.x2 - e1.x2).abs() > 1e-3, "{a1:?} {e1:?}");
        // Both settle on the same equilibrium of the lower branch (same fixed points).
        assert!((a.x2 - e.x2).abs() < 1e-6, "{a:?} {e:?}");
        assert!((a.x2 - 0.885_965_022_322_576).abs() < 1e-6);
    }

    #[test]
    fn rk4_with_zero_substeps_is_one_substep() {
        let p = nominal();
        let x = CstrState { x1: 0.1, x2: 1.0 };
        assert_eq!(step_rk4(x, 0.2, &p, TS, 0), step_rk4(x, 0.2, &p, TS, 1));
    }
}
