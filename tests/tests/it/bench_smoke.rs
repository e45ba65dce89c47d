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

#[test]
fn watch_alternates_runs_with_and_without_watchers_and_counts_them() {
    let s = Scratch::new("watch");
    let sc = fig4();
    let out = Command::new(hil())
        .args(["bench", "watch", "--runs", "1", "--duration", "3s"])
        .args(["--time-scale", "100", "--scenario", sc.to_str().unwrap()])
        .arg("--out")
        .arg(&s.0)
        .output()
        .expect("hil runs");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "hil bench watch: {}\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    // In a pipe: the run lines and the table, no progress line.
    assert!(
        !stdout.contains("ticks ·"),
        "a progress line in a pipe: {stdout}"
    );
    assert!(
        stdout.contains("run 1/2 without") && stdout.contains("run 2/2 with"),
        "{stdout}"
    );
    for figure in [
        "sensor→command p50",
        "sensor→command p99",
        "tick lateness p99",
    ] {
        assert!(stdout.contains(figure), "{figure}: {stdout}");
    }
    let r = json(&s.0.join("watch.json"));
    assert_eq!(r["samples_per_run"], 1000, "3 s at 3 ms");
    let runs = r["runs"].as_array().unwrap();
    let kinds: Vec<&str> = runs.iter().map(|x| x["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds, ["without", "with"]);
    for x in runs {
        // Every tick of every run is accounted for in its report.
        let f = &x["figures"];
        assert_eq!(
            f["samples"].as_u64().unwrap() + f["lost_samples"].as_u64().unwrap(),
            1000,
            "{x}"
        );
        assert!(f["s2c_p99_us"].as_f64().unwrap() >= f["s2c_p50_us"].as_f64().unwrap());
        let dir = Path::new(x["dir"].as_str().unwrap());
        assert!(dir.join("report.json").is_file(), "{x}");
        assert!(!dir.join("samples.bin").exists(), "not pruned: {x}");
    }
    let (without, with) = (&runs[0], &runs[1]);
    assert!(without["top"].is_null() && without["scrapes"].is_null());
    // The watched run had its hil top drawing for the whole run and quitting on q, and the
    // metrics endpoint answered scrapes.
    assert_eq!(with["top"]["exit_code"], 0, "{with}");
    assert!(
        with["top"]["drawn_bytes"].as_u64().unwrap() > 1000,
        "{with}"
    );
    assert!(with["scrapes"]["ok"].as_u64().unwrap() >= 1, "{with}");
    let cmp = r["comparison"].as_array().unwrap();
    assert_eq!(cmp.len(), 4);
    // One run of each kind: no spread, the difference is the two runs' own.
    let d = cmp[0]["difference"].as_f64().unwrap();
    let expect = with["figures"]["s2c_p50_us"].as_f64().unwrap()
        - without["figures"]["s2c_p50_us"].as_f64().unwrap();
    assert!((d - expect).abs() < 1e-9, "{d} vs {expect}");
    assert_eq!(cmp[0]["noise"], 0.0);
}
