//! `paper.md`, the figures and a self-contained `paper.html` from [`super::tables`].

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;
use hil_common::Scenario;

use hil_common::scenario::{CstrParams, LawKind};
use hil_common::trajectory::TrajectoryRow;

use super::curves::{
    Branch, FIG6_TUNINGS, Run, SETTLE_WINDOW, Sensitivity, operating_point, retuned, runs,
    sensitivity, settled_errors, static_branches,
};
use super::ident::Identification;
use super::plot::{self, Curve, Panel, Style};
use super::printed::{self, TABLE_2_GPC, TABLE_2_ROWS, TABLE_2_UHPC};
use super::shipped_scenario;
use super::tables::{Table2, Table3Row, Table4Row};
use crate::offline_sim::simulate;

/// The figures: (file, scenario, title). Trajectories of Figs 3-5, UHPC and GPC each.
pub const FIGURES: [(&str, &str, &str); 6] = [
    ("fig3-uhpc.svg", "fig3.toml", "Fig 3: UHPC Ny = 6, λ = 4"),
    (
        "fig3-gpc.svg",
        "fig3-gpc.toml",
        "Fig 3: GPC Ny = Nu = 6, λ = 4",
    ),
    ("fig4-uhpc.svg", "fig4.toml", "Fig 4: UHPC Ny = 18, λ = 10"),
    (
        "fig4-gpc.svg",
        "fig4-gpc.toml",
        "Fig 4: GPC Ny = Nu = 18, λ = 10",
    ),
    (
        "fig5-uhpc.svg",
        "fig5.toml",
        "Fig 5: UHPC Ny = 12, λ = 7, output noise σ² = 0.005",
    ),
    (
        "fig5-gpc.svg",
        "fig5-gpc.toml",
        "Fig 5: GPC Ny = Nu = 12, λ = 7, output noise σ² = 0.005",
    ),
];

/// A shipped scenario, parsed.
pub fn scenario(name: &str) -> anyhow::Result<Scenario> {
    let text = shipped_scenario(name).with_context(|| format!("no shipped scenario {name}"))?;
    Ok(Scenario::from_toml_str(text, &format!("scenarios/{name}"))?)
}

/// Simulate each figure's scenario and plot it into `dir`.
pub fn figures(dir: &Path) -> anyhow::Result<()> {
    for (file, sc, title) in FIGURES {
        let r = simulate(&scenario(sc)?)?;
        hil_monitor::plot_trajectory(&r.rows, &dir.join(file), title)?;
    }
    Ok(())
}

/// The Fig 6 files, one per tuning of Table 3, in the order of [`FIG6_TUNINGS`].
pub const FIG6_FILES: [&str; 3] = ["fig6-ny6.svg", "fig6-ny18.svg", "fig6-ny12.svg"];

/// Fig 7's weightings λ (UHPC, Ny = 15): the paper names only λ = 25 (oscillating).
pub const FIG7_LAMBDAS: [f64; 3] = [5.0, 15.0, 25.0];

/// Fig 8's horizons Ny (UHPC, λ = 15): the paper says only Ny = 15 tracks all three points.
pub const FIG8_HORIZONS: [usize; 3] = [5, 10, 15];

/// The overlaid-trajectory figures: (file, title). Their runs come from [`overlay_runs`].
pub const OVERLAYS: [(&str, &str); 5] = [
    ("fig7.svg", "Fig 7: UHPC, Ny = 15, different λ"),
    ("fig8.svg", "Fig 8: UHPC, λ = 15, different Ny"),
    (
        "fig9.svg",
        "Fig 9: UHPC (Ny = 15, λ = 15) against GMV (λ = 15), five operating points",
    ),
    (
        "fig10.svg",
        "Fig 10: parameter change at t = 244 s, UHPC against GPC (Ny = 6, λ = 4)",
    ),
    (
        "fig11.svg",
        "Fig 11: initial state x(0) = (2, 2), UHPC against GPC (Ny = 6, λ = 4)",
    ),
];

/// The static curve's file.
pub const STATIC_FILE: &str = "static-curve.svg";

/// The identification fit's file.
pub const IDENT_FILE: &str = "identification.svg";

/// Temperatures spanned by the static curve (units of y): below the Euler instability of
/// eq (37) at y ≈ 6.55, above the standard reference's 1, 3 and 5.
pub const STATIC_Y_RANGE: (f64, f64) = (-0.5, 6.5);

/// Every figure `hil paper` writes, in the order of `paper.md`.
pub fn all_figure_files() -> Vec<&'static str> {
    FIGURES
        .iter()
        .map(|f| f.0)
        .chain(FIG6_FILES)
        .chain(OVERLAYS.iter().map(|f| f.0))
        .chain([STATIC_FILE, IDENT_FILE])
        .collect()
}

fn write_figure(dir: &Path, file: &str, title: &str, panels: &[Panel]) -> anyhow::Result<()> {
    let svg = plot::draw(title, panels)?;
    std::fs::write(dir.join(file), svg).with_context(|| format!("{}", dir.join(file).display()))
}

/// Fig 6: |S_o| and |T_cl| of UHPC and GPC at each Table 3 tuning, M_S and M_T marked.
pub fn figure_6(dir: &Path) -> anyhow::Result<Vec<[Sensitivity; 2]>> {
    let mut all = Vec::new();
    for ((ny, lambda), file) in FIG6_TUNINGS.into_iter().zip(FIG6_FILES) {
        let pair = [
            sensitivity("uhpc", ny, lambda),
            sensitivity("gpc", ny, lambda),
        ];
        let mut s_curves = Vec::new();
        let mut t_curves = Vec::new();
        for (i, s) in pair.iter().enumerate() {
            let name = s.law.to_uppercase();
            let at = |v: &[f64]| s.omega.iter().copied().zip(v.iter().copied()).collect();
            s_curves.push(Curve::new(
                format!("{name} |S_o|"),
                at(&s.s_o),
                Style::Line,
                i,
            ));
            s_curves.push(Curve::new(
                format!(
                    "{name} |S_o|, delay dropped (paper's Table 3: max {:.4})",
                    s.ms_without_delay
                ),
                at(&s.s_o_without_delay),
                Style::Dashed,
                i,
            ));
            s_curves.push(Curve::new(
                format!("{name} M_S = {:.4} at ω = {:.3}", s.ms.0, s.ms.1),
                vec![(s.ms.1, s.ms.0)],
                Style::Marker,
                i,
            ));
            t_curves.push(Curve::new(
                format!("{name} |T_cl|"),
                at(&s.t_cl),
                Style::Line,
                i,
            ));
            t_curves.push(Curve::new(
                format!("{name} M_T = {:.4} at ω = {:.3}", s.mt.0, s.mt.1),
                vec![(s.mt.1, s.mt.0)],
                Style::Marker,
                i,
            ));
        }
        let x = "ω (rad/sample; π is the Nyquist frequency, 10.47 rad/s at Ts = 0.3 s)";
        let panels = [
            Panel {
                caption: "output sensitivity |S_o(e^jω)| (eq 26)".into(),
                x_desc: x.into(),
                y_desc: "|S_o|".into(),
                curves: s_curves,
                y_bounds: None,
                ..Panel::default()
            },
            Panel {
                caption: "complementary sensitivity |T_cl(e^jω)| (eq 24)".into(),
                x_desc: x.into(),
                y_desc: "|T_cl|".into(),
                curves: t_curves,
                y_bounds: None,
                ..Panel::default()
            },
        ];
        let title = format!("Fig 6: sensitivity functions, Ny = {ny}, λ = {lambda} (GPC: Nu = Ny)");
        write_figure(dir, file, &title, &panels)?;
        all.push(pair);
    }
    Ok(all)
}

fn law_label(sc: &Scenario) -> String {
    let c = &sc.controller;
    match c.law {
        LawKind::Uhpc | LawKind::Gpc => format!(
            "{} Ny = {}, λ = {}",
            format!("{:?}", c.law).to_uppercase(),
            c.ny.unwrap_or(0),
            c.lambda
        ),
        LawKind::Gmv => format!("GMV λ = {}", c.lambda),
        other => format!("{other:?}").to_uppercase(),
    }
}

/// The runs of each figure of [`OVERLAYS`], labelled by law and tuning.
pub fn overlay_runs() -> anyhow::Result<Vec<Vec<Run>>> {
    let labelled = |scs: Vec<Scenario>| -> Vec<(String, Scenario)> {
        scs.into_iter().map(|s| (law_label(&s), s)).collect()
    };
    let fig7 = scenario("fig7.toml")?;
    let fig8 = scenario("fig8.toml")?;
    let sets = [
        labelled(
            FIG7_LAMBDAS
                .iter()
                .map(|&l| retuned(&fig7, 15, l))
                .collect(),
        ),
        labelled(
            FIG8_HORIZONS
                .iter()
                .map(|&n| retuned(&fig8, n, 15.0))
                .collect(),
        ),
        labelled(vec![scenario("fig9.toml")?, scenario("fig9-gmv.toml")?]),
        labelled(vec![scenario("fig10.toml")?, scenario("fig10-gpc.toml")?]),
        labelled(vec![scenario("fig11.toml")?, scenario("fig11-gpc.toml")?]),
    ];
    sets.iter().map(|s| Ok(runs(s)?)).collect()
}

/// The y axis of a panel of overlaid runs: the span of `value` over the runs that
/// completed, padded by 5 %, when a run that diverged goes beyond it (its swings would
/// flatten every other trace); `None` (every curve spans the axis) otherwise.
fn bounds_of_completed(runs: &[Run], value: fn(&TrajectoryRow) -> f64) -> Option<(f64, f64)> {
    let span = |diverged: bool| {
        runs.iter()
            .filter(|r| r.diverged_at_s.is_some() == diverged)
            .flat_map(|r| r.rows.iter().map(value))
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            })
    };
    let ((lo, hi), (dlo, dhi)) = (span(false), span(true));
    if !(lo.is_finite() && hi > lo) {
        return None;
    }
    let pad = (hi - lo) * 0.05;
    let (lo, hi) = (lo - pad, hi + pad);
    (dlo < lo || dhi > hi).then_some((lo, hi))
}

/// The output and control panels of overlaid runs (the reference of the first run). The
/// control axis spans the runs that completed: a diverged run's u is cut at it (and its
/// legend says how far it went), so that the others do not look flat.
pub fn trajectory_panels(runs: &[Run]) -> [Panel; 2] {
    let mut y = vec![Curve::new(
        "y_r (reference)",
        runs.first()
            .map(|r| r.rows.iter().map(|p| (p.t, p.y_r)).collect())
            .unwrap_or_default(),
        Style::Dashed,
        5,
    )];
    let mut u = Vec::new();
    for (i, r) in runs.iter().enumerate() {
        y.push(Curve::new(
            format!("y, {}", r.label),
            r.rows.iter().map(|p| (p.t, p.y)).collect(),
            Style::Line,
            i,
        ));
        u.push(Curve::new(
            format!("u, {}", r.label),
            r.rows.iter().map(|p| (p.t, p.u)).collect(),
            Style::Line,
            i,
        ));
    }
    [
        Panel {
            caption: "output".into(),
            x_desc: "t (s)".into(),
            y_desc: "y".into(),
            curves: y,
            y_bounds: None,
            ..Panel::default()
        },
        Panel {
            caption: "control".into(),
            x_desc: "t (s)".into(),
            y_desc: "u".into(),
            curves: u,
            y_bounds: bounds_of_completed(runs, |p| p.u),
            ..Panel::default()
        },
    ]
}

/// Figs 7-11: the runs of each figure overlaid.
pub fn figures_7_to_11(dir: &Path) -> anyhow::Result<Vec<Vec<Run>>> {
    let all = overlay_runs()?;
    for ((file, title), runs) in OVERLAYS.iter().zip(&all) {
        write_figure(dir, file, title, &trajectory_panels(runs))?;
    }
    Ok(all)
}

/// The standard reference's operating points, units of y.
pub const OPERATING_POINTS: [f64; 3] = [1.0, 3.0, 5.0];

/// The static curve of eq (37): stable and unstable branches, the operating points marked.
pub fn static_figure(dir: &Path) -> anyhow::Result<Vec<Branch>> {
    let p = CstrParams::default();
    let branches = static_branches(&p, STATIC_Y_RANGE.0, STATIC_Y_RANGE.1, 701);
    let mut curves: Vec<Curve> = Vec::new();
    let mut stable_seen = 0;
    for b in &branches {
        let label = if b.stable {
            stable_seen += 1;
            format!(
                "stable branch {} ({})",
                stable_seen,
                if stable_seen == 1 { "lower" } else { "upper" }
            )
        } else {
            let (lo, hi) = (b.points[1].1, b.points[b.points.len() - 1].1);
            format!("unstable branch (y ≈ {lo:.2} to {hi:.2})")
        };
        let style = if b.stable { Style::Line } else { Style::Dashed };
        curves.push(Curve::new(
            label,
            b.points.clone(),
            style,
            if b.stable { 0 } else { 1 },
        ));
    }
    let ops: Vec<(f64, f64, bool)> = OPERATING_POINTS
        .iter()
        .map(|&y| operating_point(&p, y))
        .collect();
    curves.push(Curve::new(
        format!(
            "operating points y_r = {}",
            OPERATING_POINTS.map(|y| format!("{y}")).join(", ")
        ),
        ops.iter().map(|&(u, y, _)| (u, y)).collect(),
        Style::Marker,
        5,
    ));
    let panels = [Panel {
        caption: "steady states of eq (37), nominal parameters, stability of the map at Ts = 0.3 s"
            .into(),
        x_desc: "u (steady input)".into(),
        y_desc: "y (steady output)".into(),
        curves,
        y_bounds: None,
        ..Panel::default()
    }];
    write_figure(dir, STATIC_FILE, "The CSTR's static curve (Fig 2)", &panels)?;
    Ok(branches)
}

/// The identification's validation run: y, our model's and the paper's one-step predictions.
pub fn identification_figure(dir: &Path, id: &Identification) -> anyhow::Result<()> {
    let pick = |f: fn(&(f64, f64, f64, f64)) -> f64| -> Vec<(f64, f64)> {
        id.validation.iter().map(|v| (v.0, f(v))).collect()
    };
    let panels = [Panel {
        caption: "validation run: measured y and one-step-ahead predictions".into(),
        x_desc: "t (s)".into(),
        y_desc: "y".into(),
        y_bounds: None,
        curves: vec![
            Curve::new("y (measured)", pick(|v| v.1), Style::Line, 5),
            Curve::new(
                format!("ours, one step ahead (R² = {:.4})", id.ours.r2_prediction),
                pick(|v| v.2),
                Style::Line,
                0,
            ),
            Curve::new(
                format!(
                    "the paper's model, one step ahead (R² = {:.4})",
                    id.paper_model_r2
                ),
                pick(|v| v.3),
                Style::Dashed,
                1,
            ),
        ],
        ..Panel::default()
    }];
    write_figure(
        dir,
        IDENT_FILE,
        "Identification (section 5): ELS on the CSTR emulator",
        &panels,
    )
}

fn sci(x: f64) -> String {
    if x == 0.0 || (1e-2..1e3).contains(&x.abs()) {
        format!("{x:.4}")
    } else {
        format!("{x:.4e}")
    }
}

/// What the figures beyond Figs 3-5 computed, for the text of `paper.md`.
#[derive(Debug, Clone)]
pub struct Extras {
    /// Fig 6: (UHPC, GPC) per tuning of [`FIG6_TUNINGS`].
    pub fig6: Vec<[Sensitivity; 2]>,
    /// Figs 7-11: the runs of each of [`OVERLAYS`].
    pub overlays: Vec<Vec<Run>>,
    /// The static curve's branches.
    pub branches: Vec<Branch>,
    /// The identification.
    pub ident: Identification,
}

/// Write every figure beyond Figs 3-5 into `dir` and return what they show.
pub fn extra_figures(dir: &Path) -> anyhow::Result<Extras> {
    let fig6 = figure_6(dir)?;
    let overlays = figures_7_to_11(dir)?;
    let branches = static_figure(dir)?;
    let ident = super::ident::identification(&scenario("identify.toml")?)
        .map_err(|e| anyhow::anyhow!("scenarios/identify.toml: {e}"))?;
    identification_figure(dir, &ident)?;
    Ok(Extras {
        fig6,
        overlays,
        branches,
        ident,
    })
}

/// The Fig 6 section of `paper.md`.
fn markdown_fig6(m: &mut String, fig6: &[[Sensitivity; 2]]) {
    let _ = writeln!(
        m,
        "## Figure 6: sensitivity functions\n\nThe magnitudes |S_o(e^jω)| (eq 26) and |T_cl(e^jω)| (eq 24) of UHPC and GPC at the three \
         tunings of Table 3, on [0, π] rad/sample, with the peaks M_S and M_T marked. The dashed curves are |S_o| with \
         the delay dropped from B·S, the convention that reproduces the paper's Table 3 (their maxima are its M_S \
         values, all below 1).\n\n| tuning | law | M_S | at ω (rad/sample) | M_T | at ω (rad/sample) | max, delay dropped |\n|---|---|---:|---:|---:|---:|---:|"
    );
    for ((ny, lambda), pair) in FIG6_TUNINGS.iter().zip(fig6) {
        for s in pair {
            let _ = writeln!(
                m,
                "| Ny = {ny}, λ = {lambda} | {} | {:.4} | {:.3} | {:.4} | {:.3} | {:.4} |",
                s.law.to_uppercase(),
                s.ms.0,
                s.ms.1,
                s.mt.0,
                s.mt.1,
                s.ms_without_delay
            );
        }
    }
    let _ = writeln!(
        m,
        "\nThe paper's Fig 6 is not precise about its frequency axis; the project plots ω in rad/sample on a linear \
         axis, where the peaks of |S_o| sit at the Nyquist frequency. With the delay kept, UHPC has the lower M_S at \
         Ny = 18 and 12, GPC at Ny = 6; the paper's reading (\"M_S is lower for GPC\") holds only for the dashed \
         curves.\n"
    );
    for ((ny, lambda), file) in FIG6_TUNINGS.iter().zip(FIG6_FILES) {
        let _ = writeln!(m, "![Fig 6: Ny = {ny}, λ = {lambda}]({file})\n");
    }
}

/// What each of Figs 7-11 shows and where the paper is vague, in the order of [`OVERLAYS`].
const OVERLAY_NOTES: [&str; 5] = [
    "UHPC at Ny = 15 with λ = 5, 15 and 25 on the standard reference (y_r = 1, 3, 5). The paper names neither the \
     fixed horizon nor the weightings other than λ = 25, which it reports as oscillating; Ny = 15 is the horizon of \
     its Figs 8-9, and λ = 5, 15 bracket Fig 9's weighting. As the paper reports, λ = 25 does not settle on the \
     middle branch (y_r = 3, last column); λ = 5 loses the reactor after the step to 5.",
    "UHPC at λ = 15 with Ny = 5, 10 and 15. The paper reports that only Ny = 15 tracks all three operating points but \
     does not give λ; the project uses Fig 9's λ = 15. As the paper reports, only Ny = 15 settles at all three \
     levels; the shorter horizons do not settle on the middle branch.",
    "UHPC (Ny = 15, λ = 15) against GMV (Ny = d = 1, λ = 15) through five operating points. The paper does not print \
     the levels; the reference steps through y_r = 1, 2, 3, 4, 5 every 120 s (2 and 3 on the unstable branch). \
     UHPC settles at every level, GMV not on the unstable branch.",
    "A parameter change of the CSTR at t = 244 s (Da = 0.0648, φ = 30, B = 6, β = 0.5), the controllers keeping their \
     nominal design. The paper does not give the tuning; with Fig 4's (Ny = 18, λ = 10) both laws lose the reactor \
     near y_r = 5, so the project uses Fig 3's (Ny = 6, λ = 4), under which both complete.",
    "A start from x(0) = (2, 2), Fig 3's tuning (the paper gives none). x1 = 2 is not a valid normalized \
     concentration; the scenarios widen the divergence range of x1 to admit the paper's initial state.",
];

/// The Figs 7-11 section of `paper.md`.
fn markdown_overlays(m: &mut String, overlays: &[Vec<Run>]) {
    let _ = writeln!(
        m,
        "## Figures 7-11: tunings and scenarios, overlaid\n\nEach figure overlays the runs the paper compares on one \
         set of axes (scenarios `scenarios/fig7.toml` … `fig11-gpc.toml`). A run whose plant leaves its physical \
         range stops there and says so in its legend. The last column of each table tells which runs settle at \
         each reference level (≈ 0) and which oscillate or drift there.\n"
    );
    for (((file, title), runs), note) in OVERLAYS.iter().zip(overlays).zip(OVERLAY_NOTES) {
        let _ = writeln!(
            m,
            "### {title}\n\n{note}\n\n| run | samples | outcome | largest abs(y − y_r) over the last {SETTLE_WINDOW} samples of each level |\n|---|---:|---|---|"
        );
        for r in runs {
            let outcome = r.diverged_at_s.map_or("completed".to_string(), |t| {
                format!("diverged at t = {t:.1} s")
            });
            let name = r.label.split(" (diverged").next().unwrap_or(&r.label);
            let settled: Vec<String> = settled_errors(&r.rows, SETTLE_WINDOW)
                .iter()
                .map(|(level, e)| format!("{level}: {e:.3}"))
                .collect();
            let _ = writeln!(
                m,
                "| {name} | {} | {outcome} | {} |",
                r.rows.len(),
                settled.join(", ")
            );
        }
        let _ = writeln!(m, "\n![{title}]({file})\n");
    }
}

/// The static curve section of `paper.md`.
fn markdown_static(m: &mut String, branches: &[Branch]) {
    let p = CstrParams::default();
    let _ = writeln!(
        m,
        "## The static curve (Fig 2)\n\nThe steady states of eq (37) at the nominal parameters (Da = {}, φ = {}, B = {}, \
         β = {}) for y from {} to {}, split where the stability of the equilibrium under the map at Ts = 0.3 s \
         changes:\n\n| branch | y from | y to | u from | u to |\n|---|---:|---:|---:|---:|",
        p.da, p.phi, p.b, p.beta, STATIC_Y_RANGE.0, STATIC_Y_RANGE.1
    );
    for b in branches {
        let (first, last) = (b.points[0], b.points[b.points.len() - 1]);
        let _ = writeln!(
            m,
            "| {} | {:.4} | {:.4} | {:.4} | {:.4} |",
            if b.stable { "stable" } else { "unstable" },
            first.1,
            last.1,
            first.0,
            last.0
        );
    }
    if let Some((lo, hi)) = hil_plant::unstable_branch(&p, hil_common::scenario::PAPER_TS) {
        let _ = writeln!(
            m,
            "\nThe unstable middle branch, located by bisection: y ∈ [{lo:.4}, {hi:.4}]. The table's branch ends are \
             grid points (0.01 apart) and share the point where the stability changes.\n"
        );
    }
    let ops: Vec<String> = OPERATING_POINTS
        .iter()
        .map(|&y| {
            let (u, _, stable) = operating_point(&p, y);
            format!(
                "y_r = {y} at u = {u:.4} ({})",
                if stable { "stable" } else { "unstable" }
            )
        })
        .collect();
    let _ = writeln!(
        m,
        "The standard reference's operating points, marked: {}.\n\n![The CSTR's static curve]({STATIC_FILE})\n",
        ops.join("; ")
    );
}

/// Tolerance on the one-step-ahead R² against the paper's: the data set (reference, noise
/// realisation, excitation) behind the paper's figure is not printed, so only the level of
/// fit is comparable, not its fourth decimal.
pub const IDENT_R2_TOLERANCE: f64 = 0.01;

/// The identification section of `paper.md`.
fn markdown_ident(m: &mut String, id: &Identification) {
    let r = &id.ours;
    let _ = writeln!(
        m,
        "## Identification (section 5)\n\nELS (na = 2, nb = 1, nc = 2, d = 1; forgetting 1, P(0) = 10⁴, two passes) on \
         the CSTR emulator with the experiment of `scenarios/identify.toml` (what `hil identify \
         scenarios/identify.toml` runs): a UHPC takes the reactor through y_r = 1, 3, 5 with a PRBS dither ±0.2 \
         and output noise σ² = 0.005; {} estimation samples, {} validation samples from a second run (next PRBS \
         seed, reference × 1.05). R² is eq (38) on the validation run.\n\n| | paper | ours |\n|---|---:|---:|",
        id.samples[0], id.samples[1]
    );
    let rows = [
        ("a1", printed::IDENT_A[1], r.a[1]),
        ("a2", printed::IDENT_A[2], r.a[2]),
        ("b0", printed::IDENT_B[0], r.b[0]),
        ("b1", printed::IDENT_B[1], r.b[1]),
        ("c1", printed::IDENT_C[1], r.c[1]),
        ("c2", printed::IDENT_C[2], r.c[2]),
    ];
    for (name, paper, ours) in rows {
        let _ = writeln!(m, "| {name} | {paper:.4} | {ours:.4} |");
    }
    let _ = writeln!(
        m,
        "| R², one step ahead | {:.4} | {:.4} |\n| R², free run | — | {:.4} |\n| R² of the paper's A, B, C on our validation run, one step ahead | — | {:.4} |",
        printed::IDENT_R2,
        r.r2_prediction,
        r.r2_simulation,
        id.paper_model_r2
    );
    let _ = writeln!(
        m,
        "\nReproduced: the one-step-ahead R², within {IDENT_R2_TOLERANCE} of the paper's (the data behind the \
         paper's figure are not printed, so only the level of fit compares, not its last digits). Not reproduced: \
         the coefficients. A linear second-order model of a nonlinear reactor taken across three operating points \
         depends on the data it is fitted on (which points, how long at each, the excitation), none of which the \
         paper prints; the paper's own model predicts our validation run one step ahead with the R² in the last \
         row. The free-run R² is far lower: no linear model reproduces the CSTR across its unstable branch without \
         feedback from y, so the paper's 0.9886 is, in all likelihood, a one-step-ahead figure too.\n\n\
         ![Identification: validation run]({IDENT_FILE})\n"
    );
}

/// The whole `paper.md`; `measured` is the per-law iteration time measured on this machine.
pub fn markdown(
    t3: &[Table3Row],
    t4: &[Table4Row],
    measured: &[(&str, f64)],
    t2: &Table2,
    extras: &Extras,
) -> String {
    let mut m = String::new();
    let _ = writeln!(
        m,
        "# The paper, regenerated\n\nEvery table and figure below was computed by `hil paper` from this project's own \
         design, analysis and simulator (scenarios `scenarios/fig*.toml`). Everything is deterministic except the \
         measured iteration times, which are labelled as such.\n"
    );
    let _ = writeln!(
        m,
        "## Table 3: M_S and M_T (eqs 24-30)\n\n| tuning | paper M_S | ours, paper's convention | true M_S | paper M_T | true M_T |\n|---|---:|---:|---:|---:|---:|"
    );
    for r in t3 {
        let _ = writeln!(
            m,
            "| {} Ny = {}, λ = {} | {:.4} | {:.4} | **{:.4}** | {:.4} | {:.4} |",
            r.law.to_uppercase(),
            r.ny,
            r.lambda,
            r.ms_paper,
            r.ms_without_delay,
            r.ms,
            r.mt_paper,
            r.mt
        );
    }
    let _ = writeln!(
        m,
        "\nThe paper's M_S values are eq (26) as printed, without the plant's delay q^−d in the B·S term: that \
         convention reproduces all six. With the delay kept (the loop that is simulated), the loop gain is strictly \
         proper and the Bode sensitivity integral forces |S_o| above 1 somewhere, hence the true M_S > 1.\n"
    );
    let _ = writeln!(
        m,
        "## Table 4: parameters and the cost of one iteration\n\n| law | paper: parameters | ours, as written | ours, effective | paper: runtime (MATLAB) | **measured here** (Rust, in process) |\n|---|---:|---:|---:|---:|---:|"
    );
    for r in t4 {
        let t = measured
            .iter()
            .find(|(l, _)| *l == r.law)
            .map_or("—".to_string(), |(_, s)| format!("{:.2} µs", s * 1e6));
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {:.2} µs | {t} |",
            r.law.to_uppercase(),
            r.parameters_paper,
            r.parameters,
            r.parameters_effective,
            r.runtime_paper_s * 1e6
        );
    }
    let _ = writeln!(
        m,
        "\nUHPC with Ny = 18, λ = 10, GPC Ny = Nu = 18, λ = 10, GMV λ = 15, PID with the project's default gains. \
         \"Effective\" leaves out R's Ny − 1 highest coefficients, which are analytically zero (HE − q^−d FJ = \
         q^(Ny−d)(BE − CJ)). The measured time is the mean of 20,000 iterations of the controller on this machine \
         at the moment `hil paper` ran: it is not deterministic.\n"
    );
    let _ = writeln!(
        m,
        "## Table 2: indices and variances with output noise (Fig 5)\n\nOver the noise seeds {:?} (the paper shows one realisation; its seed is unknown): the mean, and the range across seeds.\n\n| | paper GPC | ours GPC (min – max) | paper UHPC | ours UHPC (min – max) |\n|---|---:|---:|---:|---:|",
        t2.seeds
    );
    for (i, name) in TABLE_2_ROWS.iter().enumerate() {
        let (g, gl, gh) = t2.gpc[i];
        let (u, ul, uh) = t2.uhpc[i];
        let _ = writeln!(
            m,
            "| {name} | {} | {} ({} – {}) | {} | {} ({} – {}) |",
            sci(TABLE_2_GPC[i]),
            sci(g),
            sci(gl),
            sci(gh),
            sci(TABLE_2_UHPC[i]),
            sci(u),
            sci(ul),
            sci(uh)
        );
    }
    let _ = writeln!(
        m,
        "\nThe variances and IAE land near the paper's, and UHPC beats GPC on every row as the paper says; ISE, ISU \
         and TVC differ from the printed values by more than the spread across seeds. The paper does not say over \
         which interval or with which normalisation it computes its indices (the project's definitions are in the \
         README, \"Performance indices\"), so those rows are shown, not claimed as reproduced."
    );
    let _ = writeln!(m, "\n## Figures 3-5: reference tracking, UHPC and GPC\n");
    for (file, _, title) in FIGURES {
        let _ = writeln!(m, "![{title}]({file})\n");
    }
    markdown_fig6(&mut m, &extras.fig6);
    markdown_overlays(&mut m, &extras.overlays);
    markdown_static(&mut m, &extras.branches);
    markdown_ident(&mut m, &extras.ident);
    let _ = writeln!(
        m,
        "## Where this project departs from the paper, and why\n\n\
         - **M_S in Table 3** drops the delay (above); the report gives both, `ms` is the true one.\n\
         - **R's tail**: R has Ny − 1 analytically zero highest coefficients; the project trims them (below 1e-9 of \
         the largest), so UHPC uses 10 coefficients at every horizon, not 27.\n\
         - **The control law's u(k−1)**: the incremental law R Δu(k) = T y_r(k+d) − S y(k) is applied to the \
         input the plant really applied (after limits and the watchdog), not to the law's own last output.\n\
         - **Tunings the paper does not print** (the PID gains, the GMV weighting of Fig 9) are the project's own, \
         named in the scenarios.\n\
         - **Figs 7-11**: the tunings and levels the paper leaves out are chosen as stated under each figure \
         (Fig 10 runs at Fig 3's tuning, under which both laws survive the parameter change).\n\
         - **Eq (37)'s u(k)** is read as u(k − 1) (the paper's own identified model has d = 1).\n\
         - **The identification** reproduces the paper's level of fit, not its coefficients (above).\n"
    );
    m
}

/// `text` escaped for HTML, with the Markdown it uses inline: `code` and **strong** (a
/// backtick or a `**` without its closing one stays as it is).
pub fn inline_html(text: &str) -> String {
    let esc = text
        .replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;");
    let mut out = String::with_capacity(esc.len());
    let mut rest = esc.as_str();
    while let Some(i) = rest.find(['`', '*']) {
        let (before, from) = rest.split_at(i);
        out.push_str(before);
        let (mark, tag) = if from.starts_with('`') {
            ("`", "code")
        } else if from.starts_with("**") {
            ("**", "strong")
        } else {
            out.push('*');
            rest = &from[1..];
            continue;
        };
        let body = &from[mark.len()..];
        match body.find(mark) {
            Some(j) if j > 0 => {
                let _ = write!(out, "<{tag}>{}</{tag}>", &body[..j]);
                rest = &body[j + mark.len()..];
            }
            _ => {
                out.push_str(mark);
                rest = body;
            }
        }
    }
    out.push_str(rest);
    out
}

/// A self-contained HTML page: the Markdown's tables as HTML (the row above `|---|` as
/// header cells), its inline code and bold as `<code>` and `<strong>`, the SVGs inlined.
pub fn html(md: &str, dir: &Path) -> anyhow::Result<String> {
    let mut h = String::from(
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>The paper, regenerated</title>\
         <style>body{font-family:sans-serif;max-width:60em;margin:auto}table{border-collapse:collapse}\
         td,th{border:1px solid #999;padding:2px 6px;text-align:right}th{background:#eee}\
         code{font-size:90%;background:#f4f4f4;padding:0 2px}</style></head><body>\n",
    );
    let mut in_table = false;
    let mut lines = md.lines().peekable();
    while let Some(line) = lines.next() {
        if line.starts_with('|') {
            if line.starts_with("|---") {
                continue;
            }
            if !in_table {
                h.push_str("<table>\n");
                in_table = true;
            }
            let cell = if lines.peek().is_some_and(|l| l.starts_with("|---")) {
                "th"
            } else {
                "td"
            };
            let cells: Vec<String> = line
                .trim()
                .trim_matches('|')
                .split('|')
                .map(|c| inline_html(c.trim()))
                .collect();
            let _ = writeln!(
                h,
                "<tr><{cell}>{}</{cell}></tr>",
                cells.join(&format!("</{cell}><{cell}>"))
            );
            continue;
        }
        if in_table {
            h.push_str("</table>\n");
            in_table = false;
        }
        if let Some(t) = line.strip_prefix("## ") {
            let _ = writeln!(h, "<h2>{}</h2>", inline_html(t));
        } else if let Some(t) = line.strip_prefix("### ") {
            let _ = writeln!(h, "<h3>{}</h3>", inline_html(t));
        } else if let Some(t) = line.strip_prefix("# ") {
            let _ = writeln!(h, "<h1>{}</h1>", inline_html(t));
        } else if let Some(rest) = line.strip_prefix("![") {
            let file = rest.split("](").nth(1).unwrap_or("").trim_end_matches(')');
            let svg = std::fs::read_to_string(dir.join(file))
                .with_context(|| format!("{}", dir.join(file).display()))?;
            let _ = writeln!(h, "<figure>{svg}</figure>");
        } else if !line.trim().is_empty() {
            let _ = writeln!(h, "<p>{}</p>", inline_html(line));
        }
    }
    if in_table {
        h.push_str("</table>\n");
    }
    h.push_str("</body></html>\n");
    Ok(h)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fig7_control_axis_spans_the_runs_that_completed() {
        let all = overlay_runs().unwrap();
        let fig7 = &all[0];
        let diverged = fig7.iter().filter(|r| r.diverged_at_s.is_some()).count();
        assert_eq!(diverged, 1, "λ = 5 loses the reactor");
        let [y, u] = trajectory_panels(fig7);
        assert_eq!(y.y_bounds, None, "the output axis shows every run");
        let (lo, hi) = u.y_bounds.expect("the control axis is bounded");
        for r in fig7.iter().filter(|r| r.diverged_at_s.is_none()) {
            for p in &r.rows {
                assert!(
                    (lo..=hi).contains(&p.u),
                    "{}: u = {} off {lo}..{hi}",
                    r.label,
                    p.u
                );
            }
        }
        // The completed runs fill the axis instead of a tenth of it (it spanned ±40).
        assert!(hi - lo < 10.0, "{lo}..{hi}");
        // Figs 8-11: no run diverged, every axis spans its curves.
        for runs in &all[1..] {
            if runs.iter().all(|r| r.diverged_at_s.is_none()) {
                assert_eq!(trajectory_panels(runs)[1].y_bounds, None);
            }
        }
    }

    #[test]
    fn html_has_header_cells_code_and_no_backticks() {
        let dir = std::env::temp_dir().join(format!("hil-paper-html-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let md = "# T\n\nRun `hil paper` **now** <here> & *there*.\n\n| a | `b` |\n|---|---:|\n| 1 | 2 |\n\n## `x` y\n";
        let h = html(md, &dir).unwrap();
        assert!(
            h.contains(
                "<p>Run <code>hil paper</code> <strong>now</strong> &lt;here&gt; &amp; *there*.</p>"
            ),
            "{h}"
        );
        assert!(
            h.contains("<tr><th>a</th><th><code>b</code></th></tr>"),
            "{h}"
        );
        assert!(h.contains("<tr><td>1</td><td>2</td></tr>"), "{h}");
        assert!(h.contains("<h2><code>x</code> y</h2>"), "{h}");
        assert!(!h.contains('`'), "{h}");
        assert_eq!(inline_html("a ` b"), "a ` b");
        assert_eq!(inline_html("``"), "``");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
