//! Faults survived: a killed or stopped controller, a killed monitor, a second controller,
//! stale resources after kill -9, and a short soak.

use crate::support::reentry;

use hil_tests::{StackDir, bin, find_pid, workspace};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

/// One test's stack (see [`StackDir`]); dropping it also kills any process of the stack
/// a failed test left behind.
struct Case(StackDir);

impl std::ops::Deref for Case {
    type Target = StackDir;
    fn deref(&self) -> &StackDir {
        &self.0
    }
}

impl Case {
    fn new(test: &str) -> Self {
        Self(StackDir::new("r", test))
    }
    /// fig4 with `samples` ticks.
    fn scenario(&self, samples: u64, extra: &str) -> PathBuf {
        self.fig4_scenario(samples, extra)
    }
    fn out(&self) -> PathBuf {
        self.dir.join("run")
    }
    /// `hil run` in the background.
    fn spawn_run(&self, scenario: &Path, scale: &str) -> Child {
        Command::new(bin("hil"))
            .args([
                "run",
                scenario.to_str().unwrap(),
                "--time-scale",
                scale,
                "--stack",
                self.stack(),
                "--out",
                self.out().to_str().unwrap(),
            ])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap()
    }
    /// pid of the stack's process `name` (hil-controller, ...), waiting up to 10 s.
    fn pid_of(&self, name: &str) -> i32 {
        let t0 = Instant::now();
        loop {
            if let Some(p) = find_pid(name, self.stack()) {
                return p;
            }
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "{name} of {} never started",
                self.stack()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for Case {
    fn drop(&mut self) {
        for name in ["hil-controller", "hil-plant", "hil-monitor"] {
            while let Some(p) = find_pid(name, self.stack()) {
                signal(p, libc::SIGKILL);
                std::thread::sleep(Duration::from_millis(10));
            }
        }
    }
}

fn signal(pid: i32, sig: i32) {
    // SAFETY: kill(2) on a pid we found; at worst it no longer exists.
    unsafe { libc::kill(pid, sig) };
}

fn finish(child: Child, limit: Duration) -> Output {
    let t0 = Instant::now();
    let mut child = child;
    while child.try_wait().unwrap().is_none() {
        assert!(
            t0.elapsed() < limit,
            "hil run did not finish within {limit:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn report(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).expect("report.json"))
        .unwrap()
}

fn text(o: &Output) -> String {
    format!(
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

/// The loop of a fig4 run of 3000 ticks recovered from its fault: once y_r = 5 has settled
/// (t ≥ 600 s, tick 2000 on), most sensor samples track it within 0.01. Not every one, nor the last:
/// a loaded host's own stalls later in the run trip the watchdog (u = 0 for a few periods)
/// and cost excursions of ~0.1 that take ~100 ticks to settle, and one may be under way at
/// the last tick (CI once saw y = 5.064 there).
fn assert_tracks_once_settled(run: &Path) {
    let settled: Vec<f64> = reentry::sensors(run)
        .iter()
        .filter(|s| s.k >= 2000)
        .map(|s| s.y)
        .collect();
    let tracking = settled.iter().filter(|y| (*y - 5.0).abs() < 0.01).count();
    assert!(
        settled.len() >= 500 && tracking * 2 > settled.len(),
        "recovered: {tracking} of {} samples from t = 600 s within 0.01 of y_r = 5",
        settled.len()
    );
}

#[test]
fn a_killed_controller_is_restarted_and_re_enters_bumplessly() {
    let case = Case::new("kill9");
    let sc_path = case.scenario(3000, "[plant.watchdog]\nperiods = 3\nsafe_value = 0.2\n");
    let run = case.spawn_run(&sc_path, "100");
    case.wait_loop_running();
    let pid = case.pid_of("hil-controller");
    std::thread::sleep(Duration::from_millis(1000));
    signal(pid, libc::SIGKILL);
    let out = finish(run, Duration::from_secs(60));
    let all = text(&out);
    assert!(out.status.success(), "{all}");
    assert!(all.contains("restarting it (1 of 3)"), "{all}");
    let r = report(&case.out());
    assert!(
        r["deadline_misses"].as_u64().unwrap() > 0,
        "the outage shows as deadline misses"
    );
    assert_eq!(
        r["services"]["command"]["restarts"].as_u64(),
        Some(1),
        "the command publisher restarted once: {}",
        r["services"]
    );

    // The watchdog fired during the outage and the report shows it.
    let plant = &r["processes"]["plant"]["totals"];
    assert!(
        plant["watchdog_trips"].as_u64().unwrap() >= 1,
        "watchdog: {plant}"
    );
    assert!(plant["safe_periods"].as_u64().unwrap() >= 1, "{plant}");

    // The re-entry: the first command of the new controller answers tick k_re.
    reentry::check(&case.out(), &sc_path, 0.2);
    // And the loop recovers.
    assert_tracks_once_settled(&case.out());
}

#[test]
fn a_controller_killed_in_lockstep_is_restarted_and_the_run_completes() {
    // Lockstep publishes nothing while it waits for the command: the plant refreshes its
    // sensor publisher's connections, so the restarted controller gets the history it
    // re-enters from instead of the plant timing out.
    let case = Case::new("lockkill");
    let sc_path = case.scenario(100_000, "");
    let run = Command::new(bin("hil"))
        .args([
            "run",
            sc_path.to_str().unwrap(),
            "--lockstep",
            "--stack",
            case.stack(),
        ])
        .arg("--out")
        .arg(case.out())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    case.wait_loop_running();
    let pid = case.pid_of("hil-controller");
    std::thread::sleep(Duration::from_millis(300));
    signal(pid, libc::SIGKILL);
    let out = finish(run, Duration::from_secs(120));
    let all = text(&out);
    assert!(out.status.success(), "{all}");
    assert!(all.contains("restarting it (1 of 3)"), "{all}");
    let r = report(&case.out());
    assert_eq!(r["samples"].as_u64(), Some(100_000), "{all}");
    assert_eq!(r["lost_samples"].as_u64(), Some(0));
    assert_eq!(r["services"]["command"]["restarts"].as_u64(), Some(1));
    let log = std::fs::read_to_string(case.out().join("controller.log")).unwrap();
    assert!(log.contains("re-entering at tick"), "{log}");
}

#[test]
fn a_stopped_controller_costs_deadline_misses_and_the_loop_recovers() {
    let case = Case::new("sigstop");
    let run = case.spawn_run(&case.scenario(3000, ""), "100");
    case.wait_loop_running();
    let pid = case.pid_of("hil-controller");
    std::thread::sleep(Duration::from_millis(1500));
    signal(pid, libc::SIGSTOP);
    std::thread::sleep(Duration::from_millis(150)); // 50 periods of 3 ms
    signal(pid, libc::SIGCONT);
    let out = finish(run, Duration::from_secs(60));
    let all = text(&out);
    assert!(out.status.success(), "{all}");
    let r = report(&case.out());
    let misses = r["deadline_misses"].as_u64().unwrap();
    assert!(
        misses >= 30,
        "a 150 ms stop at 3 ms per tick misses ~50 deadlines, got {misses}"
    );
    assert_eq!(r["lost_samples"].as_u64(), Some(0));
    // A stop is not a crash: the controller's wait, failed with EINTR by SIGCONT, is a
    // wake-up, and the process carries on where it stopped (it once ended with
    // "cannot receive ... InterruptSignal" and was restarted).
    assert_eq!(
        r["processes"]["controller"]["restarts"].as_u64(),
        Some(0),
        "the stopped controller was not restarted: {all}"
    );
    assert!(!all.contains("InterruptSignal"), "{all}");
    assert!(r["diverged_at_s"].is_null(), "{}", r["diverged_at_s"]);
    assert_tracks_once_settled(&case.out());
}

#[test]
fn a_killed_monitor_leaves_the_loop_running() {
    let case = Case::new("monitor");
    let run = case.spawn_run(&case.scenario(2000, ""), "100");
    case.wait_loop_running();
    let pid = case.pid_of("hil-monitor");
    let plant = case.pid_of("hil-plant");
    std::thread::sleep(Duration::from_millis(1000));
    signal(pid, libc::SIGKILL);
    let out = finish(run, Duration::from_secs(60));
    let all = text(&out);
    assert!(!out.status.success(), "a failed process makes the run fail");
    assert!(all.contains("the loop runs on unobserved"), "{all}");
    assert!(
        all.contains(&format!("plant (pid {plant}): exit 0")),
        "the plant finished its scenario: {all}"
    );
    let ctl = all
        .lines()
        .find(|l| l.contains("  controller (pid"))
        .unwrap_or_default();
    assert!(ctl.contains("exit 0"), "the controller finished too: {all}");
}

#[test]
fn a_second_controller_is_refused_and_the_loop_is_undisturbed() {
    let case = Case::new("second");
    let sc = case.scenario(2000, "");
    let run = case.spawn_run(&sc, "100");
    case.pid_of("hil-plant");
    std::thread::sleep(Duration::from_millis(500));
    let intruder = Command::new(bin("hil-controller"))
        .args(["--scenario", sc.to_str().unwrap(), "--stack", case.stack()])
        .output()
        .unwrap();
    assert!(
        !intruder.status.success(),
        "a second controller was admitted"
    );
    let err = text(&intruder);
    assert!(err.contains("publisher"), "{err}");
    let out = finish(run, Duration::from_secs(60));
    assert!(out.status.success(), "{}", text(&out));
    let r = report(&case.out());
    assert_eq!(r["samples"].as_u64(), Some(2000));
    assert_eq!(r["lost_samples"].as_u64(), Some(0));
}

#[test]
fn after_kill_9_of_everything_the_next_start_needs_no_cleanup() {
    let case = Case::new("stale");
    let sc = case.scenario(100_000, "");
    let run = case.spawn_run(&sc, "100");
    // Every pid first: once the plant is killed, `hil run` ends the other two itself, and
    // a pid looked up after that would never be found.
    let pids = ["hil-plant", "hil-controller", "hil-monitor"].map(|name| case.pid_of(name));
    std::thread::sleep(Duration::from_millis(300));
    for pid in pids {
        signal(pid, libc::SIGKILL);
    }
    signal(run.id() as i32, libc::SIGKILL);
    let _ = finish(run, Duration::from_secs(10));
    // Same stack, no manual clean-up.
    let short = case.scenario(300, "");
    let out = Command::new(bin("hil"))
        .args([
            "run",
            short.to_str().unwrap(),
            "--lockstep",
            "--stack",
            case.stack(),
            "--out",
            case.dir.join("again").to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    assert_eq!(
        report(&case.dir.join("again"))["samples"].as_u64(),
        Some(300)
    );
}

#[test]
fn a_short_soak_accounts_for_every_sample_and_keeps_memory_flat() {
    let case = Case::new("soak");
    let out = Command::new(bin("hil"))
        .args([
            "soak",
            workspace().join("scenarios/demo.toml").to_str().unwrap(),
            "--duration",
            "60s",
            "--time-scale",
            "300",
            "--stack",
            case.stack(),
            "--out",
            case.out().to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", text(&out));
    let r = report(&case.out());
    let expected = (60.0f64 * 300.0 / 0.3).ceil() as u64;
    assert_eq!(
        r["samples"].as_u64(),
        Some(expected),
        "every sample accounted for"
    );
    assert_eq!(r["lost_samples"].as_u64(), Some(0));
    // The defaults (slip, safe value u0, the law following the applied input) survive a
    // noisy host: no divergence, and every miss has its cause.
    assert!(
        r["diverged_at_s"].is_null(),
        "diverged: {}",
        r["diverged_at_s"]
    );
    let by_cause = &r["deadline_misses_by_cause"];
    assert_eq!(
        r["deadline_misses"].as_u64().unwrap(),
        by_cause["plant_late"].as_u64().unwrap() + by_cause["command_late"].as_u64().unwrap()
    );
    assert_eq!(r["overrun"], "slip");
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(case.out().join("soak.json")).unwrap())
            .unwrap();
    for p in s["processes"].as_array().unwrap() {
        let name = p["process"].as_str().unwrap();
        let growth = p["rss_growth_kib"].as_i64().unwrap();
        // Controller and plant allocate nothing per tick: flat to a page table's worth.
        // The monitor's plot copy is capped at 20,000 rows of 40 B (800 KB) and its
        // histograms are fixed-size: 2 MiB bounds it whatever the duration.
        let bound = if name == "hil-monitor" { 2048 } else { 256 };
        assert!(
            growth <= bound,
            "{name}: RSS grew {growth} KiB after warm-up (bound {bound})"
        );
        assert!(p["samples"].as_u64().unwrap() >= 40, "{name}: sampled");
        let fds = p["fds_range"].as_array().unwrap();
        assert!(
            fds[1].as_u64().unwrap() - fds[0].as_u64().unwrap() <= 2,
            "{name}: fds {fds:?}"
        );
    }
}
