//! The curves of `hil paper`'s figures beyond the trajectories of Figs 3-5, computed from the
//! project's own analysis, plant model and simulator (pure: no file is read or written).
//!
//! - [`sensitivity`]: |S_o(e^{jω})| (eq 26) and |T_cl(e^{jω})| (eq 24) of a Table 3 tuning,
//!   with the peaks M_S, M_T (eqs 27-30) and the paper's no-delay |S_o| (Fig 6);
//! - [`static_branches`]: the steady states of eq (37), split into stable and unstable
//!   branches (the static curve, the paper's Fig 2);
//! - [`runs`]: the scenarios behind Figs 7-11, each run with its legend label.

use std::f64::consts::PI;

use hil_common::Scenario;
use hil_common::scenario::{CstrParams, PAPER_TS};
use hil_common::trajectory::TrajectoryRow;
use hil_controller::analysis::{ClosedLoop, analyze};

use super::tables::design;
use crate::offline_sim::{SimError, simulate};

/// The three tunings of Table 3 (Ny, λ), in the order of Figs 3, 4 and 5.
pub const FIG6_TUNINGS: [(usize, f64); 3] = [(6, 4.0), (18, 10.0), (12, 7.0)];

/// Points of each frequency response, evenly spaced on [0, π] rad/sample.
pub const FREQUENCY_POINTS: usize = 512;

/// The frequency response of one tuning.
#[derive(Debug, Clone, PartialEq)]
pub struct Sensitivity {
    /// `gpc` or `uhpc`.
    pub law: &'static str,
    /// ω, rad/sample (0 to π; π is the Nyquist frequency, π/Ts rad/s).
    pub omega: Vec<f64>,
    /// |S_o(e^{jω})| of the simulated loop (delay kept), eq (26).
    pub s_o: Vec<f64>,
    /// |ΔAR/(ΔAR + BS)|: eq (26) as the paper prints it, delay dropped (its Table 3).
    pub s_o_without_delay: Vec<f64>,
    /// |T_cl(e^{jω})|, eq (24).
    pub t_cl: Vec<f64>,
    /// M_S and the ω of the peak, rad/sample (eqs 27-28).
    pub ms: (f64, f64),
    /// M_T and the ω of the peak, rad/sample (eqs 29-30).
    pub mt: (f64, f64),
    /// The peak of [`Self::s_o_without_delay`] (the paper's M_S).
    pub ms_without_delay: f64,
}

/// |S_o| and |T_cl| of `law` (`gpc` with Nu = Ny, or `uhpc`) at Ny, λ on the paper's model.
pub fn sensitivity(law: &'static str, ny: usize, lambda: f64) -> Sensitivity {
    let (model, l) = design(law, ny, lambda);
    let a = analyze(&model, &l);
    let cl = ClosedLoop::new(&model, &l);
    let omega: Vec<f64> = (0..FREQUENCY_POINTS)
        .map(|i| PI * i as f64 / (FREQUENCY_POINTS - 1) as f64)
        .collect();
    let pts: Vec<_> = omega.iter().map(|&w| cl.at(w)).collect();
    let s_o_without_delay = omega
        .iter()
        .map(|&w| {
            let ar = cl.a.eval_freq(w) * cl.r_u.eval_freq(w);
            let bs = cl.b.eval_freq(w) * cl.s.eval_freq(w);
            (ar / (ar + bs)).norm()
        })
        .collect();
    Sensitivity {
        law,
        s_o: pts.iter().map(|p| p.s_o.norm()).collect(),
        t_cl: pts.iter().map(|p| p.t_cl.norm()).collect(),
        omega,
        s_o_without_delay,
        ms: (a.ms, a.ms_omega),
        mt: (a.mt, a.mt_omega),
        ms_without_delay: a.ms_without_delay,
    }
}

/// One contiguous branch of the static curve.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// Every point locally asymptotically stable under eq (37) at Ts = 0.3 s.
    pub stable: bool,
    /// (u, y) at steady state, in order of increasing y.
    pub points: Vec<(f64, f64)>,
}

/// The static curve of eq (37) over y ∈ [`y_min`, `y_max`] at `n` temperatures, split where
/// the stability of the equilibria changes (the branch ends are shared, so the curve has no
/// gap).
pub fn static_branches(p: &CstrParams, y_min: f64, y_max: f64, n: usize) -> Vec<Branch> {
    let mut out: Vec<Branch> = Vec::new();
    for s in hil_plant::static_curve(p, y_min, y_max, n) {
        match out.last_mut() {
            Some(b) if b.stable == s.stable => b.points.push((s.u, s.y)),
            last => {
                let joint = last.and_then(|b| b.points.last().copied());
                out.push(Branch {
                    stable: s.stable,
                    points: joint.into_iter().chain([(s.u, s.y)]).collect(),
                });
            }
        }
    }
    out
}

/// The steady state (u, y) of eq (37) at temperature `y`, and whether it is stable.
pub fn operating_point(p: &CstrParams, y: f64) -> (f64, f64, bool) {
    let s = hil_plant::static_point(y, p, PAPER_TS);
    (s.u, s.y, s.stable)
}

/// One run of a figure: its legend label and its trajectory (up to a divergence, if any).
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// Legend label: the law and tuning, and "diverged at t = … s" when it did.
    pub label: String,
    /// Rows of the run.
    pub rows: Vec<TrajectoryRow>,
    /// Time of the divergence, s.
    pub diverged_at_s: Option<f64>,
}

/// Each scenario simulated, with `label` naming it.
pub fn runs(scenarios: &[(String, Scenario)]) -> Result<Vec<Run>, SimError> {
    scenarios
        .iter()
        .map(|(label, sc)| {
            let r = simulate(sc)?;
            let label = match r.diverged_at_s {
                Some(t) => format!("{label} (diverged at t = {t:.1} s)"),
                None => label.clone(),
            };
            Ok(Run {
                label,
                rows: r.rows,
                diverged_at_s: r.diverged_at_s,
            })
        })
        .collect()
}

/// Samples at the end of each reference level over which [`settled_errors`] looks: 30 s at
/// Ts = 0.3 s.
pub const SETTLE_WINDOW: usize = 100;

/// For each stretch of constant y_r in `rows` (in order): the level and the largest
/// |y − y_r| over its last `window` samples (fewer when the stretch, or a diverged run, is
/// shorter). A loop that has settled shows ~0; one that oscillates or drifts does not.
pub fn settled_errors(rows: &[TrajectoryRow], window: usize) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    let mut start = 0;
    for i in 1..=rows.len() {
        if i == rows.len() || rows[i].y_r != rows[start].y_r {
            let from = start.max(i.saturating_sub(window));
            let err = rows[from..i]
                .iter()
                .map(|r| (r.y - r.y_r).abs())
                .fold(0.0, f64::max);
            out.push((rows[start].y_r, err));
            start = i;
        }
    }
    out
}

/// `base` with the law's horizon and weighting replaced.
pub fn retuned(base: &Scenario, ny: usize, lambda: f64) -> Scenario {
    let mut sc = base.clone();
    sc.controller.ny = Some(ny);
    sc.controller.lambda = lambda;
    sc
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_peaks_lie_on_the_curves_and_the_papers_convention_stays_below_one() {
        for (ny, lambda) in FIG6_TUNINGS {
            for law in ["gpc", "uhpc"] {
                let s = sensitivity(law, ny, lambda);
                // The refined peaks are the curves' maxima: no grid point above them, and
                // the 512-point grid comes within 1 % of them.
                let grid_max = s.s_o.iter().copied().fold(0.0, f64::max);
                let t_max = s.t_cl.iter().copied().fold(0.0, f64::max);
                for (peak, grid) in [(s.ms.0, grid_max), (s.mt.0, t_max)] {
                    assert!(
                        grid <= peak + 1e-9 && peak - grid < 0.01 * peak,
                        "{law} {ny}: peak {peak} vs grid {grid}"
                    );
                }
                let nd = s.s_o_without_delay.iter().copied().fold(0.0, f64::max);
                assert!(
                    nd < 1.0 && (nd - s.ms_without_delay).abs() < 1e-3,
                    "{law} {ny}: {nd}"
                );
                assert!(s.s_o[0] < 1e-9, "integral action: S_o(1) = 0");
            }
        }
    }

    #[test]
    fn settled_errors_per_level() {
        let row = |k: usize, y_r: f64, y: f64| TrajectoryRow {
            t: k as f64,
            y_r,
            y,
            u: 0.0,
            du: 0.0,
        };
        let mut rows: Vec<TrajectoryRow> = (0..10)
            .map(|k| row(k, 1.0, 1.0 + 0.5 / (k + 1) as f64))
            .collect();
        rows.extend((10..13).map(|k| row(k, 3.0, 2.0)));
        let e = settled_errors(&rows, 4);
        assert_eq!(e.len(), 2);
        assert_eq!(e[0].0, 1.0);
        assert!((e[0].1 - 0.5 / 7.0).abs() < 1e-12, "{e:?}");
        assert_eq!(e[1], (3.0, 1.0));
        assert!(settled_errors(&[], 4).is_empty());
    }

    #[test]
    fn the_static_curve_has_a_stable_unstable_stable_shape() {
        let p = CstrParams::default();
        let b = static_branches(&p, 0.0, 6.0, 601);
        let kinds: Vec<bool> = b.iter().map(|b| b.stable).collect();
        assert_eq!(kinds, [true, false, true]);
        let (lo, hi) = hil_plant::unstable_branch(&p, PAPER_TS).unwrap();
        let mid = &b[1].points;
        assert!((mid[1].1 - lo).abs() < 0.011 && (mid[mid.len() - 1].1 - hi).abs() < 0.011);
        assert!(!operating_point(&p, 3.0).2 && operating_point(&p, 1.0).2);
    }
}
