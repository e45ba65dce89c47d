//! The static characteristic of the CSTR (the paper's Fig 2) and the stability of its
//! equilibria under the discrete model of eq (37).
//!
//! A steady state of eq (37) (equivalently of the continuous model: the Euler map and the
//! flow have the same fixed points) with temperature y = x2 satisfies
//!
//! ```text
//! g  = exp(y / (1 + y/φ))
//! x1 = Da g / (1 + Da g)
//! u  = ((1 + β) y - B x1) / β
//! ```
//!
//! so the curve is parametrised by y (defined for y ≥ -φ, where 1 + y/φ ≥ 0). All
//! quantities are dimensionless.
//!
//! Stability. With D = Da g and q = Da (1 - x1) g' (g' = g/(1 + y/φ)²), the continuous
//! Jacobian at an equilibrium has det J = (1 + D) β du/dy and tr J = -(2 + β + D) + B q.
//! Hence du/dy < 0 (the middle part of the S) is exactly a saddle, unstable for the flow and
//! for eq (37) at any Ts. Both det J ≤ 0 and tr J ≥ 0 need B q ≥ 1 + β, and B q < B/(1+y/φ)²,
//! so the physical reactor can only be unstable for y < φ(√(B/(1+β)) - 1) (29.6 at the
//! nominal parameters). The Euler map of eq (37) adds a numerical instability of its own:
//! its eigenvalues are 1 + Ts λ, and on the hot upper branch λ ≈ -(1 + Da g) grows without
//! bound, so for Ts = 0.3 the map loses stability (eigenvalue through -1) above
//! [`euler_stability_limit`] (y ≈ 6.55 at the nominal parameters) although the continuous
//! reactor is stable there.

use hil_common::scenario::{CstrParams, PAPER_TS};

use crate::cstr::{CstrState, arrhenius};
use crate::jacobian::{continuous_jacobian, discrete_jacobian, spectral_abscissa, spectral_radius};

/// Width of the final bracket of the stability-boundary bisections, units of y.
pub const BOUNDARY_TOLERANCE: f64 = 1e-9;

/// Grid cells of the scan that brackets stability boundaries before bisection.
const BOUNDARY_SCAN_CELLS: usize = 20_000;

/// Grid cells of the scan that brackets the turning points of u(y) in
/// [`equilibria_for_input`].
const TURNING_SCAN_CELLS: usize = 4_096;

/// A steady state of the CSTR: temperature y = x2, the constant input u that holds it and
/// the concentration x1 (all dimensionless).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Equilibrium {
    /// Steady temperature y = x2.
    pub y: f64,
    /// Constant input (cooling jacket temperature) that holds it.
    pub u: f64,
    /// Steady concentration x1.
    pub x1: f64,
}

impl Equilibrium {
    /// The state (x1, x2 = y).
    pub fn state(&self) -> CstrState {
        CstrState {
            x1: self.x1,
            x2: self.y,
        }
    }
}

/// The equilibrium with temperature `y` (requires y ≥ -φ).
pub fn equilibrium(y: f64, p: &CstrParams) -> Equilibrium {
    let dg = p.da * arrhenius(y, p.phi);
    let x1 = dg / (1.0 + dg);
    let u = ((1.0 + p.beta) * y - p.b * x1) / p.beta;
    Equilibrium { y, u, x1 }
}

/// Slope du/dy of the static characteristic at temperature `y`:
/// ((1 + β) - B Da g' / (1 + Da g)²) / β.
pub fn slope_du_dy(y: f64, p: &CstrParams) -> f64 {
    let g = arrhenius(y, p.phi);
    let s = 1.0 + y / p.phi;
    let dg = g / (s * s);
    let den = 1.0 + p.da * g;
    ((1.0 + p.beta) - p.b * p.da * dg / (den * den)) / p.beta
}

/// One point of the static characteristic with its local stability.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticPoint {
    /// Steady temperature y = x2.
    pub y: f64,
    /// Input that holds it.
    pub u: f64,
    /// Steady concentration x1.
    pub x1: f64,
    /// du/dy along the curve (negative on the middle branch of the S).
    pub slope_du_dy: f64,
    /// Spectral radius of the Jacobian of the discrete map (eq 37) at this point.
    pub spectral_radius: f64,
    /// Locally asymptotically stable under eq (37): spectral radius < 1.
    pub stable: bool,
    /// Locally asymptotically stable for the continuous-time reactor: all eigenvalues of
    /// the continuous Jacobian have negative real parts.
    pub continuous_stable: bool,
}

/// The point of the static characteristic at temperature `y`, with stability of the
/// discrete map of period `ts` and of the continuous reactor.
pub fn static_point(y: f64, p: &CstrParams, ts: f64) -> StaticPoint {
    let e = equilibrium(y, p);
    let rho = spectral_radius(discrete_jacobian(e.state(), p, ts));
    let abscissa = spectral_abscissa(continuous_jacobian(e.state(), p));
    StaticPoint {
        y,
        u: e.u,
        x1: e.x1,
        slope_du_dy: slope_du_dy(y, p),
        spectral_radius: rho,
        stable: rho < 1.0,
        continuous_stable: abscissa < 0.0,
    }
}

/// The static characteristic (Fig 2) at `n` temperatures evenly spaced over
/// [y_min, y_max] (both ends included when n ≥ 2), with stability for the paper's
/// Ts = 0.3 s ([`PAPER_TS`]).
pub fn static_curve(p: &CstrParams, y_min: f64, y_max: f64, n: usize) -> Vec<StaticPoint> {
    grid(y_min, y_max, n)
        .map(|y| static_point(y, p, PAPER_TS))
        .collect()
}

/// The temperature range in which [`unstable_branch`] looks for the middle branch:
/// [-φ/2, φ(√(B/(1+β)) - 1)]. Above the upper end the continuous reactor is stable
/// (module doc); the lower end keeps 1 + y/φ ≥ 1/2.
pub fn instability_scan_range(p: &CstrParams) -> (f64, f64) {
    (-0.5 * p.phi, p.phi * ((p.b / (1.0 + p.beta)).sqrt() - 1.0))
}

/// The y-interval (low, high) of the middle, unstable branch of the static characteristic
/// for the discrete map of eq (37) with period `ts`.
///
/// The middle branch is the maximal interval of equilibria unstable under eq (37)
/// (spectral radius ≥ 1) that contains the equilibria where the continuous reactor is
/// unstable, bracketed by stable equilibria on both sides. Its ends are located by
/// bisection on the stability boundary to [`BOUNDARY_TOLERANCE`]. `None` when the
/// reactor has no unstable equilibrium in [`instability_scan_range`] (a monotone curve,
/// e.g. after the paper's parameter change of Fig 10), or when the discrete map has no
/// stable equilibrium above it in that range.
pub fn unstable_branch(p: &CstrParams, ts: f64) -> Option<(f64, f64)> {
    let (lo, hi) = instability_scan_range(p);
    if hi.is_nan() || lo.is_nan() || hi <= lo {
        return None;
    }
    let ys: Vec<f64> = grid(lo, hi, BOUNDARY_SCAN_CELLS + 1).collect();
    let discrete_unstable = |y: f64| !static_point(y, p, ts).stable;
    let first = ys
        .iter()
        .position(|&y| !static_point(y, p, ts).continuous_stable)?;
    let mut i = first;
    while i > 0 && discrete_unstable(ys[i - 1]) {
        i -= 1;
    }
    if i == 0 {
        return None;
    }
    let mut j = first;
    while j + 1 < ys.len() && discrete_unstable(ys[j + 1]) {
        j += 1;
    }
    if j + 1 == ys.len() {
        return None;
    }
    let low = bisect_predicate(discrete_unstable, ys[i - 1], ys[i], BOUNDARY_TOLERANCE);
    let high = bisect_predicate(discrete_unstable, ys[j], ys[j + 1], BOUNDARY_TOLERANCE);
    Some((low, high))
}

/// The lowest temperature in (start, y_max] at which the discrete map of eq (37) with
/// period `ts` is unstable although the continuous reactor is stable: the onset of the
/// explicit-Euler instability on the hot branch (eigenvalue 1 + Ts λ through -1).
/// `start` is the top of [`unstable_branch`] when there is one, else -φ/2. Located by
/// bisection to [`BOUNDARY_TOLERANCE`]; `None` if there is none below `y_max`.
pub fn euler_stability_limit(p: &CstrParams, ts: f64, y_max: f64) -> Option<f64> {
    let start = unstable_branch(p, ts)
        .map(|(_, high)| high + BOUNDARY_TOLERANCE)
        .unwrap_or(-0.5 * p.phi);
    if y_max.is_nan() || y_max <= start {
        return None;
    }
    let artefact = |y: f64| {
        let s = static_point(y, p, ts);
        !s.stable && s.continuous_stable
    };
    let ys: Vec<f64> = grid(start, y_max, BOUNDARY_SCAN_CELLS + 1).collect();
    if artefact(ys[0]) {
        return Some(start);
    }
    let j = ys.iter().position(|&y| artefact(y))?;
    Some(bisect_predicate(
        artefact,
        ys[j - 1],
        ys[j],
        BOUNDARY_TOLERANCE,
    ))
}

/// All steady states for the constant input `u`, by increasing temperature: one or, on
/// the fold of the S (at the nominal parameters u ∈ (-0.519, 0.527)), three.
///
/// Every steady state has 0 < x1 < 1, hence y ∈ (βu/(1+β), (βu + B)/(1+β)); that interval
/// (clipped below at y = -φ) is cut at the turning points of u(y) (sign changes of du/dy
/// on a grid, bisected) into monotone pieces, and each piece holding a root is bisected to
/// machine precision.
pub fn equilibria_for_input(u: f64, p: &CstrParams) -> Vec<Equilibrium> {
    let a = (p.beta * u / (1.0 + p.beta)).max(-p.phi);
    let b = (p.beta * u + p.b) / (1.0 + p.beta);
    if !u.is_finite() || b <= a {
        return Vec::new();
    }
    let slope = |y: f64| slope_du_dy(y, p);
    let ys: Vec<f64> = grid(a, b, TURNING_SCAN_CELLS + 1).collect();
    let mut cuts = vec![a];
    for w in ys.windows(2) {
        if (slope(w[0]) > 0.0) != (slope(w[1]) > 0.0) {
            cuts.push(bisect_predicate(|y| slope(y) > 0.0, w[0], w[1], 0.0));
        }
    }
    cuts.push(b);
    let f = |y: f64| equilibrium(y, p).u - u;
    let mut roots: Vec<Equilibrium> = Vec::new();
    for w in cuts.windows(2) {
        let (fa, fb) = (f(w[0]), f(w[1]));
        let y = if fa == 0.0 {
            Some(w[0])
        } else if fb == 0.0 {
            Some(w[1])
        } else if (fa < 0.0) != (fb < 0.0) {
            Some(bisect_predicate(|y| f(y) > 0.0, w[0], w[1], 0.0))
        } else {
            None
        };
        if let Some(y) = y {
            let e = equilibrium(y, p);
            match roots.last() {
                Some(last) if (last.y - y).abs() <= 1e-9 * (1.0 + y.abs()) => {}
                _ => roots.push(e),
            }
        }
    }
    roots
}

/// `n` evenly spaced values over [a, b] (a alone for n = 1).
fn grid(a: f64, b: f64, n: usize) -> impl Iterator<Item = f64> {
    let step = if n > 1 { (b - a) / (n - 1) as f64 } else { 0.0 };
    (0..n).map(move |i| {
        if n > 1 && i == n - 1 {
            b
        } else {
            a + step * i as f64
        }
    })
}

/// Bisection of a predicate that differs at `a` and `b`: returns the midpoint of a bracket
/// of width ≤ `tol` (or of two adjacent floating-point numbers) across which it changes.
/// With `pred(y) = f(y) > 0` this is root bisection; if the ends agree it returns `a`.
fn bisect_predicate(pred: impl Fn(f64) -> bool, a: f64, b: f64, tol: f64) -> f64 {
    let (mut lo, mut hi) = (a, b);
    let p_lo = pred(lo);
    if p_lo == pred(hi) {
        return lo;
    }
    while hi - lo > tol {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if pred(mid) == p_lo {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cstr::step_discrete;

    fn nominal() -> CstrParams {
        CstrParams::default()
    }

    /// The paper's Fig 10 parameters after t = 244 s.
    fn changed() -> CstrParams {
        CstrParams {
            da: 0.0648,
            phi: 30.0,
            b: 6.0,
            beta: 0.5,
        }
    }

    #[test]
    fn equilibrium_by_hand_at_y_zero() {
        // y = 0: g = 1, x1 = 0.072/1.072, u = -8 x1 / 0.3.
        let e = equilibrium(0.0, &nominal());
        assert!((e.x1 - 0.072 / 1.072).abs() < 1e-15);
        assert!((e.u - (-8.0 * 0.072 / 1.072 / 0.3)).abs() < 1e-14);
        assert!((e.u - -1.791_044_776_119_402_6).abs() < 1e-13);
    }

    #[test]
    fn nominal_curve_is_s_shaped_with_max_at_1_7097_and_min_at_3_8175() {
        let c = static_curve(&nominal(), -1.0, 6.5, 7501);
        assert_eq!(c.len(), 7501);
        assert_eq!(c[0].y, -1.0);
        assert_eq!(c[7500].y, 6.5);
        // du/dy > 0, then < 0 on one middle interval, then > 0 again.
        let signs: Vec<bool> = c.iter().map(|s| s.slope_du_dy > 0.0).collect();
        let changes: Vec<usize> = (1..signs.len())
            .filter(|&i| signs[i] != signs[i - 1])
            .collect();
        assert_eq!(changes.len(), 2, "{changes:?}");
        assert!(signs[0] && !signs[changes[0]] && signs[changes[1]]);
        let max = &c[changes[0] - 1];
        let min = &c[changes[1] - 1];
        assert!((max.y - 1.7097).abs() < 1e-3, "{max:?}");
        assert!((min.y - 3.8175).abs() < 1e-3, "{min:?}");
        // Local max / min of u(y): the fold values of u.
        assert!((max.u - 0.526_878).abs() < 1e-5, "{max:?}");
        assert!((min.u - -0.519_084).abs() < 1e-5, "{min:?}");
        // Slope agrees with a central difference of u(y).
        let h = 1e-6;
        for y in [0.5, 2.5, 5.0] {
            let fd =
                (equilibrium(y + h, &nominal()).u - equilibrium(y - h, &nominal()).u) / (2.0 * h);
            assert!((slope_du_dy(y, &nominal()) - fd).abs() < 1e-6);
        }
    }

    #[test]
    fn negative_slope_is_exactly_the_unstable_part_of_the_scanned_range() {
        // Over y ∈ [-2, 6.5] (below the Euler limit 6.55): stable ⇔ du/dy > 0, for the
        // discrete map with Ts = 0.3 s and for the continuous reactor.
        let c = static_curve(&nominal(), -2.0, 6.5, 8501);
        let mut unstable = 0;
        for s in &c {
            if s.slope_du_dy.abs() < 1e-6 {
                continue;
            }
            assert_eq!(s.stable, s.slope_du_dy > 0.0, "{s:?}");
            assert_eq!(s.continuous_stable, s.slope_du_dy > 0.0, "{s:?}");
            unstable += usize::from(!s.stable);
        }
        // 1.7097..3.8175 at spacing 0.001: 2107 or 2108 points.
        assert!((2106..=2109).contains(&unstable), "{unstable}");
    }

    #[test]
    fn nominal_unstable_branch_is_y_1_709717470_to_3_817477663() {
        let (lo, hi) = unstable_branch(&nominal(), PAPER_TS).unwrap();
        // Independent values: the zeros of du/dy (det J = 0 ⇔ eigenvalue 1 of eq 37).
        assert!((lo - 1.709_717_470_113_938).abs() < 1e-8, "{lo}");
        assert!((hi - 3.817_477_663_491_296).abs() < 1e-8, "{hi}");
        assert!(slope_du_dy(lo, &nominal()).abs() < 1e-6);
        assert!(slope_du_dy(hi, &nominal()).abs() < 1e-6);
        // The same branch for the continuous reactor (fold, not Ts-dependent).
        let (lo2, hi2) = unstable_branch(&nominal(), 0.01).unwrap();
        assert!((lo2 - lo).abs() < 1e-8 && (hi2 - hi).abs() < 1e-8);
    }

    #[test]
    fn reference_1_is_lower_stable_3_is_middle_unstable_5_is_upper_stable() {
        let p = nominal();
        let (lo, hi) = unstable_branch(&p, PAPER_TS).unwrap();
        let limit = euler_stability_limit(&p, PAPER_TS, 20.0).unwrap();
        let (y1, y3, y5) = (
            static_point(1.0, &p, PAPER_TS),
            static_point(3.0, &p, PAPER_TS),
            static_point(5.0, &p, PAPER_TS),
        );
        assert!(y1.y < lo && y1.stable && y1.continuous_stable);
        assert!(lo < y3.y && y3.y < hi && !y3.stable && !y3.continuous_stable);
        assert!(hi < y5.y && y5.y < limit && y5.stable && y5.continuous_stable);
        // Holding inputs: u(1) ≈ 0.1396, u(3) ≈ -0.1840, u(5) ≈ 0.4079.
        assert!((y1.u - 0.139_557).abs() < 1e-5, "{y1:?}");
        assert!((y3.u - -0.184_050).abs() < 1e-5, "{y3:?}");
        assert!((y5.u - 0.407_890).abs() < 1e-5, "{y5:?}");
        // y = 3: real saddle, discrete eigenvalue 1 + Ts·0.5198 ≈ 1.156.
        assert!((y3.spectral_radius - 1.155_951).abs() < 1e-5, "{y3:?}");
    }

    #[test]
    fn euler_map_loses_stability_on_the_hot_branch_at_y_6_5535() {
        let p = nominal();
        let limit = euler_stability_limit(&p, PAPER_TS, 20.0).unwrap();
        assert!((limit - 6.553_516_477_076_693).abs() < 1e-8, "{limit}");
        let above = static_point(7.0, &p, PAPER_TS);
        assert!(!above.stable && above.continuous_stable, "{above:?}");
        // With a short period the Euler artefact moves far up the hot branch
        // (Ts (1 + Da e(y)) ≈ 2 near y ≈ 13), and never comes below y = 20 at Ts = 1 ms.
        let short = euler_stability_limit(&p, 0.01, 20.0).unwrap();
        assert!(short > 12.0 && short < 14.0, "{short}");
        assert!(euler_stability_limit(&p, 0.001, 20.0).is_none());
    }

    #[test]
    fn changed_parameters_of_fig_10_have_a_monotone_curve() {
        let p = changed();
        assert_eq!(unstable_branch(&p, PAPER_TS), None);
        assert!(
            static_curve(&p, -5.0, 10.0, 1501)
                .iter()
                .all(|s| s.slope_du_dy > 0.0 && s.continuous_stable)
        );
        let limit = euler_stability_limit(&p, PAPER_TS, 20.0).unwrap();
        assert!((limit - 6.028_199_871_896_342).abs() < 1e-8, "{limit}");
        for u in [-1.0, 0.0, 1.0, 3.0, 5.0] {
            assert_eq!(equilibria_for_input(u, &p).len(), 1, "u = {u}");
        }
    }

    #[test]
    fn input_zero_has_three_equilibria_and_they_are_fixed_points() {
        let p = nominal();
        let eqs = equilibria_for_input(0.0, &p);
        assert_eq!(eqs.len(), 3, "{eqs:?}");
        let expect = [
            0.885_965_022_322_576_1,
            2.751_747_124_468_369_8,
            4.704_992_352_484_053,
        ];
        for (e, y) in eqs.iter().zip(expect) {
            assert!((e.y - y).abs() < 1e-10, "{e:?}");
            assert!(e.u.abs() < 1e-12, "{e:?}");
        }
        let st: Vec<bool> = eqs
            .iter()
            .map(|e| static_point(e.y, &p, PAPER_TS).stable)
            .collect();
        assert_eq!(st, [true, false, true]);
        // Plugged back into eq (37), each is a fixed point (with its own u).
        for e in &eqs {
            let x = step_discrete(e.state(), e.u, &p, PAPER_TS);
            assert!((x.x1 - e.x1).abs() < 1e-12, "{e:?} -> {x:?}");
            assert!((x.x2 - e.y).abs() < 1e-12, "{e:?} -> {x:?}");
        }
    }

    #[test]
    fn outside_the_fold_there_is_one_equilibrium() {
        let p = nominal();
        for u in [-3.0, -0.6, 0.6, 1.0, 3.0] {
            let eqs = equilibria_for_input(u, &p);
            assert_eq!(eqs.len(), 1, "u = {u}: {eqs:?}");
            assert!((eqs[0].u - u).abs() < 1e-12);
        }
        // Just inside both fold values: three.
        assert_eq!(equilibria_for_input(0.5268, &p).len(), 3);
        assert_eq!(equilibria_for_input(-0.5190, &p).len(), 3);
        // u = 0.6 lies above the local max: only the hot branch remains.
        assert!(equilibria_for_input(0.6, &p)[0].y > 3.817);
        assert!(equilibria_for_input(-0.6, &p)[0].y < 1.7097);
    }
}
