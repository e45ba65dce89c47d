//! End-to-end tests of the Modbus hardware bridge: `hil run` with the real processes and
//! `[plant] kind = "modbus"`, against `tools/cstr_device.py`, an independent Modbus TCP
//! implementation of the CSTR (pymodbus) on a free loopback port per test.
//!
//! The device integrates the reactor on its own clock at the scaled period (10 sub-steps
//! per period: the continuous reactor eq (37) discretises) and logs every value written to
//! its actuator register. pymodbus is installed on first use if it is missing (once per
//! test process, behind a lock). Every stack has its own name and iceoryx2 domain, and its
//! files are removed when the test passes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use hil_common::trajectory::{TrajectoryRow, read_csv};
use hil_tests::device::{Device, free_port};
use hil_tests::{StackDir, bin};
use serde_json::Value;

/// Time scale of the runs: 0.3 s / 10 = a 30 ms period.
const SCALE: f64 = 10.0;
/// The device's period, s (the scaled tick period).
const DEVICE_PERIOD_S: f64 = 0.3 / SCALE;
/// Settled tracking tolerance, units of y: the emulator's (`hil simulate` fig4 test).
const TOLERANCE: f64 = 1e-3;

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
        Self(StackDir::new("m", test))
    }

    /// A UHPC (Ny = 18, λ = 10, fig 4's tuning) scenario on the device at `port`.
    fn scenario(
        &self,
        port: u16,
        samples: u64,
        steps: &str,
        u_max: f64,
        extra_map: &str,
    ) -> PathBuf {
        let text = format!(
            "name = \"modbus\"\nsamples = {samples}\n\
             [controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10.0\n\
             [reference]\nsteps = {steps}\n\
             [plant]\nkind = \"modbus\"\n\
             [plant.modbus]\nhost = \"127.0.0.1\"\nport = {port}\nunit_id = 1\ntimeout_ms = 10\n\
             backoff_initial_ms = 30\nbackoff_max_ms = 300\nu_min = -2.0\nu_max = {u_max}\n\
             y = {{ kind = \"input\", address = 0, type = \"f32\", word_order = \"big\" }}\n\
             u = {{ kind = \"holding\", address = 0, type = \"f32\" }}\n\
             heartbeat = {{ kind = \"holding\", address = {} }}\n",
            if extra_map.is_empty() {
                "10"
            } else {
                extra_map
            }
        );
        let p = self.dir.join("scenario.toml");
        std::fs::write(&p, text).unwrap();
        p
    }

    /// A launch file running the scenario (`hil run` passes its run directory to the plant,
    /// which writes `modbus.json` there).
    fn launch(&self, _out: &Path) -> PathBuf {
        let text = format!(
            "stack = \"{}\"\nscenario = \"scenario.toml\"\n",
            self.names.stack()
        );
        let p = self.dir.join("launch.toml");
        std::fs::write(&p, text).unwrap();
        p
    }

    fn run_command(&self, out: &Path) -> Command {
        let mut c = Command::new(bin("hil"));
        c.arg("run")
            .arg(self.launch(out))
            .args(["--time-scale", &SCALE.to_string(), "--out"])
            .arg(out);
        c
    }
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

fn json(path: &Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

fn count(v: &Value, path: &str) -> u64 {
    let x = path.split('.').fold(v, |x, p| &x[p]);
    x.as_u64()
        .unwrap_or_else(|| panic!("field {path} is not a count: {x}"))
}

/// Every tick is a row, or was skipped after a host stall (the Modbus default `skip`: the
/// device's time went on; a loaded VM stalls now and then).
fn assert_rows_accounted(rows: &[TrajectoryRow], out: &Path, n: u64) {
    let skipped = count(&json(&out.join("report.json")), "skipped_ticks");
    assert_eq!(rows.len() as u64 + skipped, n, "rows + skipped ticks");
    assert!(skipped <= n / 20, "{skipped} skipped ticks of {n}");
}

fn trajectory(dir: &Path) -> Vec<TrajectoryRow> {
    read_csv(&std::fs::read_to_string(dir.join("trajectory.csv")).unwrap()).unwrap()
}

/// Every written command is finite and inside [lo, hi]; returns the largest.
fn assert_actuator_safe(written: &[f64], lo: f64, hi: f64) -> f64 {
    assert!(!written.is_empty(), "the device received no command");
    for (i, u) in written.iter().enumerate() {
        assert!(
            u.is_finite() && (lo..=hi).contains(u),
            "write {i} to the actuator was {u}, outside [{lo}, {hi}]"
        );
    }
    written.iter().copied().fold(f64::NEG_INFINITY, f64::max)
}

/// `hil probe modbus://127.0.0.1:PORT --map MAP`, to which a test adds its options.
fn probe(port: u16, map: &Path) -> Command {
    let mut c = Command::new(bin("hil"));
    c.args(["probe", &format!("modbus://127.0.0.1:{port}"), "--map"])
        .arg(map);
    c
}

fn print_round_trip(m: &Value, what: &str) {
    let r = &m["round_trip_us"];
    eprintln!(
        "{what}: modbus round trip µs p50 {} p90 {} p99 {} max {} ({} exchanges)",
        r["p50"], r["p90"], r["p99"], r["max"], r["count"]
    );
}

#[test]
fn the_loop_tracks_the_setpoint_through_the_device_like_through_the_emulator() {
    let case = Case::new("track");
    let port = free_port();
    let device = Device::start(&case.dir, port, DEVICE_PERIOD_S);
    let n = 1000;
    let sc = case.scenario(
        port,
        n,
        "[{ t = 0.0, value = 1.0 }, { t = 150.0, value = 3.0 }]",
        8.0,
        "",
    );
    let out = case.dir.join("run");
    check(
        &case.run_command(&out).output().unwrap(),
        "hil run (modbus)",
    );
    let rows = trajectory(&out);
    assert_rows_accounted(&rows, &out, n);
    // Settled before the step (149.7 s) and at the end (299.7 s), on both branches.
    for (k, want) in [(499u64, 1.0), (999, 3.0)] {
        // The row of tick k, or the last before it when k was skipped after a stall.
        let row = rows
            .iter()
            .rev()
            .find(|r| (r.t / 0.3).round() as u64 <= k)
            .expect("rows up to k");
        assert!(
            (row.y - want).abs() < TOLERANCE,
            "y({k}) = {} at t = {} (want {want})",
            row.y,
            row.t
        );
    }
    let report = json(&out.join("report.json"));
    let skipped = count(&report, "skipped_ticks");
    assert_eq!(count(&report, "samples") + skipped, n);
    assert_eq!(count(&report, "lost_samples"), 0);
    let m = json(&out.join("modbus.json"));
    print_round_trip(&m, "tracking");
    assert_eq!(count(&m, "counters.ticks"), n);
    // Every bad read the bridge counted reached the monitor flagged, and the rest were good.
    let failed = count(&m, "counters.failed_reads");
    // (A tick skipped after a host stall is read but not published.)
    let published_bad = count(&report, "quality.bad_read");
    assert!(
        published_bad <= failed && (skipped > 0 || published_bad == failed),
        "{published_bad} bad samples published, {failed} failed reads, {skipped} skipped ticks"
    );
    assert_eq!(count(&m, "counters.good_reads") + failed, n);
    // A loaded host makes the device miss its 10 ms answer now and then (12 % of reads
    // beside a 1 ms soak once); a broken link fails them all. y settled on both branches (above) shows it works.
    assert!(failed < n / 4, "{failed} failed reads in {n} ticks");
    // A round trip is timed when the write, the read and the heartbeat all completed.
    let (exchanges, good) = (
        count(&m, "round_trip_us.count"),
        count(&m, "counters.good_reads"),
    );
    let failed_writes = count(&m, "counters.failed_writes");
    assert!(
        exchanges <= good && exchanges + failed_writes >= good,
        "{exchanges} exchanges, {good} good reads, {failed_writes} failed writes"
    );
    let written = device.written();
    assert!(
        written.len() as u64 >= n,
        "{} writes for {n} ticks",
        written.len()
    );
    assert_actuator_safe(&written, -2.0, 8.0);
    // The device still runs: the probe reads the map back, heartbeat included (tick k
    // writes k + 1, so after the run it holds n unless the last writes failed).
    let probe = probe(port, &sc).output().unwrap();
    check(&probe, "hil probe");
    let text = String::from_utf8_lossy(&probe.stdout);
    let hb: u64 = text
        .lines()
        .find_map(|l| l.split("heartbeat = ").nth(1))
        .and_then(|v| v.split_whitespace().next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no heartbeat in the probe output:\n{text}"));
    assert!(
        hb <= n && hb + 10 >= n,
        "heartbeat register {hb} after {n} ticks"
    );
    assert!(
        text.contains("y = 3") || text.contains("y = 2.99"),
        "{text}"
    );
}

#[test]
fn the_loop_rides_through_a_device_restart_and_reports_the_outage() {
    let case = Case::new("outage");
    let port = free_port();
    let mut device = Device::start(&case.dir, port, DEVICE_PERIOD_S);
    let n = 1200;
    // The bridge's u_max clamps the 1 → 3 transient: u stays above 0.875 for about 16
    // ticks (16 commands clamped; `--nocapture` prints the count), peak about 1.19, the
    // steady state at y = 3 is u = 0.26. So some clamped writes land even when the
    // device misses reads there and the controller holds its
    // output (CI once saw a transient held three times peak at 1.106, under the former
    // u_max = 1.125). 0.875 is an f32, so the clamped value reaches the device exactly.
    let u_max = 0.875;
    case.scenario(
        port,
        n,
        "[{ t = 0.0, value = 1.0 }, { t = 30.0, value = 3.0 }]",
        u_max,
        "",
    );
    let out = case.dir.join("run");
    let mut run = case
        .run_command(&out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Two writes per tick: kill the device around tick 700, when the loop has settled at 3.
    let t0 = Instant::now();
    while device.written().len() < 1400 {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "the loop does not run"
        );
        assert!(run.try_wait().unwrap().is_none(), "hil run ended early");
        std::thread::sleep(Duration::from_millis(50));
    }
    device.kill();
    let killed_at = device.written().len();
    std::thread::sleep(Duration::from_millis(1500));
    device.spawn();
    let output = run.wait_with_output().unwrap();
    check(&output, "hil run (modbus, device restarted)");
    let rows = trajectory(&out);
    assert_rows_accounted(&rows, &out, n);
    assert!(rows.iter().all(|r| r.y.is_finite() && r.u.is_finite()));
    let end = rows.last().expect("rows").y;
    assert!(
        (end - 3.0).abs() < TOLERANCE,
        "y at the end = {end} (want 3 after the recovery)"
    );
    let report = json(&out.join("report.json"));
    let m = json(&out.join("modbus.json"));
    print_round_trip(&m, "outage");
    // 1.5 s without a device is 50 ticks of 30 ms; every one of them published as bad.
    let bad = count(&report, "bad_quality_samples");
    assert!(
        bad >= 30,
        "only {bad} bad-quality samples for a 1.5 s outage"
    );
    assert_eq!(count(&report, "quality.bad_read"), bad);
    // A tick skipped after a host stall is read (and may fail) but is not published.
    let failed = count(&m, "counters.failed_reads");
    let skipped = count(&report, "skipped_ticks");
    assert!(
        bad <= failed && failed <= bad + skipped,
        "{bad} bad, {failed} failed, {skipped} skipped"
    );
    assert!(count(&m, "link.reconnects") >= 1, "{m}");
    assert!(count(&m, "counters.failed_writes") >= 30, "{m}");
    assert!(m["counters"]["last_error"].is_string(), "{m}");
    let plant_log = std::fs::read_to_string(out.join("plant.log")).unwrap();
    assert!(plant_log.contains("reconnected at k = "), "{plant_log}");
    // The controller held its output while the samples were bad.
    assert!(
        count(&report, "loop_counts.held_commands") >= bad,
        "{report}"
    );
    let written = device.written();
    assert!(
        written.len() > killed_at + 200,
        "the restarted device got few writes"
    );
    let top = assert_actuator_safe(&written, -2.0, u_max);
    let clamped = count(&m, "counters.clamped_commands");
    let at_max = written.iter().filter(|&&u| u == u_max).count();
    eprintln!("outage: {clamped} commands clamped, {at_max} writes of u_max reached the device");
    assert_eq!(top, u_max, "the transient was clamped at u_max");
    assert!(clamped >= 1, "{m}");
}

#[test]
fn a_run_without_its_device_fails_in_one_line_and_its_report_names_the_field_link() {
    // No device listens on the port: every read fails, the plant publishes held values
    // flagged BAD_READ, and the run used to end with exit 0 and a normal-looking report.
    let case = Case::new("nodevice");
    let port = free_port();
    let n = 100;
    let sc = case.scenario(port, n, "[{ t = 0.0, value = 1.0 }]", 8.0, "");
    let out = case.dir.join("run");
    let o = case.run_command(&out).output().unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(1), "{stdout}\n{stderr}");
    // One line says why, naming the key, its value, the reads and the device.
    let why: Vec<&str> = stderr
        .lines()
        .filter(|l| l.starts_with("hil run: error: "))
        .collect();
    assert_eq!(why.len(), 1, "{stderr}");
    let device = format!("127.0.0.1:{port}");
    for needle in [
        "hil run: error: the run fails: only 0 of ",
        "had a good sensor sample, fewer than `[monitor] min_good_fraction` = 0.5",
        "failed reads (BAD_READ)",
        &format!("the plant is the Modbus device {device}: 0 good reads"),
    ] {
        assert!(why[0].contains(needle), "`{needle}` not in: {}", why[0]);
    }
    // The summary line still ends stdout, with the figures of the report.
    let last = stdout.lines().last().unwrap_or_default();
    assert!(
        last.starts_with("hil run: ")
            && last.contains("bad-quality samples")
            && last.ends_with("report.md"),
        "{stdout}"
    );
    let report = json(&out.join("report.json"));
    let skipped = count(&report, "skipped_ticks");
    assert_eq!(count(&report, "good_samples.good"), 0, "{report}");
    assert_eq!(count(&report, "good_samples.ticks"), n, "{report}");
    assert!(report["failed_check"].is_string(), "{report}");
    assert_eq!(report["plant_kind"], "modbus");
    assert_eq!(report["stack"], case.stack());
    // hil run merged the bridge's own account into the report.
    assert_eq!(report["plant"]["kind"], "modbus", "{report}");
    assert_eq!(report["plant"]["device"], device.as_str());
    assert_eq!(count(&report, "plant.counters.good_reads"), 0);
    assert_eq!(count(&report, "plant.counters.failed_reads") + skipped, n);
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in [
        "**The run fails**: only 0 of ",
        "| plant | modbus |",
        &format!("| stack | `{}` |", case.stack()),
        "## Plant: Modbus device",
        &format!("The plant is the device `{device}`"),
        "| good reads | 0 |",
        "| failed reads (link down, timeout, exception) |",
        "| failed connects |",
    ] {
        assert!(md.contains(needle), "missing `{needle}` in\n{md}");
    }

    // The check off: the same run, in the same directory, passes.
    let mut text = std::fs::read_to_string(&sc).unwrap();
    text.push_str("[monitor]\nmin_good_fraction = 0.0\n");
    std::fs::write(&sc, text).unwrap();
    let o = case.run_command(&out).output().unwrap();
    check(&o, "hil run (modbus, no device, min_good_fraction = 0)");
    let report = json(&out.join("report.json"));
    assert!(report["failed_check"].is_null(), "{report}");
    assert_eq!(count(&report, "good_samples.good"), 0);
}

#[test]
fn malformed_maps_and_offline_or_lockstep_runs_are_refused_clearly() {
    let case = Case::new("refuse");
    let port = free_port();
    // The heartbeat on register 1 overlaps u (holding 0..=1).
    let bad = case.scenario(port, 100, "[{ t = 0.0, value = 1.0 }]", 8.0, "1");
    let out = Command::new(bin("hil"))
        .args(["run"])
        .arg(&bad)
        .args(["--time-scale", "10", "--stack"])
        .arg(case.names.stack())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("scenario.toml: field `plant.modbus.heartbeat.address` = 1")
            && err.contains("overlaps u (registers 0..=1) in the holding table"),
        "{err}"
    );
    let good = case.scenario(port, 100, "[{ t = 0.0, value = 1.0 }]", 8.0, "");
    let out = Command::new(bin("hil"))
        .arg("simulate")
        .arg(&good)
        .arg("--out")
        .arg(case.dir.join("sim"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("field `plant.kind` = \"modbus\"")
            && err.contains("cannot be simulated offline"),
        "{err}"
    );
    let out = Command::new(bin("hil-plant"))
        .arg("--scenario")
        .arg(&good)
        .args(["--stack", case.names.stack(), "--lockstep"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("not --lockstep"), "{err}");
    // A map file of its own that writes the actuator to an input register.
    let map = case.dir.join("map.toml");
    std::fs::write(
        &map,
        "host = \"127.0.0.1\"\nport = 502\ntimeout_ms = 10\nbackoff_initial_ms = 30\n\
         backoff_max_ms = 300\nu_min = -2.0\nu_max = 8.0\n\
         y = { kind = \"input\", address = 0, type = \"f32\" }\n\
         u = { kind = \"input\", address = 4, type = \"i16\", scale = 0.001 }\n\
         heartbeat = { kind = \"holding\", address = 10 }\n",
    )
    .unwrap();
    let out = probe(port, &map).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("field `u.kind` = \"input\"") && err.contains("holding register"),
        "{err}"
    );
}

#[test]
fn the_probe_tries_again_until_the_device_answers_and_names_each_failed_attempt() {
    let case = Case::new("probeagain");
    // Installed before the probe's clock starts (100 attempts last about 30 s).
    hil_tests::device::ensure_pymodbus();
    let port = free_port();
    let sc = case.scenario(port, 100, "[{ t = 0.0, value = 1.0 }]", 8.0, "");
    // Nobody listens: both attempts fail, each named, and the last is shown on stdout.
    let out = probe(port, &sc).args(["--attempts", "2"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(
        stderr.contains("hil probe: attempt 1 of 2: cannot connect to 127.0.0.1:")
            && stderr.contains("hil probe: failed on attempt 2 of 2"),
        "{stderr}"
    );
    assert_eq!(
        stdout.matches("FAILED: cannot connect").count(),
        3,
        "{stdout}"
    );
    // The device comes up while the probe is retrying (its first attempts, 30, 60, 120 ms
    // apart, meet a closed port): it answers, and stdout is the usual table.
    let probing = probe(port, &sc)
        .args(["--attempts", "100"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let _device = Device::start(&case.dir, port, DEVICE_PERIOD_S);
    let out = probing.wait_with_output().unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr),
    );
    assert!(out.status.success(), "{stdout}{stderr}");
    assert!(!stdout.contains("FAILED"), "{stdout}");
    assert!(stdout.contains("round trip"), "{stdout}");
    let answered = stderr
        .lines()
        .find_map(|l| l.strip_prefix("hil probe: answered on attempt "))
        .and_then(|l| l.split_whitespace().next()?.parse::<u32>().ok())
        .unwrap_or_else(|| panic!("no retry reported: {stderr}"));
    assert!(answered >= 2, "{stderr}");
    assert_eq!(
        stderr.matches("trying again").count() as u32,
        answered - 1,
        "{stderr}"
    );
    // A count out of range is refused before anything is tried.
    let out = probe(port, &sc).args(["--attempts", "0"]).output().unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--attempts") && err.contains("1..=100"),
        "{err}"
    );
}
