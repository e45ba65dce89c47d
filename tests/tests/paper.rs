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
    for f in ["paper.md", "fig3-uhpc.svg", "fig4-gpc.svg", "fig5-uhpc.svg"] {
        let x = std::fs::read_to_string(a.join(f)).unwrap();
        let y = std::fs::read_to_string(b.join(f)).unwrap();
        assert!(stable(&x) == stable(&y), "{f} differs between two runs");
    }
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
    let check = r#"
import sys, xml.etree.ElementTree as ET
ns = "{http://www.w3.org/2000/svg}"
for f in sys.argv[1:]:
    t = ET.parse(f)
    texts = [(e.text or "").strip() for e in t.iter(ns + "text")]
    assert len(list(t.iter(ns + "polyline"))) >= 3, f
    for series in ["y_r (reference)", "y (output)", "u (control)"]:
        assert series in texts, (f, series)
print("ok")
"#;
    let svgs: Vec<String> = std::fs::read_dir(&a)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "svg"))
        .map(|p| p.display().to_string())
        .collect();
    assert_eq!(svgs.len(), 6);
    let o = Command::new("python3")
        .args(["-c", check])
        .args(&svgs)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let html = std::fs::read_to_string(a.join("paper.html")).unwrap();
    assert_eq!(html.matches("<svg").count(), 6, "every figure inlined");
    let o = Command::new(bin("hil"))
        .args(["paper", "--seeds", "0", "--out"])
        .arg(&a)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--seeds 0"));
}
