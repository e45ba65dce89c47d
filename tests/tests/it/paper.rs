//! `hil paper`: the tables and figures, deterministic apart from the measured times, and
//! the SVGs read by an independent XML parser (Python's ElementTree).

use std::process::Command;

use hil_tests::{StackDir, bin};

fn paper(dir: &std::path::Path) -> std::process::Output {
    Command::new(bin("hil"))
        .args(["paper", "--seeds", "3", "--out"])
        .arg(dir)
        .output()
        .unwrap()
}

/// The file without the measured column of Table 4 (the only varying numbers).
fn stable(text: &str) -> String {
    text.lines()
        .map(|l| {
            if l.contains(" µs |") {
                l.rsplitn(3, '|').nth(2).unwrap_or(l).to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

#[test]
fn the_paper_is_regenerated_identically_and_its_figures_have_their_series() {
    let case = StackDir::new("p", "paper");
    let (a, b) = (case.dir.join("a"), case.dir.join("b"));
    for d in [&a, &b] {
        let o = paper(d);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    }
    let md = std::fs::read_to_string(a.join("paper.md")).unwrap();
    let x = std::fs::read_to_string(b.join("paper.md")).unwrap();
    assert!(
        stable(&md) == stable(&x),
        "paper.md differs between two runs"
    );
    // Table 3 with the paper's convention, to the four decimals printed.
    for (law, ny, ms) in [
        ("GPC", 6, "0.8039"),
        ("UHPC", 6, "0.7928"),
        ("GPC", 18, "0.6667"),
        ("UHPC", 18, "0.7192"),
        ("GPC", 12, "0.6928"),
        ("UHPC", 12, "0.7417"),
    ] {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| {law} Ny = {ny},")))
            .unwrap_or_else(|| panic!("no Table 3 row {law} {ny}"));
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        assert_eq!(cells[2], ms, "{row}");
        assert_eq!(cells[3], ms, "ours with the paper's convention: {row}");
    }
    // Table 4: the paper's counts exactly.
    for (law, n) in [("UHPC", 27), ("GPC", 24), ("GMV", 10), ("PID", 8)] {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| {law} | ")))
            .unwrap();
        let cells: Vec<&str> = row.split('|').map(str::trim).collect();
        assert_eq!(cells[2], n.to_string(), "{row}");
        assert_eq!(cells[3], n.to_string(), "{row}");
    }
    // Every figure, parsed by an independent XML reader, with the series it must show (each
    // legend entry is a <text>; a prefix, where the label carries a computed value).
    let trajectory = r#"["y_r (reference)", "y (output)", "u (control)"]"#;
    let fig6 = |ny: usize| {
        let ms = |law: &str| {
            md.lines()
                .find(|l| l.starts_with(&format!("| {law} Ny = {ny},")))
                .map(|l| {
                    l.split('|')
                        .map(str::trim)
                        .nth(4)
                        .unwrap()
                        .replace("**", "")
                })
                .unwrap()
        };
        // The marked peak is Table 3's true M_S.
        format!(
            r#"["UHPC |S_o|", "GPC |S_o|", "UHPC |S_o|, delay dropped", "GPC |S_o|, delay dropped",
               "UHPC M_S = {}", "GPC M_S = {}", "UHPC |T_cl|", "GPC |T_cl|", "UHPC M_T = ", "GPC M_T = "]"#,
            ms("UHPC"),
            ms("GPC")
        )
    };
    let overlay = |runs: &[&str]| {
        let mut v = vec!["\"y_r (reference)\"".to_string()];
        for r in runs {
            v.push(format!("\"y, {r}\""));
            v.push(format!("\"u, {r}\""));
        }
        format!("[{}]", v.join(", "))
    };
    let expected: Vec<(&str, String)> = vec![
        ("fig3-uhpc.svg", trajectory.into()),
        ("fig3-gpc.svg", trajectory.into()),
        ("fig4-uhpc.svg", trajectory.into()),
        ("fig4-gpc.svg", trajectory.into()),
        ("fig5-uhpc.svg", trajectory.into()),
        ("fig5-gpc.svg", trajectory.into()),
        ("fig6-ny6.svg", fig6(6)),
        ("fig6-ny18.svg", fig6(18)),
        ("fig6-ny12.svg", fig6(12)),
        (
            "fig7.svg",
            overlay(&[
                "UHPC Ny = 15, λ = 5",
                "UHPC Ny = 15, λ = 15",
                "UHPC Ny = 15, λ = 25",
            ]),
        ),
        (
            "fig8.svg",
            overlay(&[
                "UHPC Ny = 5, λ = 15",
                "UHPC Ny = 10, λ = 15",
                "UHPC Ny = 15, λ = 15",
            ]),
        ),
        ("fig9.svg", overlay(&["UHPC Ny = 15, λ = 15", "GMV λ = 15"])),
        ("fig10.svg", overlay(&["UHPC Ny = 6, λ = 4", "GPC Ny = 6, λ = 4"])),
        ("fig11.svg", overlay(&["UHPC Ny = 6, λ = 4", "GPC Ny = 6, λ = 4"])),
        (
            "static-curve.svg",
            r#"["stable branch 1 (lower)", "unstable branch (y ≈ 1.71 to 3.81)",
               "stable branch 2 (upper)", "operating points y_r = 1, 3, 5"]"#
                .into(),
        ),
        (
            "identification.svg",
            r#"["y (measured)", "ours, one step ahead (R² = ", "the paper's model, one step ahead (R² = "]"#
                .into(),
        ),
    ];
    let check = r#"
import sys, json, xml.etree.ElementTree as ET
ns = "{http://www.w3.org/2000/svg}"
for f, want in json.loads(sys.argv[1]):
    t = ET.parse(f)
    texts = [(e.text or "").strip() for e in t.iter(ns + "text")]
    lines = len(list(t.iter(ns + "polyline"))) + len(list(t.iter(ns + "path")))
    assert lines >= 2, (f, lines)
    for series in want:
        assert any(x.startswith(series) for x in texts), (f, series, texts)
print("ok")
"#;
    let svgs: Vec<String> = std::fs::read_dir(&a)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "svg"))
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(svgs.len(), expected.len(), "{svgs:?}");
    let arg: Vec<String> = expected
        .iter()
        .map(|(f, want)| {
            let path = a.join(f);
            let x = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{f}: {e}"));
            let y = std::fs::read_to_string(b.join(f)).unwrap();
            assert!(x == y, "{f} differs between two runs");
            format!(
                "[{}, {want}]",
                serde_json::to_string(&path.display().to_string()).unwrap()
            )
        })
        .collect();
    let o = Command::new("python3")
        .args(["-c", check, &format!("[{}]", arg.join(", "))])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    let html = std::fs::read_to_string(a.join("paper.html")).unwrap();
    assert_eq!(
        html.matches("<svg").count(),
        expected.len(),
        "every figure inlined"
    );
    identification_and_settling(&md);
    let o = Command::new(bin("hil"))
        .args(["paper", "--seeds", "0", "--out"])
        .arg(&a)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--seeds 0"));
}

/// The cells of the `paper.md` table row that starts with `head`.
fn row<'a>(md: &'a str, head: &str) -> Vec<&'a str> {
    md.lines()
        .find(|l| l.starts_with(head))
        .unwrap_or_else(|| panic!("no row {head}"))
        .split('|')
        .map(str::trim)
        .collect()
}

/// The identification next to the printed values, and the settling the text claims for
/// Figs 7-9.
fn identification_and_settling(md: &str) {
    // The paper's column is the printed model.
    for (name, printed) in [
        ("a1", "-1.8419"),
        ("a2", "0.8422"),
        ("b0", "0.0900"),
        ("b1", "-0.0888"),
        ("c1", "-0.0681"),
        ("c2", "-0.0401"),
    ] {
        assert_eq!(row(md, &format!("| {name} |"))[2], printed);
    }
    // Reproduced: the one-step-ahead R² within 0.01 of the paper's 0.9886. The paper does
    // not print its data (reference, noise realisation, excitation), so only the level of
    // fit compares: 0.01 is the spread of one-step R² between models and data sets of this
    // experiment (ours 0.9938, the paper's model on our validation run 0.9911).
    let r2 = row(md, "| R², one step ahead |");
    assert_eq!(r2[2], "0.9886");
    let ours: f64 = r2[3].parse().unwrap();
    assert!((ours - 0.9886).abs() < 0.01, "R² = {ours}");
    // Fig 8 (the paper): only Ny = 15 settles at all three levels; Fig 7: λ = 25 does not
    // settle on the middle branch; Fig 9: UHPC settles everywhere, GMV not at 2 and 3.
    let settled = |head: &str, nth: usize| -> Vec<f64> {
        let cells = md
            .lines()
            .filter(|l| l.starts_with(head))
            .nth(nth)
            .unwrap_or_else(|| panic!("no row {head} #{nth}"))
            .split('|')
            .map(str::trim)
            .collect::<Vec<_>>();
        cells[4]
            .split(", ")
            .map(|c| c.split(": ").nth(1).unwrap().parse().unwrap())
            .collect()
    };
    let all_settled = |v: &[f64]| v.iter().all(|e| *e < 0.01);
    // "UHPC Ny = 15, λ = 15" appears in Figs 7, 8 and 9, in that order.
    for nth in 0..3 {
        assert!(all_settled(&settled("| UHPC Ny = 15, λ = 15 |", nth)));
    }
    assert!(!all_settled(&settled("| UHPC Ny = 5, λ = 15 |", 0)));
    assert!(!all_settled(&settled("| UHPC Ny = 10, λ = 15 |", 0)));
    let l25 = settled("| UHPC Ny = 15, λ = 25 |", 0);
    assert!(l25[1] > 0.1 && l25[0] < 0.01 && l25[2] < 0.01, "{l25:?}");
    let gmv = settled("| GMV λ = 15 |", 0);
    assert!(gmv[1] > 0.1 && gmv[2] > 0.1, "{gmv:?}");
}
