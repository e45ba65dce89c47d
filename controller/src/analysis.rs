//! Robustness analysis of a designed loop (paper section 4, eqs 24-32).
//!
//! With the plant's design model A y = q^-d B u and the controller R_u u = T y_r − S y,
//! where R_u = Δ·R for an incremental law (eq 23) and R for a positional one (eq 22):
//!
//! - characteristic polynomial  P = A·R_u + q^-d B·S (the delay is kept in the B·S term);
//! - T_cl = q^-d B T / P (eq 24), S_i = q^-d B R_u / P (eq 25), S_o = A R_u / P (eq 26);
//! - loop gain L = q^-d B S / (A R_u), so S_o = 1 / (1 + L);
//! - M_S = max_ω |S_o(e^{jω})| (eqs 27-28), M_T = max_ω |T_cl(e^{jω})| (eqs 29-30) over
//!   0 <= ω <= π (rad/sample; the Nyquist frequency π/Ts in rad/s);
//! - gain and phase margins of L and the bounds of eqs (31)-(32).
//!
//! **M_S cannot be below 1.** L is strictly proper (d >= 1), so the discrete Bode sensitivity
//! integral (Sung & Hara 1988) holds for a stable closed loop:
//! (1/π) ∫_0^π ln|S_o(e^{jω})| dω = Σ ln|p_i| over the open-loop poles p_i outside the unit
//! circle, which is >= 0. Since |S_o| < 1 at low frequency (integral action), |S_o| > 1
//! somewhere, so M_S > 1. The paper's Table 3 lists M_S between 0.67 and 0.80; see
//! README ("What the paper's Table 3 tabulates") for which quantity those numbers are.
//! [`Analysis::bode_integral`] evaluates the integral so the tests can check it.

use crate::model::Carma;
use crate::poly::Poly;
use crate::rst::RstLaw;
use nalgebra::Complex;
use std::f64::consts::PI;

/// Number of grid points on [0, π] used for maxima and crossings (then refined).
pub const GRID_POINTS: usize = 8192;

/// A closed-loop pole counts as stable only strictly inside the circle of radius
/// 1 − `STABILITY_MARGIN`: the roots of the characteristic polynomial are computed in
/// double precision, and a pole on the unit circle (B(1) = 0 under integral action, a
/// common root of ΔA and B at z = 1) comes out at |z| = 1 ± round-off, as often below 1
/// as above. A pole that close is a mode that never decays in practice.
pub const STABILITY_MARGIN: f64 = 1e-9;

/// Whether a closed-loop pole is stable: |p| < 1 − [`STABILITY_MARGIN`] (a NaN pole, one
/// that could not be computed, is not).
pub fn is_stable_pole(p: &Complex<f64>) -> bool {
    p.norm() < 1.0 - STABILITY_MARGIN
}

/// The closed loop of a design model and a law, as polynomials.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedLoop {
    /// Plant A (not ΔA).
    pub a: Poly,
    /// Plant B.
    pub b: Poly,
    /// Delay d, samples.
    pub d: usize,
    /// Controller polynomial on u: Δ·R or R.
    pub r_u: Poly,
    /// S.
    pub s: Poly,
    /// Reference filter on y_r(k + lead − i).
    pub t: Poly,
    /// Reference lead, samples (a pure advance: no effect on magnitudes).
    pub t_lead: i64,
    /// Characteristic polynomial P = A R_u + q^-d B S.
    pub p: Poly,
}

/// The loop's polynomials evaluated at one frequency (see `ClosedLoop::parts`).
struct Parts {
    qinv: Complex<f64>,
    a: Complex<f64>,
    b: Complex<f64>,
    r: Complex<f64>,
    s: Complex<f64>,
    p: Complex<f64>,
}

/// Frequency response at one ω.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreqPoint {
    /// ω, rad/sample.
    pub omega: f64,
    /// Loop gain L.
    pub l: Complex<f64>,
    /// Output sensitivity S_o (eq 26).
    pub s_o: Complex<f64>,
    /// Complementary sensitivity T_cl (eq 24).
    pub t_cl: Complex<f64>,
    /// Input-disturbance sensitivity S_i (eq 25).
    pub s_i: Complex<f64>,
}

impl ClosedLoop {
    /// Close the loop of `law` around the model it was designed on.
    pub fn new(model: &Carma, law: &RstLaw) -> Self {
        let r_u = law.r_on_u(&law.r);
        let bs = (&model.b * &law.s).shifted(model.d);
        let p = (&(&model.a * &r_u) + &bs).normalized();
        let (t, t_lead) = law.reference_filter();
        Self {
            a: model.a.clone(),
            b: model.b.clone(),
            d: model.d,
            r_u,
            s: law.s.clone(),
            t,
            t_lead,
            p,
        }
    }

    /// A, q^−d·B, R_u, S and P at ω (rad/sample), and q^−1 there.
    fn parts(&self, omega: f64) -> Parts {
        let qinv = Complex::from_polar(1.0, -omega);
        let delay = Complex::from_polar(1.0, -omega * self.d as f64);
        Parts {
            qinv,
            a: self.a.eval_qinv(qinv),
            b: self.b.eval_qinv(qinv) * delay,
            r: self.r_u.eval_qinv(qinv),
            s: self.s.eval_qinv(qinv),
            p: self.p.eval_qinv(qinv),
        }
    }

    /// Response at ω (rad/sample).
    pub fn at(&self, omega: f64) -> FreqPoint {
        self.at_with_t(omega).0
    }

    /// L and S_o at ω (rad/sample) without the reference side: the same arithmetic as
    /// [`Self::at`] for these two, without evaluating T (GPC's T has Ny coefficients).
    fn loop_at(&self, omega: f64) -> (Complex<f64>, Complex<f64>) {
        let Parts { a, b, r, s, p, .. } = self.parts(omega);
        (b * s / (a * r), a * r / p)
    }

    /// [`Self::at`] and the value of T at ω, for callers that reuse T (the same arithmetic).
    fn at_with_t(&self, omega: f64) -> (FreqPoint, Complex<f64>) {
        let Parts {
            qinv,
            a,
            b,
            r,
            s,
            p,
        } = self.parts(omega);
        let lead = Complex::from_polar(1.0, omega * self.t_lead as f64);
        let t = self.t.eval_qinv(qinv);
        let pt = FreqPoint {
            omega,
            l: b * s / (a * r),
            s_o: a * r / p,
            t_cl: b * t * lead / p,
            s_i: b * r / p,
        };
        (pt, t)
    }

    /// Closed-loop poles (roots of P in the z-plane).
    pub fn poles(&self) -> Vec<Complex<f64>> {
        self.p.roots()
    }

    /// Open-loop poles (roots of A·R_u).
    pub fn open_loop_poles(&self) -> Vec<Complex<f64>> {
        (&self.a * &self.r_u).roots()
    }
}

/// Lower bounds on the margins implied by M_S (eq 31) and M_T (eq 32).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MarginBounds {
    /// GM >= 20 log10(M_S / (M_S − 1)), dB (eq 31).
    pub gm_from_ms_db: f64,
    /// PM >= 2 asin(1 / (2 M_S)), degrees (eq 31).
    pub pm_from_ms_deg: f64,
    /// GM >= 20 log10(1 + 1/M_T), dB (eq 32).
    pub gm_from_mt_db: f64,
    /// PM >= 2 asin(1 / (2 M_T)), degrees (eq 32).
    pub pm_from_mt_deg: f64,
}

impl MarginBounds {
    /// Eqs (31)-(32).
    pub fn from_peaks(ms: f64, mt: f64) -> Self {
        let pm = |m: f64| 2.0 * (1.0 / (2.0 * m)).min(1.0).asin().to_degrees();
        Self {
            gm_from_ms_db: if ms > 1.0 {
                20.0 * (ms / (ms - 1.0)).log10()
            } else {
                f64::INFINITY
            },
            pm_from_ms_deg: pm(ms),
            gm_from_mt_db: 20.0 * (1.0 + 1.0 / mt).log10(),
            pm_from_mt_deg: pm(mt),
        }
    }
}

/// Everything section 4 asks of a loop.
#[derive(Debug, Clone, PartialEq)]
pub struct Analysis {
    /// M_S = ‖S_o‖∞ (eq 27), dimensionless.
    pub ms: f64,
    /// Frequency of M_S, rad/sample.
    pub ms_omega: f64,
    /// M_T = ‖T_cl‖∞ (eq 29), dimensionless.
    pub mt: f64,
    /// Frequency of M_T, rad/sample.
    pub mt_omega: f64,
    /// Smallest distance of the Nyquist curve of L to −1, i.e. 1/M_S.
    pub min_distance_to_critical: f64,
    /// Gain margin, dB: the smallest gain increase that destabilizes, over the phase
    /// crossovers with |L| < 1 (+∞ if there is none).
    pub gain_margin_db: f64,
    /// Gain-reduction margin, dB (<= 0): for a conditionally stable loop, the phase crossover
    /// with |L| > 1 closest to 0 dB (−∞ if there is none).
    pub gain_reduction_margin_db: f64,
    /// Phase-crossover frequency, rad/sample (None if no crossover).
    pub gm_omega: Option<f64>,
    /// Phase margin, degrees (+∞ if |L| never crosses 1).
    pub phase_margin_deg: f64,
    /// Gain-crossover frequency, rad/sample.
    pub pm_omega: Option<f64>,
    /// Bounds of eqs (31)-(32).
    pub bounds: MarginBounds,
    /// The quantity the paper's Table 3 lists as M_S: max_ω |A R_u / (A R_u + B S)|, i.e.
    /// eq (26) as printed, without the delay q^-d in the B·S term. It is the sensitivity of
    /// a loop without the plant's delay, not of the loop that is simulated, and can be < 1.
    pub ms_without_delay: f64,
    /// The same convention for M_T: max_ω |B T / (A R_u + B S)|.
    pub mt_without_delay: f64,
    /// Roots of P.
    pub closed_loop_poles: Vec<Complex<f64>>,
    /// All closed-loop poles strictly inside the unit circle, by [`STABILITY_MARGIN`]
    /// ([`is_stable_pole`]).
    pub stable: bool,
    /// (1/π) ∫_0^π ln|S_o| dω, evaluated numerically.
    pub bode_integral: f64,
    /// Σ ln|p| over open-loop poles outside the unit circle (what the integral must equal).
    pub bode_unstable_poles: f64,
    /// What the figures do not say by themselves: a pole on the unit circle, no static gain,
    /// a common root of A and B, a cancelled unstable zero, C near the unit circle, a
    /// poorly conditioned law ([`crate::diagnose`]); empty when none applies.
    pub warnings: Vec<String>,
}

/// Analyse the loop of `law` on `model`.
pub fn analyze(model: &Carma, law: &RstLaw) -> Analysis {
    let cl = ClosedLoop::new(model, law);
    let mut a = analyze_loop(&cl, law.incremental);
    a.warnings = crate::diagnose::findings(model, law, &a.closed_loop_poles);
    a
}

/// Analyse a closed loop; `incremental` tells that R_u contains the factor Δ (no
/// [`Analysis::warnings`]: they need the model, see [`analyze`]).
pub fn analyze_loop(cl: &ClosedLoop, incremental: bool) -> Analysis {
    let n = GRID_POINTS;
    let grid: Vec<f64> = (0..=n).map(|i| PI * i as f64 / n as f64).collect();
    // T is evaluated once per grid point (GPC's T has Ny coefficients): the points keep it
    // for the peaks without the delay, and the refinements below that do not need T use
    // `loop_at`, which computes L and S_o exactly as `at` does.
    let (pts, t_grid): (Vec<FreqPoint>, Vec<Complex<f64>>) =
        grid.iter().map(|&w| cl.at_with_t(w)).unzip();

    let (ms, ms_omega) = peak(&grid, &pts, |p| p.s_o.norm(), |w| cl.loop_at(w).1.norm());
    let (mt, mt_omega) = peak(&grid, &pts, |p| p.t_cl.norm(), |w| cl.at(w).t_cl.norm());

    // Phase crossovers: Im L changes sign with Re L < 0 (skip ω = 0 where L may be infinite).
    let mut gm_db = f64::INFINITY;
    let mut gm_omega = None;
    let mut gr_db = f64::NEG_INFINITY;
    let mut pm_deg = f64::INFINITY;
    let mut pm_omega = None;
    for i in 1..n {
        let (w0, w1) = (grid[i], grid[i + 1]);
        let (l0, l1) = (pts[i].l, pts[i + 1].l);
        if l0.im == 0.0 || l0.im.signum() != l1.im.signum() {
            let w = bisect(w0, w1, |w| cl.loop_at(w).0.im);
            let l = cl.loop_at(w).0;
            if l.re < 0.0 {
                let g = -20.0 * l.norm().log10();
                if g >= 0.0 && g < gm_db {
                    gm_db = g;
                    gm_omega = Some(w);
                } else if g < 0.0 && g > gr_db {
                    gr_db = g;
                }
            }
        }
        let (m0, m1) = (l0.norm() - 1.0, l1.norm() - 1.0);
        if m0 == 0.0 || m0.signum() != m1.signum() {
            let w = bisect(w0, w1, |w| cl.loop_at(w).0.norm() - 1.0);
            let l = cl.loop_at(w).0;
            let pm = 180.0 + l.arg().to_degrees();
            let pm = if pm > 180.0 { pm - 360.0 } else { pm };
            if pm < pm_deg {
                pm_deg = pm;
                pm_omega = Some(w);
            }
        }
    }

    let (ms_without_delay, mt_without_delay) = peaks_without_delay(cl, &grid, &t_grid);
    // The endpoints: L(e^{jω}) is real at ω = π (and at ω = 0 when finite, positional laws),
    // where the sign test above cannot see a crossing because Im L is only round-off there.
    let mut endpoints = vec![PI];
    if !incremental {
        endpoints.push(0.0);
    }
    for w in endpoints {
        let l = cl.loop_at(w).0;
        if l.re < 0.0 && l.im.abs() <= 1e-9 * l.norm() {
            let g = -20.0 * l.norm().log10();
            if g >= 0.0 && g < gm_db {
                gm_db = g;
                gm_omega = Some(w);
            } else if g < 0.0 && g > gr_db {
                gr_db = g;
            }
        }
    }
    let poles = cl.poles();
    let stable = poles.iter().all(is_stable_pole);
    let bode_unstable_poles = cl
        .open_loop_poles()
        .iter()
        .filter(|p| p.norm() > 1.0 + 1e-12)
        .map(|p| p.norm().ln())
        .sum();
    Analysis {
        ms,
        ms_omega,
        mt,
        mt_omega,
        min_distance_to_critical: 1.0 / ms,
        gain_margin_db: gm_db,
        gain_reduction_margin_db: gr_db,
        gm_omega,
        phase_margin_deg: pm_deg,
        pm_omega,
        bounds: MarginBounds::from_peaks(ms, mt),
        ms_without_delay,
        mt_without_delay,
        closed_loop_poles: poles,
        stable,
        bode_integral: bode_integral(cl, incremental),
        bode_unstable_poles,
        warnings: Vec::new(),
    }
}

/// Peaks of |S_o| and |T_cl| with the delay dropped from B·S (the paper's Table 3 convention);
/// `t_grid` holds T(e^{-jω}) at the grid points.
fn peaks_without_delay(cl: &ClosedLoop, grid: &[f64], t_grid: &[Complex<f64>]) -> (f64, f64) {
    let p0 = (&(&cl.a * &cl.r_u) + &(&cl.b * &cl.s)).normalized();
    grid.iter()
        .zip(t_grid)
        .fold((0.0f64, 0.0f64), |(ms, mt), (&w, &tq)| {
            let q = Complex::from_polar(1.0, -w);
            let p = p0.eval_qinv(q);
            let so = (cl.a.eval_qinv(q) * cl.r_u.eval_qinv(q) / p).norm();
            let t = (cl.b.eval_qinv(q) * tq / p).norm();
            (ms.max(so), mt.max(t))
        })
}

/// Maximum of `f` over the grid, refined by golden-section search around the best point;
/// `at` evaluates the same quantity at any ω.
fn peak(
    grid: &[f64],
    pts: &[FreqPoint],
    f: impl Fn(&FreqPoint) -> f64,
    at: impl Fn(f64) -> f64,
) -> (f64, f64) {
    let (mut best, mut bi) = (f64::NEG_INFINITY, 0);
    for (i, p) in pts.iter().enumerate() {
        let v = f(p);
        if v > best {
            best = v;
            bi = i;
        }
    }
    let lo = grid[bi.saturating_sub(1)];
    let hi = grid[(bi + 1).min(grid.len() - 1)];
    let (mut a, mut b) = (lo, hi);
    let g = (5f64.sqrt() - 1.0) / 2.0;
    for _ in 0..80 {
        let c = b - g * (b - a);
        let d = a + g * (b - a);
        if at(c) > at(d) {
            b = d;
        } else {
            a = c;
        }
    }
    let w = 0.5 * (a + b);
    let v = at(w);
    if v > best { (v, w) } else { (best, grid[bi]) }
}

fn bisect(mut a: f64, mut b: f64, f: impl Fn(f64) -> f64) -> f64 {
    let fa0 = f(a);
    if fa0 == 0.0 {
        return a;
    }
    let mut fa = fa0;
    for _ in 0..100 {
        let m = 0.5 * (a + b);
        let fm = f(m);
        if fm == 0.0 {
            return m;
        }
        if fm.signum() == fa.signum() {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

/// (1/π) ∫_0^π ln|S_o(e^{jω})| dω by composite Simpson on 2^15 intervals.
///
/// For an incremental law S_o carries the factor Δ = 1 − e^{−jω}, whose logarithm is
/// singular at ω = 0; it is divided out and its exact integral ∫_0^π ln|2 sin(ω/2)| dω = 0
/// added back, so the integrand left is smooth.
pub fn bode_integral(cl: &ClosedLoop, incremental: bool) -> f64 {
    let n = 1usize << 15;
    let h = PI / n as f64;
    let f = |w: f64| {
        // At ω = 0 the smooth integrand is evaluated at its limit (ω → 0⁺).
        let w = if incremental { w.max(1e-9) } else { w };
        let so = cl.loop_at(w).1.norm();
        if incremental {
            (so / (2.0 * (w / 2.0).sin())).ln()
        } else {
            so.ln()
        }
    };
    let mut sum = f(0.0) + f(PI);
    for i in 1..n {
        let w = i as f64 * h;
        sum += if i % 2 == 1 { 4.0 } else { 2.0 } * f(w);
    }
    sum * h / 3.0 / PI
}
