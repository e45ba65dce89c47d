//! `hil identify --live`: the excitation experiment on the live stack, then the fit.

use hil_tests::{StackDir, bin, workspace};
use std::process::Command;

#[test]
fn identification_on_the_live_stack_validates_and_feeds_the_design() {
    let case = StackDir::new("i", "live");
    let out = case.dir.join("ident");
    let o = Command::new(bin("hil"))
        .args([
            "identify",
            workspace()
                .join("scenarios/identify.toml")
                .to_str()
                .unwrap(),
            "--live",
            // The first 900 ticks: the steps to 1 and 3, not the one to 5 at tick 933. At
            // 5.25 (the validation run's reference × 1.05) the dithered loop is near its
            // margin: u swings over ±3, and a few held commands on a stalling host set it
            // oscillating until the CSTR leaves its range (6 of 16 live runs of the whole
            // scenario at ×100 and ×30 on 2026-12-17; the offline run stays in range).
            "--samples",
            "900",
            "--time-scale",
            "100",
            "--stack",
            case.stack(),
            "--out",
            out.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    // In a pipe: the usual lines, no progress line (tests/tests/it/watch.rs has the terminal).
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        !stdout.contains("ticks ·"),
        "a progress line in a pipe: {stdout}"
    );
    // Both runs are real stack runs with their reports.
    for run in ["estimation", "validation"] {
        assert!(out.join(run).join("report.json").is_file(), "{run} report");
    }
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("identify.json")).unwrap()).unwrap();
    assert!(rep["r2_prediction"].as_f64().unwrap() >= 0.95, "{rep}");
    // Each run's misses and bad samples are accounted for, against the run's own report,
    // and a run with more than 0.5 % faulty ticks is warned about.
    let runs = rep["runs"].as_array().expect("identify.json runs");
    assert_eq!(runs.len(), 2, "{rep}");
    for (r, name) in runs.iter().zip(["estimation", "validation"]) {
        assert_eq!(r["run"], name);
        let report: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(out.join(name).join("report.json")).unwrap(),
        )
        .unwrap();
        for key in [
            "deadline_misses",
            "bad_quality_samples",
            "lost_samples",
            "expected_samples",
        ] {
            assert_eq!(r[key], report[key], "{name}.{key}");
        }
        let faulty = (report["deadline_misses"].as_u64().unwrap()
            + report["bad_quality_samples"].as_u64().unwrap()) as f64
            / report["expected_samples"].as_f64().unwrap();
        let warned = rep["warnings"]
            .as_array()
            .unwrap()
            .iter()
            .any(|w| w.as_str().unwrap().contains(&format!("the {name} run had")));
        assert_eq!(warned, faulty > 0.005, "{name}: {rep}");
    }
    let md = std::fs::read_to_string(out.join("identify.md")).unwrap();
    assert!(
        md.contains("| live run | ticks | deadline misses |"),
        "{md}"
    );
    let d = Command::new(bin("hil"))
        .args([
            "design",
            "--json",
            "--law",
            "uhpc",
            "--ny",
            "18",
            "--lambda",
            "10",
            "--model",
            out.join("model.toml").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&d.stdout).unwrap();
    assert_eq!(v["stable"], true);
}
