//! End-to-end tests of the live stack: `hil run` with the real `hil-monitor`,
//! `hil-controller` and `hil-plant` processes over iceoryx2.
//!
//! Binaries: `env!("CARGO_BIN_EXE_..")` only names binaries of the test's own package, so
//! the tests take them from the target directory of the test executable itself
//! (`target/<profile>/deps/it-*` → `target/<profile>/`). `cargo test --workspace`
//! (what CI runs) builds every binary of the workspace there first; with
//! `cargo test -p hil-tests` alone, run `cargo build --bins` (same profile) before.
//!
//! Isolation: every test runs its stack under a unique stack name (`e<pid>_<test>`), which
//! gives it its own service names and its own iceoryx2 domain (prefix and root path), so
//! parallel tests and leftovers of killed runs never collide. Each test removes its
//! domain's files and its output directory when it passes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

use hil_common::services::ServiceId;
use hil_common::transport::{alive_nodes, missing_services};
use serde_json::Value;

use hil_tests::{StackDir, bin, workspace};

/// scenarios/fig4.toml (UHPC Ny = 18, λ = 10), or the test copy if the lead's is absent.
fn fig4() -> PathBuf {
    let main = workspace().join("scenarios/fig4.toml");
    if main.is_file() {
        main
    } else {
        workspace().join("tests/data/fig4.toml")
    }
}

/// One test's stack, directory and cleanup (see [`StackDir`]).
struct Case(StackDir);

impl std::ops::Deref for Case {
    type Target = StackDir;
    fn deref(&self) -> &StackDir {
        &self.0
    }
}

impl Case {
    fn new(test: &str) -> Self {
        Self(StackDir::new("e", test))
    }

    /// A scenario file: fig4 with `samples` ticks and `extra` TOML appended (new tables).
    fn scenario(&self, file: &str, samples: u64, extra: &str) -> PathBuf {
        let base = std::fs::read_to_string(fig4()).unwrap();
        let mut text = format!("samples = {samples}\n");
        for line in base.lines() {
            if !line.trim_start().starts_with("samples") {
                text.push_str(line);
                text.push('\n');
            }
        }
        text.push_str(extra);
        let p = self.dir.join(file);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn out(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }
}

fn hil(args: &[&str]) -> Output {
    Command::new(bin("hil"))
        .args(args)
        .output()
        .expect("hil runs")
}

fn check(out: &Output, what: &str) {
    assert!(
        out.status.success(),
        "{what} failed ({}):\nstdout:\n{}\nstderr:\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
}

fn report(dir: &Path) -> Value {
    let p = dir.join("report.json");
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).unwrap()
}

fn u(v: &Value, path: &str) -> u64 {
    let mut x = v;
    for part in path.split('.') {
        x = &x[part];
    }
    x.as_u64()
        .unwrap_or_else(|| panic!("report field {path} is not a count: {x}"))
}

fn f(v: &Value, path: &str) -> f64 {
    let mut x = v;
    for part in path.split('.') {
        x = &x[part];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("report field {path} is not a number: {x}"))
}

fn assert_same_text(a: &Path, b: &Path) {
    let ta = std::fs::read_to_string(a).unwrap();
    let tb = std::fs::read_to_string(b).unwrap();
    if ta != tb {
        let (i, (la, lb)) = ta
            .lines()
            .zip(tb.lines())
            .enumerate()
            .find(|(_, (x, y))| x != y)
            .unwrap_or((
                ta.lines().count().min(tb.lines().count()),
                ("<end>", "<end>"),
            ));
        panic!(
            "{} and {} differ first at line {} ({} vs {} lines):\n  {la}\n  {lb}",
            a.display(),
            b.display(),
            i + 1,
            ta.lines().count(),
            tb.lines().count()
        );
    }
}

fn pid_gone(pid: i32) -> bool {
    // SAFETY: kill with signal 0 only checks for existence.
    let r = unsafe { libc::kill(pid, 0) };
    if r != 0 {
        return true;
    }
    // A zombie is gone for our purpose (it runs no code and holds no lock).
    std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .map(|s| {
            s.rsplit(')')
                .next()
                .is_some_and(|r| r.trim_start().starts_with('Z'))
        })
        .unwrap_or(true)
}

#[test]
fn lockstep_run_equals_the_offline_simulation_as_text() {
    let case = Case::new("lockstep");
    let sc = fig4();
    let live = case.out("live");
    let offline = case.out("offline");
    check(
        &hil(&[
            "run",
            sc.to_str().unwrap(),
            "--lockstep",
            "--stack",
            case.stack(),
            "--out",
            live.to_str().unwrap(),
        ]),
        "hil run --lockstep",
    );
    check(
        &hil(&[
            "simulate",
            sc.to_str().unwrap(),
            "--out",
            offline.to_str().unwrap(),
        ]),
        "hil simulate",
    );
    assert_same_text(
        &live.join("trajectory.csv"),
        &offline.join("trajectory.csv"),
    );
    let r = report(&live);
    assert_eq!(u(&r, "lost_samples"), 0);
    assert_eq!(u(&r, "deadline_misses"), 0, "lockstep has no deadlines");
}

#[test]
fn scaled_run_at_1ms_loses_no_sample_in_20000_ticks() {
    let case = Case::new("scaled");
    let n = 20_000;
    let sc = case.scenario("long.toml", n, "");
    let out = case.out("run");
    let t0 = Instant::now();
    check(
        &hil(&[
            "run",
            sc.to_str().unwrap(),
            "--time-scale",
            "300",
            "--stack",
            case.stack(),
            "--out",
            out.to_str().unwrap(),
        ]),
        "hil run --time-scale 300",
    );
    // 20 000 ticks of 1 ms: the clock was really used (not lockstep speed).
    assert!(
        t0.elapsed() >= Duration::from_secs(20),
        "{:?}",
        t0.elapsed()
    );
    let r = report(&out);
    assert_eq!(u(&r, "samples"), n);
    assert_eq!(u(&r, "lost_samples"), 0);
    // Each host stall of 10-20 ms costs 10-20 misses at 1 ms; beside the rest of the suite
    // the README's 1 ms soak saw 3.2 %. The bound only catches a loop that does not keep
    // up at all; the counts' accounting is checked exactly (below and in the report tests).
    let misses = u(&r, "deadline_misses");
    assert!(misses < n / 4, "{misses} deadline misses in {n} ticks");
    for h in ["sensor_to_command_us", "control_law_ns", "tick_lateness_us"] {
        let base = format!("latency.{h}");
        let count = u(&r, &format!("{base}.count"));
        // Every tick has a scheduled time and a command with its law cost; a command can
        // only be missing from the latency histogram if it never reached the monitor.
        assert_eq!(count, n, "{base}.count");
        let q: Vec<f64> = ["p50", "p90", "p99", "p999", "max"]
            .iter()
            .map(|p| f(&r, &format!("{base}.{p}")))
            .collect();
        assert!(q.windows(2).all(|w| w[0] <= w[1]), "{base}: {q:?}");
        assert!(q[0] > 0.0 || h == "tick_lateness_us", "{base}: {q:?}");
    }
    let rows = std::fs::read_to_string(out.join("trajectory.csv"))
        .unwrap()
        .lines()
        .count();
    assert_eq!(rows as u64, n + 1, "trajectory.csv rows (with header)");
}

#[test]
fn sigint_stops_every_process_without_killing_one_and_still_reports() {
    let case = Case::new("sigint");
    let sc = case.scenario("sigint.toml", 2000, "");
    let out = case.out("run");
    // 10 ms period: the scenario would take 20 s.
    let mut child = Command::new(bin("hil"))
        .args([
            "run",
            sc.to_str().unwrap(),
            "--time-scale",
            "30",
            "--stack",
            case.stack(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(case.dir.join("run.err")).unwrap())
        .spawn()
        .unwrap();
    let ready = [ServiceId::Ready("plant".into())];
    let t0 = Instant::now();
    while !missing_services(&case.names, &ready).unwrap().is_empty() {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the plant never started"
        );
        assert!(child.try_wait().unwrap().is_none(), "hil run ended early");
        std::thread::sleep(Duration::from_millis(10));
    }
    // The loop's own nodes (another test's `hil ls` may be attached for a moment).
    let pids: Vec<i32> = alive_nodes(&case.names)
        .unwrap()
        .iter()
        .filter(|n| n.is_loop())
        .map(|n| n.pid)
        .collect();
    assert_eq!(
        pids.len(),
        3,
        "monitor, controller and plant nodes: {pids:?}"
    );
    // Midway: let it run a second (about 100 ticks).
    std::thread::sleep(Duration::from_secs(1));
    // SAFETY: plain kill(2) on our child.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let sent = Instant::now();
    // Each process ends its tick, writes what it owns and drops its node: well within
    // hil run's grace (3 s, after which it kills) on an idle host, 33 ms here. The bound
    // is the grace and a margin, and no process may have been killed (below).
    while !pids.iter().all(|p| pid_gone(*p)) {
        assert!(
            sent.elapsed() < Duration::from_secs(5),
            "processes {:?} still alive 5 s after SIGINT",
            pids.iter().filter(|p| !pid_gone(**p)).collect::<Vec<_>>()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    eprintln!("every process gone {:?} after SIGINT", sent.elapsed());
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        assert!(
            sent.elapsed() < Duration::from_secs(10),
            "hil run did not exit"
        );
        std::thread::sleep(Duration::from_millis(5));
    };
    let err = std::fs::read_to_string(case.dir.join("run.err")).unwrap();
    assert_eq!(status.code(), Some(128 + libc::SIGINT), "{status}: {err}");
    assert!(
        !err.contains("killing it"),
        "a process had to be killed: {err}"
    );
    assert!(
        alive_nodes(&case.names)
            .unwrap()
            .iter()
            .all(|n| !n.is_loop())
    );
    let r = report(&out);
    let samples = u(&r, "samples");
    assert!(samples > 10 && samples < 2000, "samples = {samples}");
    assert_eq!(u(&r, "lost_samples"), 0);
}

#[test]
fn two_stacks_side_by_side_do_not_talk_to_each_other() {
    let a = Case::new("side_a");
    let b = Case::new("side_b");
    let (na, nb) = (1500, 1000);
    let sa = a.scenario("a.toml", na, "");
    let sb = b.scenario(
        "b.toml",
        nb,
        "\n[reference]\nsteps = [{ t = 0.0, value = 2.0 }]\n",
    );
    let (oa, ob) = (a.out("run"), b.out("run"));
    let start = |sc: &Path, case: &Case, out: &Path| {
        Command::new(bin("hil"))
            .args([
                "run",
                sc.to_str().unwrap(),
                "--time-scale",
                "100",
                "--stack",
                case.stack(),
                "--out",
                out.to_str().unwrap(),
            ])
            .output()
    };
    let (ra, rb) = std::thread::scope(|s| {
        let ha = s.spawn(|| start(&sa, &a, &oa).unwrap());
        let hb = s.spawn(|| start(&sb, &b, &ob).unwrap());
        (ha.join().unwrap(), hb.join().unwrap())
    });
    check(&ra, "stack a");
    check(&rb, "stack b");
    for (out, n) in [(&oa, na), (&ob, nb)] {
        let r = report(out);
        assert_eq!(u(&r, "samples"), n, "{}", out.display());
        assert_eq!(u(&r, "lost_samples"), 0, "{}", out.display());
        assert_eq!(u(&r, "processes.plant.totals.iterations"), n);
        assert_eq!(u(&r, "processes.controller.totals.iterations"), n);
    }
    let ta = std::fs::read_to_string(oa.join("trajectory.csv")).unwrap();
    let tb = std::fs::read_to_string(ob.join("trajectory.csv")).unwrap();
    assert_eq!(ta.lines().count() as u64, na + 1);
    assert_eq!(tb.lines().count() as u64, nb + 1);
    // Reference 1 against 2 from t = 0: y_r and u differ from the first tick on.
    let first = |t: &str| t.lines().nth(1).unwrap().to_string();
    assert!(first(&ta).starts_with("0,1,"), "{}", first(&ta));
    assert!(first(&tb).starts_with("0,2,"), "{}", first(&tb));
}

#[test]
fn a_setpoint_changed_while_running_holds_until_the_next_scheduled_step() {
    let case = Case::new("setpoint");
    let sc = case.scenario("sp.toml", 2000, "");
    let out = case.out("run");
    let mut run = Command::new(bin("hil"))
        .args([
            "run",
            sc.to_str().unwrap(),
            "--time-scale",
            "100",
            "--stack",
            case.stack(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait until the stack is up, then move the reference to 2.0 (open-loop-unstable branch).
    case.wait_loop_running();
    std::thread::sleep(Duration::from_millis(500));
    let sp = hil(&["setpoint", "2.0", "--stack", case.stack()]);
    check(&sp, "hil setpoint");
    assert!(String::from_utf8_lossy(&sp.stdout).contains("tracks y_r = 2"));
    assert!(run.wait().unwrap().success());
    let rows = hil_common::trajectory::read_csv(
        &std::fs::read_to_string(out.join("trajectory.csv")).unwrap(),
    )
    .unwrap();
    // report.json names the tick it took effect at and its plant time.
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let sp = &report["setpoints"][0];
    let k = sp["k"]
        .as_u64()
        .unwrap_or_else(|| panic!("setpoint tick: {sp}"));
    assert_eq!(sp["hold"], "until_next_step");
    assert!(
        (sp["t_s"].as_f64().unwrap() - k as f64 * 0.3).abs() < 1e-9,
        "{sp}"
    );
    // It holds until the schedule's next step (3.0 at k = 500, 5.0 at k = 1334), which
    // then applies as scheduled; after the last step (a host slow to start `hil setpoint`),
    // to the end of the run.
    let next = match k {
        ..500 => Some((500, 3.0)),
        500..1334 => Some((1334, 5.0)),
        _ => None,
    };
    let y_r = |j: u64| {
        rows.iter()
            .find(|r| (r.t / 0.3).round() as u64 == j)
            .unwrap_or_else(|| panic!("no row for tick {j}"))
            .y_r
    };
    assert_eq!((y_r(k - 1) == 2.0, y_r(k)), (false, 2.0));
    match next {
        Some((next, then)) => {
            assert_eq!((y_r(next - 1), y_r(next)), (2.0, then));
            assert_eq!(rows.last().unwrap().y_r, 5.0);
        }
        None => assert_eq!(rows.last().unwrap().y_r, 2.0),
    }
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains(&format!("| {k} | ")) && md.contains("until the next scheduled step"),
        "{md}"
    );
}

#[test]
fn lockstep_equals_simulate_with_an_actuator_range_and_through_a_divergence() {
    let case = Case::new("parity");
    // (file, extra tables, whether the run completes)
    let cases = [
        ("clamped.toml", "[plant]\nu_range = [-0.3, 0.6]\n", true),
        ("diverging.toml", "", false),
    ];
    for (file, extra, completes) in cases {
        let sc = if completes {
            case.scenario(file, 2000, extra)
        } else {
            // A PID the design predicts unstable, run anyway: the CSTR leaves its range.
            let p = case.dir.join(file);
            std::fs::write(&p, "samples = 400\n[controller]\nlaw = \"pid\"\nkp = -400.0\nki = 0.0\nkd = 0.0\nallow_unstable = true\n").unwrap();
            p
        };
        let live = case.out(&format!("{file}-live"));
        let offline = case.out(&format!("{file}-offline"));
        let run = hil(&[
            "run",
            sc.to_str().unwrap(),
            "--lockstep",
            "--stack",
            case.stack(),
            "--out",
            live.to_str().unwrap(),
        ]);
        assert_eq!(
            run.status.success(),
            completes,
            "{file}: {}",
            String::from_utf8_lossy(&run.stderr)
        );
        // Like the live run, `hil simulate` exits 1 when the plant diverged.
        let sim = hil(&[
            "simulate",
            sc.to_str().unwrap(),
            "--out",
            offline.to_str().unwrap(),
        ]);
        assert_eq!(
            sim.status.code(),
            Some(if completes { 0 } else { 1 }),
            "{file}: {}",
            String::from_utf8_lossy(&sim.stderr)
        );
        assert_same_text(
            &live.join("trajectory.csv"),
            &offline.join("trajectory.csv"),
        );
    }
}

/// The summary line `hil run` ends with, built from the report it names.
fn expected_summary(r: &Value, report_md: &Path) -> String {
    let bad = u(r, "bad_quality_samples");
    format!(
        "hil run: {}/{} samples · lost {} · misses {} ({} plant late, {} command late) · watchdog trips {}{} · {} · ISE {:.4} · report {}",
        u(r, "samples"),
        u(r, "expected_samples"),
        u(r, "lost_samples"),
        u(r, "deadline_misses"),
        u(r, "deadline_misses_by_cause.plant_late"),
        u(r, "deadline_misses_by_cause.command_late"),
        u(r, "watchdog_trips_by_cause.trips"),
        if bad > 0 {
            format!(" · bad-quality samples {bad}")
        } else {
            String::new()
        },
        match r["diverged_at_s"].as_f64() {
            Some(t) => format!("diverged at {t} s"),
            None => "not diverged".into(),
        },
        f(r, "indices.ise"),
        report_md.display()
    )
}

#[test]
fn every_run_ends_with_one_summary_line_and_its_report_names_the_stack() {
    let case = Case::new("summary");
    let sc = case.scenario("scenario.toml", 300, "");
    let out = case.out("run");
    let run = hil(&[
        "run",
        sc.to_str().unwrap(),
        "--time-scale",
        "100",
        "--stack",
        case.stack(),
        "--out",
        out.to_str().unwrap(),
    ]);
    check(&run, "hil run");
    let stdout = String::from_utf8_lossy(&run.stdout);
    let r = report(&out);
    let want = expected_summary(&r, &out.canonicalize().unwrap().join("report.md"));
    assert_eq!(stdout.lines().last(), Some(want.as_str()), "{stdout}");
    assert_eq!(
        stdout
            .lines()
            .filter(|l| l.contains(" samples · lost "))
            .count(),
        1,
        "{stdout}"
    );
    // The report names the stack and the plant, and passed its check.
    assert_eq!(r["stack"], case.stack());
    assert_eq!(r["plant_kind"], "cstr");
    assert!(r["failed_check"].is_null(), "{r}");
    assert_eq!(u(&r, "good_samples.good"), 300);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains(&format!("| stack | `{}` |", case.stack())) && md.contains("| plant | cstr |"),
        "{md}"
    );
    assert!(!md.contains("The run fails"), "{md}");
}

#[test]
fn a_reused_run_directory_holds_only_the_new_run_and_the_verbs_that_write_into_it_still_work() {
    let case = Case::new("reuse");
    let sc = case.scenario("scenario.toml", 300, "");
    let out = case.out("run");
    let run = |file: &Path| {
        hil(&[
            "run",
            file.to_str().unwrap(),
            "--lockstep",
            "--stack",
            case.stack(),
            "--out",
            out.to_str().unwrap(),
        ])
    };
    let first = run(&sc);
    check(&first, "the first hil run");
    assert!(
        !String::from_utf8_lossy(&first.stdout).contains("held a previous run"),
        "a fresh directory is not a previous run"
    );
    // `hil export` writes into the run directory on purpose, and a file of the user's is there.
    let mcap = out.join("samples.mcap");
    check(
        &hil(&[
            "export",
            out.to_str().unwrap(),
            "--mcap",
            mcap.to_str().unwrap(),
        ]),
        "hil export",
    );
    assert!(mcap.is_file());
    std::fs::write(out.join("notes.txt"), "mine").unwrap();
    let first_started = report(&out)["start_time"].clone();

    let second = run(&sc);
    check(&second, "the second hil run");
    let stdout = String::from_utf8_lossy(&second.stdout);
    let said = stdout
        .lines()
        .find(|l| l.contains("held a previous run"))
        .unwrap_or_else(|| panic!("the reuse is not said: {stdout}"));
    assert!(
        said.starts_with(&format!(
            "hil run: {} held a previous run: removed its ",
            out.canonicalize().unwrap().display()
        )) && said.contains("samples.mcap")
            && said.contains("samples.bin")
            && said.contains("report.json"),
        "{said}"
    );
    // The previous run's MCAP is gone, the new run's files are its own, the user's file stays.
    assert!(
        !mcap.exists(),
        "the previous run's samples.mcap is still there"
    );
    assert!(out.join("notes.txt").is_file());
    let r = report(&out);
    assert_ne!(r["start_time"], first_started);
    assert_eq!(u(&r, "samples"), 300);
    let records = hil_monitor::record::read_file(&out.join("samples.bin")).unwrap();
    let sensors = records
        .iter()
        .filter(|x| matches!(x.sample, hil_monitor::record::Sample::Sensor(_)))
        .count();
    assert_eq!(sensors, 300, "samples.bin holds one run");
    // Export into it again, and run its own run.toml again in it.
    check(
        &hil(&[
            "export",
            out.to_str().unwrap(),
            "--mcap",
            mcap.to_str().unwrap(),
        ]),
        "hil export again",
    );
    let again = run(&out.join("run.toml"));
    check(&again, "hil run DIR/run.toml --out DIR");
    assert!(out.join("scenario.toml").is_file() && out.join("run.toml").is_file());
    assert_eq!(u(&report(&out), "samples"), 300);
    assert!(!mcap.exists());
}

#[test]
fn a_killed_monitor_leaves_no_report_reserve_and_the_run_ends_saying_there_is_no_report() {
    let case = Case::new("monkilled");
    // 2000 ticks of 3 ms: 6 s, killed about a second in.
    let sc = case.scenario("scenario.toml", 2000, "");
    let out = case.out("run");
    let child = Command::new(bin("hil"))
        .args(["run", sc.to_str().unwrap(), "--time-scale", "100"])
        .args(["--stack", case.stack(), "--out", out.to_str().unwrap()])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    case.wait_loop_running();
    std::thread::sleep(Duration::from_millis(800));
    let monitor = hil_tests::find_pid("hil-monitor", case.stack()).expect("the monitor runs");
    assert!(
        out.join(".report-reserve").is_file(),
        "the monitor keeps room for its report"
    );
    // SAFETY: kill on the pid of the test's own monitor.
    unsafe { libc::kill(monitor, libc::SIGKILL) };
    let o = child.wait_with_output().unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(1), "{stdout}\n{stderr}");
    assert!(!out.join(".report-reserve").exists(), "{stdout}");
    assert!(
        stdout.contains(&format!(
            "hil run: removed {}, the room kept for the report by a monitor that did not end by itself",
            out.canonicalize().unwrap().join(".report-reserve").display()
        )),
        "{stdout}"
    );
    let last = stdout.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("hil run: no report was written, so the outcome is unknown (see ")
            && last.ends_with("monitor.log)"),
        "{stdout}"
    );
}
