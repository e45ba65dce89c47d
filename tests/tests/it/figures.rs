//! The figures a new user opens (issue #26): every legend under its axes, clear of the data
//! (`hil_tests::svg`), no pure #00FF00, sample numbers labelled as integers, no Markdown
//! backticks in a title, `paper.html` with header cells and code; Fig 7's control axis
//! spanning the runs that completed. Each figure comes from the binaries: `hil paper`,
//! `hil simulate`, a lockstep `hil run`, `hil identify`, `hil soak`.

use std::path::Path;
use std::process::Command;

use hil_tests::{StackDir, bin, svg, workspace};

fn hil(args: &[&str], out: &Path) {
    let o = Command::new(bin("hil"))
        .args(args)
        .arg("--out")
        .arg(out)
        .current_dir(workspace())
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "hil {args:?}: {}\n{}",
        o.status,
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The checks every figure passes: no data under a legend, no #00FF00; returns its text.
fn clear_figure(path: &Path) -> String {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let frames = svg::legend_frames(&text);
    assert!(!frames.is_empty(), "{}: no legend", path.display());
    let covered = svg::covered_points(&text);
    assert!(
        covered.is_empty(),
        "{}: {} data points under a legend, e.g. {:?}",
        path.display(),
        covered.len(),
        &covered[..covered.len().min(3)]
    );
    assert!(
        !text.to_ascii_uppercase().contains("#00FF00"),
        "{}: pure #00FF00",
        path.display()
    );
    text
}

#[test]
fn paper_figures_keep_their_legends_off_the_data_and_paper_html_is_html() {
    let case = StackDir::new("fg", "paper");
    hil(&["paper", "--seeds", "1"], &case.dir);
    let mut n = 0;
    for e in std::fs::read_dir(&case.dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "svg") {
            clear_figure(&p);
            n += 1;
        }
    }
    assert_eq!(n, 16, "every figure of hil paper");
    // Fig 7: the diverging λ = 5 run is cut at the control axis and says so; the axis
    // spans the runs that completed (it spanned ±40, the others looked flat).
    let fig7 = std::fs::read_to_string(case.dir.join("fig7.svg")).unwrap();
    let texts = svg::texts(&fig7);
    assert!(
        texts
            .iter()
            .any(|t| t.starts_with("u, UHPC Ny = 15, λ = 5") && t.contains("cut at the axis")),
        "{texts:?}"
    );
    let ticks: Vec<f64> = texts.iter().filter_map(|t| t.parse().ok()).collect();
    assert!(
        !ticks.iter().any(|v| *v == -30.0 || *v == -20.0),
        "the control axis still spans the divergence: {ticks:?}"
    );
    // paper.html: the Markdown's header rows as <th>, its `code` as <code>, no backtick.
    let html = std::fs::read_to_string(case.dir.join("paper.html")).unwrap();
    assert!(html.contains("<tr><th>tuning</th>"), "no header cells");
    assert!(html.contains("<code>scenarios/identify.toml</code>"));
    assert!(!html.contains('`'), "a backtick printed literally");
}

#[test]
fn run_simulate_and_identify_figures_keep_their_legends_off_the_data() {
    let case = StackDir::new("fg", "runs");
    let sc = case.fig4_scenario(400, "");
    let sim = case.dir.join("sim");
    hil(&["simulate", sc.to_str().unwrap()], &sim);
    clear_figure(&sim.join("trajectory.svg"));
    let run = case.dir.join("run");
    hil(
        &[
            "run",
            sc.to_str().unwrap(),
            "--lockstep",
            "--stack",
            case.stack(),
        ],
        &run,
    );
    for f in ["trajectory.svg", "latency.svg"] {
        clear_figure(&run.join(f));
    }
    // fit.svg: sample numbers as integers ("200", never "200.0").
    let id = case.dir.join("identify");
    hil(&["identify", "scenarios/identify.toml"], &id);
    let fit = clear_figure(&id.join("fit.svg"));
    let labels = svg::texts(&fit);
    assert!(labels.iter().any(|t| t == "sample k"), "{labels:?}");
    assert!(
        !labels.iter().any(|t| t.ends_with(".0")),
        "a label with a needless .0: {labels:?}"
    );
}

#[test]
fn soak_figure_has_a_plain_title_and_its_legend_off_the_data() {
    let case = StackDir::new("fg", "soak");
    let out = case.dir.join("soak");
    hil(
        &[
            "soak",
            "scenarios/demo.toml",
            "--duration",
            "3s",
            "--stack",
            case.stack(),
        ],
        &out,
    );
    let text = clear_figure(&out.join("soak.svg"));
    let title = &svg::texts(&text)[0];
    assert!(
        title.starts_with("soak of scenarios/demo.toml: stack ") && !title.contains('`'),
        "{title}"
    );
}
