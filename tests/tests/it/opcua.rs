//! End-to-end tests of the OPC UA plant: `hil run` with the real processes and `[plant]
//! kind = "opcua"`, against `tools/cstr_opcua_device.py`, an OPC UA server no one here wrote
//! (Python asyncua) that is the CSTR, on a free loopback port per test.
//!
//! The device integrates the reactor on its own clock at the scaled period (10 sub-steps)
//! and logs every value written to its actuator node. It takes about 5 s to listen, so each
//! test starts one device and asks several questions of it. Every stack has its own name
//! and iceoryx2 domain, and its files are removed when the test passes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use hil_common::trajectory::{TrajectoryRow, read_csv};
use hil_tests::device::free_port;
use hil_tests::opcua_device::{OpcuaDevice, make_certs};
use hil_tests::{StackDir, bin};
use serde_json::Value;

/// Time scale of the runs: 0.3 s / 10 = a 30 ms period.
const SCALE: f64 = 10.0;
/// The device's period, s.
const DEVICE_PERIOD: &str = "0.03";
/// Settled tracking tolerance, units of y (the Modbus tests').
const TOLERANCE: f64 = 1e-3;

struct Case(StackDir);

impl std::ops::Deref for Case {
    type Target = StackDir;
    fn deref(&self) -> &StackDir {
        &self.0
    }
}

impl Case {
    fn new(test: &str) -> Self {
        Self(StackDir::new("o", test))
    }

    /// A UHPC (fig 4's tuning) scenario `file` on the server at `endpoint`; `map` adds keys
    /// to the `[plant.opcua]` table (before its sub-tables), `tables` sub-tables after it.
    fn scenario(
        &self,
        file: &str,
        endpoint: &str,
        samples: u64,
        steps: &str,
        map: &str,
        tables: &str,
    ) -> PathBuf {
        let text = format!(
            "name = \"opcua\"\nsamples = {samples}\n\
             [controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10.0\n\
             [reference]\nsteps = {steps}\n\
             [plant]\nkind = \"opcua\"\nx2_range = [-1.0, 8.0]\n\
             [plant.opcua]\nendpoint = \"{endpoint}\"\ntimeout_ms = 10\n\
             backoff_initial_ms = 30\nbackoff_max_ms = 300\nu_min = -2.0\nu_max = 8.0\n{map}\n\
             y = {{ node = \"ns=2;s=Reactor.Temperature\" }}\n\
             heartbeat = {{ node = \"ns=2;s=Reactor.Heartbeat\" }}\n\
             [plant.opcua.u]\nnode = \"ns=2;s=Reactor.Cooling\"\ntype = \"double\"\n{tables}"
        );
        let p = self.dir.join(file);
        std::fs::write(&p, text).unwrap();
        p
    }

    fn run(&self, scenario: &Path, out: &Path) -> Command {
        let launch = self.dir.join(format!(
            "{}-launch.toml",
            scenario.file_stem().unwrap().to_string_lossy()
        ));
        std::fs::write(
            &launch,
            format!(
                "stack = \"{}\"\nscenario = \"{}\"\n",
                self.names.stack(),
                scenario.display()
            ),
        )
        .unwrap();
        let mut c = Command::new(bin("hil"));
        c.arg("run")
            .arg(&launch)
            .args(["--time-scale", &SCALE.to_string(), "--out"])
            .arg(out);
        c
    }
}

fn text(o: &Output) -> String {
    format!(
        "status {}\nstdout:\n{}\nstderr:\n{}",
        o.status,
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn check(o: &Output, what: &str) {
    assert!(o.status.success(), "{what} failed: {}", text(o));
}

fn json(path: &Path) -> Value {
    let t = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&t).unwrap()
}

fn count(v: &Value, path: &str) -> u64 {
    let x = path.split('.').fold(v, |x, p| &x[p]);
    x.as_u64()
        .unwrap_or_else(|| panic!("field {path} is not a count: {x}"))
}

fn trajectory(dir: &Path) -> Vec<TrajectoryRow> {
    read_csv(&std::fs::read_to_string(dir.join("trajectory.csv")).unwrap()).unwrap()
}

/// The row of tick k, or the last before it when k was skipped after a host stall.
fn y_at(rows: &[TrajectoryRow], k: u64) -> f64 {
    rows.iter()
        .rev()
        .find(|r| (r.t / 0.3).round() as u64 <= k)
        .expect("rows up to k")
        .y
}

fn probe(args: &[&str]) -> Output {
    Command::new(bin("hil"))
        .arg("probe")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn the_loop_tracks_the_setpoint_through_an_opcua_server_and_the_server_sees_the_heartbeat() {
    let case = Case::new("track");
    let device = OpcuaDevice::start(
        &case.dir,
        free_port(),
        &["--period", DEVICE_PERIOD, "--substeps", "10"],
    );
    let n = 1000;
    let sc = case.scenario(
        "scenario.toml",
        &device.endpoint(),
        n,
        "[{ t = 0.0, value = 1.0 }, { t = 150.0, value = 3.0 }]",
        "",
        "",
    );
    let out = case.dir.join("run");
    check(&case.run(&sc, &out).output().unwrap(), "hil run (opcua)");
    let rows = trajectory(&out);
    let report = json(&out.join("report.json"));
    let skipped = count(&report, "skipped_ticks");
    assert_eq!(rows.len() as u64 + skipped, n, "rows + skipped ticks");
    assert_eq!(count(&report, "lost_samples"), 0);
    // Settled on both branches, as over Modbus and in the emulator.
    for (k, want) in [(499u64, 1.0), (999, 3.0)] {
        let y = y_at(&rows, k);
        assert!((y - want).abs() < TOLERANCE, "y({k}) = {y} (want {want})");
    }
    let m = json(&out.join("opcua.json"));
    // hil run merged the plant's account into the report.
    assert_eq!(report["plant"]["kind"], "opcua", "{report}");
    assert_eq!(report["plant"]["counters"], m["counters"], "{report}");
    let md = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(
        md.contains("## Plant: OPC UA server") && md.contains("statuses of y"),
        "{md}"
    );
    eprintln!(
        "opcua round trip p50 {} µs, p99 {} µs; value age p50 {} µs",
        m["round_trip_us"]["p50"], m["round_trip_us"]["p99"], m["value_age_us"]["p50"]
    );
    assert_eq!(count(&m, "counters.ticks"), n);
    assert_eq!(m["security"], "None/None, anonymous");
    let (good, failed, doubtful) = (
        count(&m, "counters.good_reads"),
        count(&m, "counters.failed_reads"),
        count(&m, "counters.doubtful_reads"),
    );
    assert_eq!(good + failed + doubtful, n, "{m}");
    // A loaded host makes the server miss its 10 ms answer now and then; a broken link
    // fails them all.
    assert!(failed + doubtful < n / 4, "{m}");
    // Every read that came back carried its status and a timestamp.
    let statuses: u64 = m["statuses"]
        .as_object()
        .unwrap()
        .values()
        .map(|v| v.as_u64().unwrap())
        .sum();
    assert_eq!(statuses, good + doubtful, "{m}");
    assert_eq!(count(&m, "value_age_us.count"), statuses, "{m}");
    assert!(m["last_source_timestamp"].is_string(), "{m}");
    // Every bad read reached the monitor flagged (a skipped tick is read, not published).
    let bad = count(&report, "quality.bad_read");
    assert!(
        bad <= failed + doubtful && bad + skipped >= failed + doubtful,
        "{report}"
    );
    let written = device.written();
    assert!(
        written.len() as u64 >= n,
        "{} writes for {n} ticks",
        written.len()
    );
    assert!(
        written
            .iter()
            .all(|u| u.is_finite() && (-2.0..=8.0).contains(u))
    );
    // The server saw the heartbeat change on (nearly) every tick.
    let seen: u64 = device
        .read("ns=2;s=Reactor.HeartbeatsSeen")
        .parse()
        .unwrap();
    assert!(
        seen + 10 >= n && seen <= n + 1,
        "the server saw {seen} heartbeats in {n} ticks"
    );
    // The probe reads the map back: y settled at 3, the heartbeat the last tick's.
    let p = probe(&[&device.endpoint(), "--map", sc.to_str().unwrap()]);
    check(&p, "hil probe --map");
    let t = String::from_utf8_lossy(&p.stdout);
    assert!(t.contains("→  y = 2.99") || t.contains("→  y = 3"), "{t}");
    assert!(t.contains("UInt16(") && t.contains("round trip"), "{t}");
    // And browses the address space to find the ids.
    let b = probe(&[&device.endpoint(), "--browse", "ns=2;s=Reactor"]);
    check(&b, "hil probe --browse");
    let t = String::from_utf8_lossy(&b.stdout);
    for want in [
        "ns=2;s=Reactor.Temperature",
        "ns=2;i=1001",
        "2:Cooling",
        "Variable",
        "UInt16",
    ] {
        assert!(t.contains(want), "{want}: {t}");
    }
}

#[test]
fn sign_and_encrypt_with_a_user_connects_and_wrong_certificates_or_passwords_are_refused() {
    let case = Case::new("secure");
    let certs = case.dir.join("pki");
    let prints = make_certs(&certs);
    let thumb = |name: &str| {
        prints
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, t)| t.clone())
            .unwrap_or_else(|| panic!("no {name} in {prints:?}"))
    };
    std::fs::write(case.dir.join("users.txt"), "operator:s3cret\n").unwrap();
    std::fs::write(case.dir.join("password"), "s3cret\n").unwrap();
    std::fs::write(case.dir.join("wrong-password"), "guess\n").unwrap();
    std::fs::create_dir_all(case.dir.join("server-trust")).unwrap();
    std::fs::copy(
        certs.join("server.der"),
        case.dir.join("server-trust/server.der"),
    )
    .unwrap();
    let p = |f: &str| certs.join(f).display().to_string();
    let device = OpcuaDevice::start(
        &case.dir,
        free_port(),
        &[
            "--period",
            DEVICE_PERIOD,
            "--security",
            "sign-encrypt",
            "--cert",
            &p("server.der"),
            "--key",
            &p("server_key.pem"),
            "--trusted",
            &p("trusted"),
            "--users",
            &case.dir.join("users.txt").display().to_string(),
        ],
    );
    let security = |cert: &str, trust: &str, password: &str| {
        format!(
            "[plant.opcua.security]\npolicy = \"basic256sha256\"\nmode = \"sign_and_encrypt\"\n\
             certificate = \"pki/{cert}.der\"\nprivate_key = \"pki/{cert}_key.pem\"\n{trust}\n\
             [plant.opcua.user]\nname = \"operator\"\npassword_file = \"{password}\"\n"
        )
    };
    let steps = "[{ t = 0.0, value = 1.0 }]";
    // Trusted by a directory of server certificates: the run is as good as in the clear.
    let sc = case.scenario(
        "secure.toml",
        &device.endpoint(),
        200,
        steps,
        "",
        &security(
            "client",
            "trusted_server_certs = \"server-trust\"",
            "password",
        ),
    );
    let out = case.dir.join("run");
    check(
        &case.run(&sc, &out).output().unwrap(),
        "hil run (SignAndEncrypt)",
    );
    let m = json(&out.join("opcua.json"));
    assert_eq!(
        m["security"], "Basic256Sha256/SignAndEncrypt, user operator",
        "{m}"
    );
    assert!(count(&m, "counters.good_reads") >= 150, "{m}");
    // The password never reaches the run directory.
    for f in [
        "scenario.toml",
        "report.md",
        "report.json",
        "opcua.json",
        "plant.log",
    ] {
        let t = std::fs::read_to_string(out.join(f)).unwrap_or_default();
        assert!(!t.contains("s3cret"), "{f} holds the password");
    }
    // Pinned by thumbprint: the probe reads the map.
    let pinned = case.scenario(
        "pinned.toml",
        &device.endpoint(),
        10,
        steps,
        "",
        &security(
            "client",
            &format!("server_thumbprint = \"{}\"", thumb("server")),
            "password",
        ),
    );
    let o = probe(&[&device.endpoint(), "--map", pinned.to_str().unwrap()]);
    check(&o, "hil probe (pinned)");
    // Each refusal is named, before the run starts, and the run does not start.
    for (file, cert, trust, password, want) in [
        (
            "wrong-pin.toml",
            "client",
            format!("server_thumbprint = \"{}\"", thumb("client")),
            "password",
            "is not trusted",
        ),
        (
            "wrong-cert.toml",
            "wrong_client",
            "trusted_server_certs = \"server-trust\"".to_string(),
            "password",
            "does not trust the client's certificate",
        ),
        (
            "wrong-password.toml",
            "client",
            "trusted_server_certs = \"server-trust\"".to_string(),
            "wrong-password",
            "refused user operator",
        ),
    ] {
        let sc = case.scenario(
            file,
            &device.endpoint(),
            50,
            steps,
            "",
            &security(cert, &trust, password),
        );
        let out = case.dir.join(format!("run-{file}"));
        let o = case.run(&sc, &out).output().unwrap();
        let t = text(&o);
        // The plant refuses (bad input, exit 2) and the run fails naming it (exit 1, as
        // for every process that ends before it is ready).
        assert_eq!(o.status.code(), Some(1), "{file}: {t}");
        assert!(
            t.contains(want) && t.contains("plant ended (exit 2) before it was ready"),
            "{file}: {t}"
        );
        // The probe says the same, and fails.
        let p = probe(&[
            &device.endpoint(),
            "--map",
            sc.to_str().unwrap(),
            "--attempts",
            "1",
        ]);
        assert_eq!(p.status.code(), Some(1), "{file}: {}", text(&p));
        assert!(text(&p).contains(want), "{file}: {}", text(&p));
    }
}

#[test]
fn the_loop_rides_through_a_server_restart_and_reports_the_outage() {
    let case = Case::new("outage");
    let mut device = OpcuaDevice::start(
        &case.dir,
        free_port(),
        &["--period", DEVICE_PERIOD, "--substeps", "10"],
    );
    let n = 1200;
    let sc = case.scenario(
        "scenario.toml",
        &device.endpoint(),
        n,
        "[{ t = 0.0, value = 1.0 }, { t = 30.0, value = 3.0 }]",
        "",
        "",
    );
    let out = case.dir.join("run");
    let mut run = case
        .run(&sc, &out)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Two writes per tick: kill the server around tick 300, once the loop settled at 3.
    let t0 = Instant::now();
    while device.written().len() < 600 {
        assert!(
            t0.elapsed() < Duration::from_secs(90),
            "the loop does not run"
        );
        assert!(run.try_wait().unwrap().is_none(), "hil run ended early");
        std::thread::sleep(Duration::from_millis(50));
    }
    device.kill();
    let killed_at = device.written().len();
    std::thread::sleep(Duration::from_millis(1000));
    // asyncua takes seconds to listen again: the outage is that long.
    device.spawn();
    let o = run.wait_with_output().unwrap();
    check(&o, "hil run (opcua, server restarted)");
    let rows = trajectory(&out);
    assert!(rows.iter().all(|r| r.y.is_finite() && r.u.is_finite()));
    let end = rows.last().expect("rows").y;
    assert!(
        (end - 3.0).abs() < TOLERANCE,
        "y at the end = {end} (want 3)"
    );
    let report = json(&out.join("report.json"));
    let m = json(&out.join("opcua.json"));
    let bad = count(&report, "bad_quality_samples");
    assert!(
        bad >= 30,
        "only {bad} bad-quality samples for an outage of seconds"
    );
    assert_eq!(count(&report, "quality.bad_read"), bad);
    let failed = count(&m, "counters.failed_reads");
    let skipped = count(&report, "skipped_ticks");
    assert!(
        bad <= failed + count(&m, "counters.doubtful_reads") && failed <= bad + skipped,
        "{m}"
    );
    assert!(count(&m, "link.connection_losses") >= 1, "{m}");
    assert!(count(&m, "link.reconnects") >= 1, "{m}");
    assert!(count(&m, "counters.failed_writes") >= 30, "{m}");
    let log = std::fs::read_to_string(out.join("plant.log")).unwrap();
    assert!(
        log.contains("lost at k = ") && log.contains("reconnected at k = "),
        "{log}"
    );
    // The controller held its output while the samples were bad.
    assert!(
        count(&report, "loop_counts.held_commands") >= bad,
        "{report}"
    );
    assert!(
        device.written().len() > killed_at + 200,
        "the restarted server got few writes"
    );
}

#[test]
fn unknown_nodes_wrong_types_lockstep_and_a_tight_timeout_are_refused_before_the_run() {
    let case = Case::new("refuse");
    let device = OpcuaDevice::start(&case.dir, free_port(), &["--period", DEVICE_PERIOD]);
    let e = device.endpoint();
    let steps = "[{ t = 0.0, value = 1.0 }]";
    for (file, map, tables, want) in [
        (
            "no-node.toml",
            "",
            "",
            "field `plant.opcua.u.node` = \"ns=2;s=Reactor.Nope\": the server has no such node",
        ),
        (
            "float.toml",
            "",
            "",
            "field `plant.opcua.u.node` = \"ns=2;s=Reactor.Cooling\": the node's data type is Double, expected Float (u.type)",
        ),
        (
            "heartbeat.toml",
            "",
            "",
            "field `plant.opcua.heartbeat.node` = \"ns=2;s=Reactor.Temperature\": the node's data type is Double, expected UInt16",
        ),
    ] {
        let sc = case.scenario(file, &e, 50, steps, map, tables);
        let text_of = std::fs::read_to_string(&sc).unwrap();
        let edited = match file {
            "no-node.toml" => text_of.replace("ns=2;s=Reactor.Cooling", "ns=2;s=Reactor.Nope"),
            "float.toml" => text_of.replace("type = \"double\"", "type = \"float\""),
            _ => text_of.replace(
                "heartbeat = { node = \"ns=2;s=Reactor.Heartbeat\" }",
                "heartbeat = { node = \"ns=2;s=Reactor.Temperature\" }",
            ),
        };
        // (the heartbeat case: y and the heartbeat on one node is refused by validation)
        let edited = if file == "heartbeat.toml" {
            edited.replace(
                "y = { node = \"ns=2;s=Reactor.Temperature\" }",
                "y = { node = \"ns=2;i=1001\" }",
            )
        } else {
            edited
        };
        std::fs::write(&sc, edited).unwrap();
        let out = case.dir.join(format!("run-{file}"));
        let o = case.run(&sc, &out).output().unwrap();
        let t = text(&o);
        assert_eq!(o.status.code(), Some(1), "{file}: {t}");
        assert!(
            t.contains(want) && t.contains("plant ended (exit 2) before it was ready"),
            "{file}: want {want}\n{t}"
        );
    }
    let sc = case.scenario("ok.toml", &e, 50, steps, "", "");
    let lock = Command::new(bin("hil"))
        .args(["run", sc.to_str().unwrap(), "--lockstep", "--out"])
        .arg(case.dir.join("run-lockstep"))
        .output()
        .unwrap();
    assert_eq!(lock.status.code(), Some(2), "{}", text(&lock));
    assert!(
        text(&lock).contains("an OPC UA plant runs on the device's own clock"),
        "{}",
        text(&lock)
    );
    let tight = case.scenario("tight.toml", &e, 50, steps, "", "");
    let t = std::fs::read_to_string(&tight)
        .unwrap()
        .replace("timeout_ms = 10", "timeout_ms = 20");
    std::fs::write(&tight, t).unwrap();
    let o = case
        .run(&tight, &case.dir.join("run-tight"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        text(&o).contains("field `plant.opcua.timeout_ms` = 20: two exchanges"),
        "{}",
        text(&o)
    );
}

#[test]
fn bad_and_uncertain_statuses_and_stale_values_are_counted_as_bad_quality_samples() {
    let case = Case::new("status");
    let device = OpcuaDevice::start(
        &case.dir,
        free_port(),
        &[
            "--period",
            DEVICE_PERIOD,
            "--bad-every",
            "5",
            "--uncertain-every",
            "7",
        ],
    );
    let n = 300;
    let sc = case.scenario(
        "scenario.toml",
        &device.endpoint(),
        n,
        "[{ t = 0.0, value = 1.0 }]",
        "",
        "",
    );
    let out = case.dir.join("run");
    check(&case.run(&sc, &out).output().unwrap(), "hil run (statuses)");
    let m = json(&out.join("opcua.json"));
    let report = json(&out.join("report.json"));
    let st = &m["statuses"];
    let (bad, uncertain) = (
        st["BadSensorFailure"].as_u64().unwrap_or(0),
        st["UncertainLastUsableValue"].as_u64().unwrap_or(0),
    );
    // The device marks one step in 5 Bad and one in 7 Uncertain, on its own clock.
    assert!(bad >= n / 10 && uncertain >= n / 14, "{m}");
    let doubtful = count(&m, "counters.doubtful_reads");
    assert_eq!(doubtful, bad + uncertain + count(&m, "stale_reads"), "{m}");
    // Each reached the monitor as a bad-quality sample (a skipped tick is not published).
    let published = count(&report, "quality.bad_read");
    let skipped = count(&report, "skipped_ticks");
    let failed = count(&m, "counters.failed_reads");
    assert!(
        published <= doubtful + failed && published + skipped >= doubtful + failed,
        "{published} published, {doubtful} doubtful, {failed} failed, {skipped} skipped"
    );
    assert!(
        count(&report, "loop_counts.held_commands") >= published,
        "{report}"
    );
    drop(device);
    // A value whose source timestamp stopped is stale after max_age_ms.
    let frozen = OpcuaDevice::start(
        &case.dir,
        free_port(),
        &["--period", DEVICE_PERIOD, "--freeze-timestamps"],
    );
    let sc = case.scenario(
        "frozen.toml",
        &frozen.endpoint(),
        100,
        "[{ t = 0.0, value = 1.0 }]",
        "max_age_ms = 300",
        "",
    );
    let out = case.dir.join("run-frozen");
    let o = case.run(&sc, &out).output().unwrap();
    // Held values are not a loop: the run fails on `[monitor] min_good_fraction`.
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    assert!(text(&o).contains("min_good_fraction"), "{}", text(&o));
    let m = json(&out.join("opcua.json"));
    // Fresh for max_age_ms after the first publication, stale from then on.
    assert!(count(&m, "stale_reads") >= 80, "{m}");
    assert!(count(&m, "counters.good_reads") <= 15, "{m}");
    assert!(
        m["counters"]["last_error"]
            .as_str()
            .unwrap_or("")
            .contains("older than max_age_ms = 300"),
        "{m}"
    );
}
