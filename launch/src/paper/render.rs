//! `paper.md`, the figures and a self-contained `paper.html` from [`super::tables`].

use std::fmt::Write as _;
use std::path::Path;

use anyhow::Context;
use hil_common::Scenario;

use super::printed::{TABLE_2_GPC, TABLE_2_ROWS, TABLE_2_UHPC};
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

fn sci(x: f64) -> String {
    if x == 0.0 || (1e-2..1e3).contains(&x.abs()) {
        format!("{x:.4}")
    } else {
        format!("{x:.4e}")
    }
}

/// The whole `paper.md`; `measured` is the per-law iteration time measured on this machine.
pub fn markdown(
    t3: &[Table3Row],
    t4: &[Table4Row],
    measured: &[(&str, f64)],
    t2: &Table2,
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
         - **Not regenerated yet**: the sensitivity plots (Figs 6), the static curve, Figs 7-11 and the \
         identification against the paper's A, B, C and R²; `hil design`, `hil simulate` and `hil identify` \
         produce each of them one at a time.\n"
    );
    m
}

/// A self-contained HTML page: the Markdown's tables as HTML, the SVGs inlined.
pub fn html(md: &str, dir: &Path) -> anyhow::Result<String> {
    let mut h = String::from(
        "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>The paper, regenerated</title>\
         <style>body{font-family:sans-serif;max-width:60em;margin:auto}table{border-collapse:collapse}\
         td,th{border:1px solid #999;padding:2px 6px;text-align:right}</style></head><body>\n",
    );
    let mut in_table = false;
    for line in md.lines() {
        let esc = line
            .replace('&', "&amp;")
            .replace('<', "&lt;")
            .replace('>', "&gt;")
            .replace("**", "");
        if line.starts_with('|') {
            if line.starts_with("|---") {
                continue;
            }
            if !in_table {
                h.push_str("<table>\n");
                in_table = true;
            }
            let cells: Vec<&str> = esc.trim_matches('|').split('|').map(str::trim).collect();
            let _ = writeln!(h, "<tr><td>{}</td></tr>", cells.join("</td><td>"));
            continue;
        }
        if in_table {
            h.push_str("</table>\n");
            in_table = false;
        }
        if let Some(t) = line.strip_prefix("## ") {
            let _ = writeln!(h, "<h2>{t}</h2>");
        } else if let Some(t) = line.strip_prefix("# ") {
            let _ = writeln!(h, "<h1>{t}</h1>");
        } else if let Some(rest) = line.strip_prefix("![") {
            let file = rest.split("](").nth(1).unwrap_or("").trim_end_matches(')');
            let svg = std::fs::read_to_string(dir.join(file))
                .with_context(|| format!("{}", dir.join(file).display()))?;
            let _ = writeln!(h, "<figure>{svg}</figure>");
        } else if !line.trim().is_empty() {
            let _ = writeln!(h, "<p>{esc}</p>");
        }
    }
    if in_table {
        h.push_str("</table>\n");
    }
    h.push_str("</body></html>\n");
    Ok(h)
}
