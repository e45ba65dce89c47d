//! Smoke test of `hil bench`: every mode of `hil bench loop` and one step of each period of
//! `hil bench scale` run for a few iterations and produce numbers. No timing is asserted
//! (the suite runs on shared machines); the figures themselves are in BENCHMARKS.md.
//!
//! Binaries are taken from the target directory of this test executable, as in
//! `live_stack.rs` (`cargo test --workspace` builds them; with `-p hil-tests` alone, run
//! `cargo build --bins` in the same profile first).

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn hil() -> PathBuf {
    hil_tests::bin("hil")
}

fn fig4() -> PathBuf {
    let ws = Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap();
    let main = ws.join("scenarios/fig4.toml");
    if main.is_file() {
        main
    } else {
        ws.join("tests/data/fig4.toml")
    }
}

/// A scratch directory removed when the test passes.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Self {
        let d = std::env::temp_dir().join(format!("hil-bench-smoke-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        Self(d)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

fn run(args: &[&str]) {
    let out = Command::new(hil()).args(args).output().expect("hil runs");
    assert!(
        out.status.success(),
        "hil {} failed ({}):\nstdout:\n{}\nstderr:\n{}",
        args.join(" "),
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn json(p: &Path) -> Value {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).unwrap()
}

/// The /dev/shm files and iceoryx2 root paths of the stacks of bench run `run_id`
/// (stacks `<run_id>_<mode>`, prefix `hil_<run_id>_<mode>_`).
fn leftovers(run_id: &str) -> Vec<String> {
    let mut left = Vec::new();
    for dir in ["/dev/shm", "/tmp/hil-iox"] {
        if let Ok(entries) = std::fs::read_dir(dir) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                if name.starts_with(&format!("{run_id}_"))
                    || name.starts_with(&format!("hil_{run_id}_"))
                {
                    left.push(format!("{dir}/{name}"));
                }
            }
        }
    }
    left
}

#[test]
fn every_loop_mode_produces_numbers() {
    let s = Scratch::new("loop");
    let out = s.0.to_str().unwrap();
    let sc = fig4();
    run(&[
        "bench",
        "loop",
        "--warmup",
        "20",
        "--iterations",
        "50",
        "--periodic",
        "20",
        "--period-us",
        "500",
        "--scenario",
        sc.to_str().unwrap(),
        "--out",
        out,
    ]);
    let r = json(&s.0.join("loop.json"));
    let modes = r["modes"].as_array().unwrap();
    let names: Vec<&str> = modes.iter().map(|m| m["mode"].as_str().unwrap()).collect();
    for want in [
        "iox-stack",
        "iox-stack-busy",
        "iox-bare",
        "iox-bare-listener",
        "iox-semaphore",
        "futex",
        "udp-blocking",
        "udp-spin",
        "uds-blocking",
        "uds-spin",
    ] {
        assert!(names.contains(&want), "{want} missing from {names:?}");
    }
    for m in modes {
        let phases = m["phases"].as_array().unwrap();
        assert_eq!(phases.len(), 2);
        for (p, count) in phases.iter().zip([50, 20]) {
            let rtt = &p["rtt_us"];
            assert_eq!(rtt["count"].as_u64(), Some(count), "{m}");
            let p50 = rtt["p50"].as_f64().unwrap();
            let max = rtt["max"].as_f64().unwrap();
            assert!(p50 > 0.0 && max >= p50, "{m}");
            assert!(p["ratio_p99"].as_f64().unwrap() > 0.0, "{m}");
        }
    }
    assert_eq!(r["stack_overhead"].as_array().unwrap().len(), 2);
    let csv = std::fs::read_to_string(s.0.join("loop.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * modes.len());
    let left = leftovers(r["run_id"].as_str().unwrap());
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn scale_produces_numbers_for_both_periods() {
    let s = Scratch::new("scale");
    let out = s.0.to_str().unwrap();
    let sc = fig4();
    run(&[
        "bench",
        "scale",
        "--scenario",
        sc.to_str().unwrap(),
        "--fast-stacks",
        "1",
        "--fast-samples",
        "1000",
        "--slow-stacks",
        "1",
        "--slow-samples",
        "10",
        "--out",
        out,
    ]);
    let r = json(&s.0.join("scale.json"));
    let steps = r["steps"].as_array().unwrap();
    assert_eq!(steps.len(), 2, "{r}");
    for st in steps {
        let row = &st["rows"][0];
        assert!(row["samples"].as_u64().unwrap() > 0, "{st}");
        assert!(row["cpu_ms"].as_f64().unwrap() > 0.0, "{st}");
        let procs = row["processes"].as_array().unwrap();
        assert!(
            procs.len() >= 4,
            "hil run and its three processes: {procs:?}"
        );
        assert!(procs.iter().all(|p| p["rss_kib"].as_u64().unwrap() > 0));
        assert!(row["shm_files"].as_u64().unwrap() > 0, "{row}");
    }
}
