//! The plant stopped with SIGSTOP for 20 periods and continued, under each overrun policy
//! (`docs/timing.md`, "Overruns"): the stall is counted and measured, and the policy does what
//! it says. Assertions are on counts, flags and causes, never on tight latencies.

use hil_monitor::record::{Sample, read_file};
use hil_tests::{StackDir, bin};
use serde_json::Value;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::Duration;

const SAMPLES: u64 = 300;
/// Time scale 30: a 10 ms period.
const SCALE: &str = "30";
const PERIOD_MS: u64 = 10;
/// The plant is stopped for 20 periods.
const STOP_MS: u64 = 20 * PERIOD_MS;

/// fig4 with [`SAMPLES`] ticks under `overrun` (fig4 has no `[plant]` table of its own).
fn scenario(case: &StackDir, overrun: &str) -> PathBuf {
    case.fig4_scenario(SAMPLES, &format!("\n[plant]\noverrun = \"{overrun}\"\n"))
}

/// The plant of `stack`, once its loop has begun (its readiness mark exists: the stop must
/// land inside the loop, not in a start-up slowed down by a loaded host).
fn plant_pid(case: &StackDir) -> i32 {
    case.wait_loop_running();
    hil_tests::find_pid("hil-plant", case.stack()).expect("the ready plant's process")
}

struct Stalled {
    report: Value,
    sensors: Vec<hil_common::samples::SensorSample>,
}

/// Run fig4 under `overrun` and stop the plant for [`STOP_MS`] after about a second.
fn run_with_a_stall(test: &str, overrun: &str) -> Stalled {
    let case = StackDir::new("o", test);
    let sc = scenario(&case, overrun);
    let out = case.dir.join("run");
    let child = Command::new(bin("hil"))
        .args([
            "run",
            sc.to_str().unwrap(),
            "--time-scale",
            SCALE,
            "--stack",
            case.stack(),
        ])
        .args(["--out", out.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let pid = plant_pid(&case);
    std::thread::sleep(Duration::from_millis(1_000));
    // SAFETY: kill(2) on the plant's pid.
    unsafe { libc::kill(pid, libc::SIGSTOP) };
    std::thread::sleep(Duration::from_millis(STOP_MS));
    // SAFETY: as above.
    unsafe { libc::kill(pid, libc::SIGCONT) };
    let output = child.wait_with_output().unwrap();
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    assert!(output.status.success(), "{text}");
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let sensors = read_file(&out.join("samples.bin"))
        .unwrap()
        .into_iter()
        .filter_map(|r| match r.sample {
            Sample::Sensor(s) => Some(s),
            _ => None,
        })
        .collect();
    Stalled { report, sensors }
}

fn u(v: &Value, path: &[&str]) -> u64 {
    path.iter()
        .fold(v, |v, p| &v[*p])
        .as_u64()
        .unwrap_or_else(|| panic!("{path:?} in {v}"))
}

fn f(v: &Value, path: &[&str]) -> f64 {
    path.iter().fold(v, |v, p| &v[*p]).as_f64().unwrap()
}

/// Every miss has its cause, and the stall was measured at about its length.
fn common_checks(r: &Value) {
    assert_eq!(
        u(r, &["deadline_misses"]),
        u(r, &["deadline_misses_by_cause", "plant_late"])
            + u(r, &["deadline_misses_by_cause", "command_late"])
    );
    assert!(u(r, &["host_stalls", "count"]) >= 1, "{r}");
    // Stopped 200 ms; a stop inside a wait is measured from the end of that wait (≤ one
    // period earlier).
    let longest_ms = f(r, &["host_stalls", "longest_us"]) / 1e3;
    assert!(
        longest_ms >= (STOP_MS - 2 * PERIOD_MS) as f64,
        "longest stall {longest_ms} ms; host_stalls {}, wake_gaps {}",
        r["host_stalls"],
        r["wake_gaps"]
    );
    assert!(r["diverged_at_s"].is_null());
    assert_eq!(u(r, &["lost_samples"]), 0);
    // The monitor sees the same stall from the outside: a gap in the plant's publish times.
    assert!(u(r, &["wake_gaps", "plant", "count"]) >= 1, "{r}");
    let gap_ms = f(r, &["wake_gaps", "plant", "longest_us"]) / 1e3;
    assert!(
        gap_ms >= (STOP_MS - 3 * PERIOD_MS) as f64,
        "longest plant gap {gap_ms} ms"
    );
    // Every watchdog trip is classified.
    let t = &r["watchdog_trips_by_cause"];
    assert_eq!(
        u(t, &["trips"]),
        u(t, &["plant_stall"]) + u(t, &["controller_stall"]) + u(t, &["unexplained"]),
        "{t}"
    );
}

#[test]
fn slip_pauses_emulated_time_and_holds_no_command_because_of_the_stall() {
    let s = run_with_a_stall("slip", "slip");
    let r = &s.report;
    common_checks(r);
    assert_eq!(r["overrun"], "slip");
    assert_eq!(u(r, &["samples"]), SAMPLES, "nothing skipped");
    assert_eq!(u(r, &["skipped_ticks"]), 0);
    // The schedule moved by the stall at one tick; that tick and the next were answered.
    let gap = s
        .sensors
        .windows(2)
        .max_by_key(|w| w[1].t_sched_ns - w[0].t_sched_ns)
        .unwrap();
    let moved_ms = (gap[1].t_sched_ns - gap[0].t_sched_ns) / 1_000_000;
    assert!(
        moved_ms >= STOP_MS - PERIOD_MS,
        "the origin moved by {moved_ms} ms"
    );
    let k = gap[1].k;
    for s in s.sensors.iter().filter(|s| s.k == k || s.k == k + 1) {
        assert_eq!(
            s.flags & hil_common::samples::sensor_flags::DEADLINE_MISSED,
            0,
            "tick {} held a command because of the stall",
            s.k
        );
    }
}

#[test]
fn skip_counts_the_skipped_ticks_and_keeps_the_schedule() {
    let s = run_with_a_stall("skip", "skip");
    let r = &s.report;
    common_checks(r);
    assert_eq!(r["overrun"], "skip");
    let skipped = u(r, &["skipped_ticks"]);
    assert!(skipped >= 15, "skipped {skipped}");
    assert_eq!(
        u(r, &["samples"]) + skipped,
        SAMPLES,
        "every tick accounted"
    );
    // Every skip shows as a jump in k with the flag, on the unchanged schedule; the host may
    // add short skips of its own to the one of the SIGSTOP.
    let period_ns = PERIOD_MS * 1_000_000;
    let jumps: Vec<_> = s
        .sensors
        .windows(2)
        .filter(|w| w[1].k > w[0].k + 1)
        .collect();
    let total: u64 = jumps.iter().map(|w| w[1].k - w[0].k - 1).sum();
    assert_eq!(total, skipped, "every skipped tick is a gap in k");
    assert!(
        jumps.iter().any(|w| w[1].k - w[0].k > 15),
        "the stall's skip"
    );
    for w in &jumps {
        assert_ne!(
            w[1].flags & hil_common::samples::sensor_flags::SKIPPED_BEFORE,
            0
        );
        assert_eq!(
            w[1].t_sched_ns - w[0].t_sched_ns,
            (w[1].k - w[0].k) * period_ns,
            "the schedule holds"
        );
    }
}

#[test]
fn catch_up_computes_every_tick_and_blames_the_plant() {
    let s = run_with_a_stall("catch_up", "catch_up");
    let r = &s.report;
    common_checks(r);
    assert_eq!(r["overrun"], "catch_up");
    assert_eq!(u(r, &["samples"]), SAMPLES);
    assert_eq!(u(r, &["skipped_ticks"]), 0);
    // The back-to-back ticks after the stall had no window: the plant's misses.
    assert!(
        u(r, &["deadline_misses_by_cause", "plant_late"]) >= 15,
        "{}",
        r["deadline_misses_by_cause"]
    );
}

#[test]
fn the_host_floor_is_measured_before_the_run_and_reported() {
    let case = StackDir::new("o", "floor");
    let sc = scenario(&case, "slip");
    let out = case.dir.join("run");
    let o = Command::new(bin("hil"))
        .args([
            "run",
            sc.to_str().unwrap(),
            "--lockstep",
            "--floor",
            "300ms",
        ])
        .args(["--stack", case.stack(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let r: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let fl = &r["host_floor_us"];
    // Lockstep has no period of its own: the floor ticks at 1 ms, 300 wake-ups in 300 ms.
    assert_eq!(u(fl, &["count"]), 300, "{fl}");
    assert_eq!(f(fl, &["period_us"]), 1_000.0);
    let (p50, p99, p999, max) = (
        f(fl, &["p50"]),
        f(fl, &["p99"]),
        f(fl, &["p999"]),
        f(fl, &["max"]),
    );
    assert!(
        p50 > 0.0 && p50 <= p99 && p99 <= p999 && p999 <= max,
        "{fl}"
    );
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(md.contains("## Host floor"));
    // A bad duration is refused before anything starts.
    let bad = Command::new(bin("hil"))
        .args(["run", sc.to_str().unwrap(), "--lockstep", "--floor", "soon"])
        .args(["--stack", case.stack()])
        .output()
        .unwrap();
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--floor"));
}
