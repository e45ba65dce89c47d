//! `hil run --floor 2s`: the host's own timer floor, measured right before the run with the
//! plant's real-time settings, and recorded in `report.json` as `host_floor_us`, so that a
//! reader sees at once whether a bad tail is the stack's or the machine's.
//!
//! The measurement runs in a child process (`hil bench jitter --json` with the plant's
//! `--rt`/`--cpus`/... flags), so that `hil run` itself keeps its normal priority and its
//! memory unlocked. The period is the plant's, at most 1 ms (a timer's wake-up latency does
//! not depend on the period; a floor needs enough wake-ups to have a tail).

use std::path::Path;
use std::process::Command;
use std::time::Duration;

use anyhow::{Context, bail};
use hil_common::rt::RtSettings;
use serde::{Deserialize, Serialize};

/// Longest period of the floor measurement, µs.
pub const MAX_FLOOR_PERIOD_US: u64 = 1_000;

/// `report.json` `host_floor_us`: timer wake-up lateness of this host, µs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct HostFloor {
    /// Tick period of the measurement, µs.
    pub period_us: f64,
    /// Wake-ups measured.
    pub count: u64,
    /// Median lateness, µs.
    pub p50: f64,
    /// 99th percentile, µs.
    pub p99: f64,
    /// 99.9th percentile, µs.
    pub p999: f64,
    /// Largest, µs.
    pub max: f64,
}

/// What `hil bench jitter --json` prints (the fields used here).
#[derive(Debug, Deserialize)]
struct Jitter {
    period_us: f64,
    count: u64,
    p50_us: f64,
    p99_us: f64,
    p999_us: f64,
    max_us: f64,
}

/// Measure for `duration` at the plant's period `plant_period_ns` (capped at 1 ms) with the
/// plant's real-time settings, through `hil` = `hil_exe`.
pub fn measure(
    hil_exe: &Path,
    duration: Duration,
    plant_period_ns: u64,
    rt: &RtSettings,
) -> anyhow::Result<HostFloor> {
    let period_us = (plant_period_ns / 1_000).clamp(1, MAX_FLOOR_PERIOD_US);
    let out = Command::new(hil_exe)
        .args([
            "bench",
            "jitter",
            "--json",
            "--period-us",
            &period_us.to_string(),
        ])
        .args(["--duration", &format!("{}ms", duration.as_millis())])
        .args(rt.to_args())
        .output()
        .with_context(|| format!("--floor: cannot run {} bench jitter", hil_exe.display()))?;
    let stderr = String::from_utf8_lossy(&out.stderr);
    for line in stderr.lines() {
        eprintln!("hil run: floor: {line}");
    }
    if !out.status.success() {
        bail!("--floor: the measurement failed ({})", out.status);
    }
    // The JSON object is the last line; the lines before say which settings were obtained.
    let stdout = String::from_utf8_lossy(&out.stdout);
    let mut lines = stdout.lines().filter(|l| !l.trim().is_empty());
    let json = lines.next_back().unwrap_or_default();
    for line in lines {
        println!("hil run: floor: {line}");
    }
    let j: Jitter = serde_json::from_str(json).context("--floor: unreadable result")?;
    Ok(HostFloor {
        period_us: j.period_us,
        count: j.count,
        p50: j.p50_us,
        p99: j.p99_us,
        p999: j.p999_us,
        max: j.max_us,
    })
}

/// Add `host_floor_us` to the run's `report.json` and a line to its `report.md`.
pub fn record(dir: &Path, floor: &HostFloor) -> anyhow::Result<()> {
    let json = dir.join("report.json");
    let text = std::fs::read_to_string(&json)
        .with_context(|| format!("{}: cannot read", json.display()))?;
    let mut report: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: not JSON", json.display()))?;
    report["host_floor_us"] = serde_json::to_value(floor)?;
    std::fs::write(&json, serde_json::to_string_pretty(&report)? + "\n")
        .with_context(|| format!("cannot write {}", json.display()))?;
    let md = dir.join("report.md");
    if let Ok(mut text) = std::fs::read_to_string(&md) {
        text.push_str(&format!(
            "\n## Host floor\n\nTimer wake-up lateness of this host, measured right before the run \
             with the plant's real-time settings ({} wake-ups of {} µs), µs:\n\n\
             | p50 | p99 | p99.9 | max |\n|---:|---:|---:|---:|\n| {:.1} | {:.1} | {:.1} | {:.1} |\n",
            floor.count, floor.period_us, floor.p50, floor.p99, floor.p999, floor.max
        ));
        std::fs::write(&md, text).with_context(|| format!("cannot write {}", md.display()))?;
    }
    Ok(())
}
