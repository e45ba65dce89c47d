//! A run's record after the run: `hil export RUN --mcap FILE` read back by an independent
//! MCAP reader (the Python `mcap` package, installed by the test), a cut record refused
//! with its offset or salvaged on request, and `hil replay` into a fresh monitor that
//! writes the original trajectory again, byte for byte; a controller regression-tested
//! against a recorded run, open loop (`hil replay --controller-under-test`).

use std::collections::BTreeMap;
use std::process::Command;

use hil_monitor::record::read_file;
use hil_tests::{StackDir, bin, ensure_python_package};

const MCAP_PY: &str = "mcap==1.6.0";

/// Counts per topic from the record itself.
fn counts_of(run: &std::path::Path) -> BTreeMap<String, u64> {
    let mut m = BTreeMap::new();
    for r in read_file(&run.join("samples.bin")).unwrap() {
        let t = hil_monitor::mcap_export::topic_of(&r.sample).0;
        *m.entry(t.to_string()).or_default() += 1;
    }
    m
}

/// `hil run` of fig4 with `samples` ticks under `mode` (e.g. `--lockstep`) on the case's
/// stack; returns the scenario and the run directory.
fn record(
    case: &StackDir,
    samples: u64,
    mode: &[&str],
) -> (std::path::PathBuf, std::path::PathBuf) {
    record_with(case, samples, mode, "")
}

/// [`record`] with `extra` appended to the scenario.
fn record_with(
    case: &StackDir,
    samples: u64,
    mode: &[&str],
    extra: &str,
) -> (std::path::PathBuf, std::path::PathBuf) {
    let sc = case.fig4_scenario(samples, extra);
    let run = case.dir.join("run");
    let o = Command::new(bin("hil"))
        .args(["run", sc.to_str().unwrap()])
        .args(mode)
        .arg("--stack")
        .arg(case.stack())
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    (sc, run)
}

#[test]
fn a_run_exported_to_mcap_reads_back_in_an_independent_reader() {
    ensure_python_package("mcap", MCAP_PY);
    let case = StackDir::new("x", "mcap");
    let (_, run) = record(&case, 300, &["--time-scale", "100"]);
    let file = case.dir.join("run.mcap");
    let o = Command::new(bin("hil"))
        .args([
            "export",
            run.to_str().unwrap(),
            "--mcap",
            file.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let want = counts_of(&run);
    assert!(
        want["/sensor"] >= 300 && want["/command"] >= 300,
        "{want:?}"
    );

    let script = r#"
import json, sys
from mcap.reader import make_reader
with open(sys.argv[1], "rb") as f:
    r = make_reader(f)
    summary = r.get_summary()
    chans = {c.id: c for c in summary.channels.values()}
    schemas = {s.id: s for s in summary.schemas.values()}
    counts = {}
    bad = 0
    for schema, channel, message in r.iter_messages():
        counts[channel.topic] = counts.get(channel.topic, 0) + 1
        d = json.loads(message.data)
        if channel.topic == "/sensor" and not ("y" in d and "k" in d and message.publish_time == d["t_pub_ns"]):
            bad += 1
    f.seek(0)
    r = make_reader(f)
    attachments = sorted(a.name for a in r.iter_attachments())
    f.seek(0)
    r = make_reader(f)
    metadata = {m.name: dict(m.metadata) for m in r.iter_metadata()}
print(json.dumps({
    "channels": sorted(c.topic for c in chans.values()),
    "encodings": sorted({(c.message_encoding, schemas[c.schema_id].encoding) for c in chans.values()}),
    "schema_names": sorted({schemas[c.schema_id].name for c in chans.values()}),
    "counts": counts, "bad": bad, "attachments": attachments, "metadata": metadata,
}))
"#;
    let o = Command::new("python3")
        .args(["-c", script, file.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(
        v["channels"],
        serde_json::json!([
            "/command",
            "/sensor",
            "/setpoint",
            "/stats/controller",
            "/stats/plant"
        ])
    );
    assert_eq!(v["encodings"], serde_json::json!([["json", "jsonschema"]]));
    assert_eq!(
        v["schema_names"],
        serde_json::json!([
            "hil.ActuatorCommand",
            "hil.SensorSample",
            "hil.Setpoint",
            "hil.Stats"
        ])
    );
    for (topic, n) in &want {
        assert_eq!(v["counts"][topic].as_u64(), Some(*n), "{topic}: {v}");
    }
    assert_eq!(v["bad"], 0);
    assert_eq!(
        v["attachments"],
        serde_json::json!(["report.json", "report.md", "scenario.toml"])
    );
    let total: u64 = want.values().sum();
    assert_eq!(v["metadata"]["hil.run"]["messages"], total.to_string());
}

#[test]
fn a_cut_record_is_refused_with_its_offset_and_salvaged_on_request() {
    let case = StackDir::new("x", "mcapcut");
    let (_, run) = record(&case, 50, &["--lockstep"]);
    let bin_path = run.join("samples.bin");
    let len = std::fs::metadata(&bin_path).unwrap().len();
    std::fs::OpenOptions::new()
        .write(true)
        .open(&bin_path)
        .unwrap()
        .set_len(len - 5)
        .unwrap();
    let file = case.dir.join("cut.mcap");
    let o = Command::new(bin("hil"))
        .args([
            "export",
            run.to_str().unwrap(),
            "--mcap",
            file.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("file ends inside the record at byte"), "{err}");
    assert!(err.contains("--salvage"), "{err}");
    assert!(!file.exists());
    let o = Command::new(bin("hil"))
        .args([
            "export",
            run.to_str().unwrap(),
            "--mcap",
            file.to_str().unwrap(),
            "--salvage",
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).contains("breaks at byte"));
    assert!(file.exists());
    // A directory that is not a run.
    let o = Command::new(bin("hil"))
        .args([
            "export",
            case.dir.join("nope").to_str().unwrap(),
            "--mcap",
            "x.mcap",
        ])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("no such file or directory") && err.contains("give a run directory"),
        "{err}"
    );
}

/// A lockstep monitor on `again`'s stack fed by `hil replay RECORD`; returns its run
/// directory once both ended.
fn replay_into_a_monitor(
    sc: &std::path::Path,
    record: &std::path::Path,
    again: &StackDir,
) -> std::path::PathBuf {
    let out = again.dir.join("run");
    let monitor = Command::new(bin("hil-monitor"))
        .args(["--scenario", sc.to_str().unwrap(), "--lockstep", "--stack"])
        .arg(again.stack())
        .arg("--out")
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // Killed if the test fails before it ends by itself.
    struct Reap(Option<std::process::Child>);
    impl Drop for Reap {
        fn drop(&mut self) {
            if let Some(c) = &mut self.0 {
                let _ = c.kill();
                let _ = c.wait();
            }
        }
    }
    let mut monitor = Reap(Some(monitor));
    let o = Command::new(bin("hil"))
        .args([
            "replay",
            record.to_str().unwrap(),
            "--wait-monitor",
            "20",
            "--stack",
        ])
        .arg(again.stack())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // Heard, and said so; no warning.
    assert!(
        String::from_utf8_lossy(&o.stdout).contains("heard by monitor (pid"),
        "{}",
        String::from_utf8_lossy(&o.stdout)
    );
    assert!(!String::from_utf8_lossy(&o.stderr).contains("nobody listened"));
    let m = monitor.0.take().unwrap().wait_with_output().unwrap();
    assert!(m.status.success(), "{}", String::from_utf8_lossy(&m.stderr));
    out
}

#[test]
fn a_replayed_run_is_recorded_again_identically_by_a_monitor() {
    let orig = StackDir::new("x", "replay_a");
    let again = StackDir::new("x", "replay_b");
    let (sc, run) = record(&orig, 300, &["--lockstep"]);
    let out = replay_into_a_monitor(&sc, &run, &again);
    let a = std::fs::read_to_string(run.join("trajectory.csv")).unwrap();
    let b = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert_eq!(a.lines().count(), 301, "header + 300 rows");
    assert!(a == b, "the replayed trajectory differs");
    let ra: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("report.json")).unwrap()).unwrap();
    let rb: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    for k in [
        "samples",
        "lost_samples",
        "deadline_misses",
        "indices",
        "services",
    ] {
        assert_eq!(ra[k], rb[k], "{k}");
    }
    // Bad pace, and a stack nobody listens on.
    let o = Command::new(bin("hil"))
        .args(["replay", run.to_str().unwrap(), "--speed", "0"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--speed 0"));
    let o = Command::new(bin("hil"))
        .args([
            "replay",
            run.to_str().unwrap(),
            "--wait-monitor",
            "0.2",
            "--stack",
        ])
        .arg(again.stack())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no monitor is ready"));
}

#[test]
fn a_replay_nobody_listens_to_says_so_and_exits_1() {
    let orig = StackDir::new("r2", "replay_rec");
    let empty = StackDir::new("r2", "replay_void");
    let (_, run) = record(&orig, 300, &["--lockstep"]);
    let o = Command::new(bin("hil"))
        .args(["replay", run.to_str().unwrap(), "--speed", "100", "--stack"])
        .arg(empty.stack())
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(1), "{stdout}\n{stderr}");
    // Every sample went out, to no one: the warning names the stack, says nobody listened
    // and how to start a monitor for this run (its scenario and its time mode).
    assert!(stdout.contains("samples of"), "{stdout}");
    let warning = stderr
        .lines()
        .find(|l| l.starts_with("hil replay: warning: nobody listened"))
        .unwrap_or_else(|| panic!("no warning: {stderr}"));
    for needle in [
        format!("on stack `{}`", empty.stack()),
        "no monitor, controller or other subscriber".to_string(),
        format!(
            "hil-monitor --scenario {} --stack {}",
            run.join("scenario.toml").display(),
            empty.stack()
        ),
        "--lockstep".to_string(),
        "--wait-monitor".to_string(),
    ] {
        assert!(warning.contains(&needle), "`{needle}` missing: {warning}");
    }
}

/// The records of an MCAP file as JSON messages, with their receive times.
fn mcap_messages(path: &std::path::Path) -> Vec<(u64, Vec<u8>)> {
    let bytes = std::fs::read(path).unwrap();
    hil_monitor::mcap_import::records(&bytes)
        .unwrap()
        .map(|r| {
            let r = r.unwrap();
            let json = hil_monitor::mcap_export::message_of(&r.sample).unwrap();
            (r.t_recv_ns, json)
        })
        .collect()
}

#[test]
fn a_run_recorded_live_to_mcap_matches_its_export_and_replays_into_the_same_trajectory() {
    ensure_python_package("mcap", MCAP_PY);
    let orig = StackDir::new("x", "mcaplive_a");
    let again = StackDir::new("x", "mcaplive_b");
    let (sc, run) = record_with(
        &orig,
        300,
        &["--lockstep"],
        "\n[monitor]\nrecord = [\"bin\", \"mcap\"]\n",
    );
    let live = run.join("samples.mcap");
    assert!(live.is_file(), "the monitor wrote samples.mcap");
    let exported = orig.dir.join("exported.mcap");
    let o = Command::new(bin("hil"))
        .args(["export", run.to_str().unwrap(), "--mcap"])
        .arg(&exported)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    // The same messages, in the same order, as the record itself.
    let want: Vec<(u64, Vec<u8>)> = read_file(&run.join("samples.bin"))
        .unwrap()
        .iter()
        .map(|r| {
            let json = hil_monitor::mcap_export::message_of(&r.sample).unwrap();
            (r.t_recv_ns, json)
        })
        .collect();
    assert!(want.len() > 600, "{} records", want.len());
    assert!(
        mcap_messages(&live) == want,
        "the live MCAP decodes to the record"
    );
    assert!(mcap_messages(&exported) == want, "so does the export");
    // Channels and counts per channel, read by the independent reader.
    let script = r#"
import json, sys
from mcap.reader import make_reader
out = []
for p in sys.argv[1:]:
    with open(p, "rb") as f:
        r = make_reader(f)
        s = r.get_summary()
        chans = sorted((c.topic, s.schemas[c.schema_id].name) for c in s.channels.values())
        counts = {}
        for _, channel, _ in r.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
        out.append({"channels": chans, "counts": counts})
print(json.dumps(out))
"#;
    let o = Command::new("python3")
        .args(["-c", script])
        .arg(&live)
        .arg(&exported)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v[0], v[1], "same channels and counts");
    for (topic, n) in counts_of(&run) {
        assert_eq!(v[0]["counts"][&topic].as_u64(), Some(n), "{topic}: {v}");
    }
    // The live MCAP replayed into a fresh monitor: the original trajectory again.
    let out = replay_into_a_monitor(&sc, &live, &again);
    let a = std::fs::read_to_string(run.join("trajectory.csv")).unwrap();
    let b = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    assert_eq!(a.lines().count(), 301, "header + 300 rows");
    assert!(a == b, "the trajectory replayed from MCAP differs");
    // A file that is not MCAP is refused before anything is published.
    let bad = orig.dir.join("bad.mcap");
    std::fs::write(&bad, b"not an mcap file").unwrap();
    let o = Command::new(bin("hil"))
        .args(["replay", bad.to_str().unwrap(), "--stack"])
        .arg(again.stack())
        .output()
        .unwrap();
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a readable MCAP file"));
}

/// `hil replay RECORD --controller-under-test SCENARIO --out OUT` on a stack of its own;
/// returns the output and `OUT/comparison.json`.
fn under_test(
    record: &std::path::Path,
    scenario: &std::path::Path,
    out: &std::path::Path,
    stack: &StackDir,
    extra: &[&str],
) -> (std::process::Output, serde_json::Value) {
    let o = Command::new(bin("hil"))
        .arg("replay")
        .arg(record)
        .arg("--controller-under-test")
        .arg(scenario)
        .arg("--out")
        .arg(out)
        .arg("--stack")
        .arg(stack.stack())
        .args(extra)
        .output()
        .unwrap();
    let json = std::fs::read_to_string(out.join("comparison.json"))
        .map(|t| serde_json::from_str(&t).unwrap())
        .unwrap_or(serde_json::Value::Null);
    (o, json)
}

#[test]
fn a_controller_is_regression_tested_open_loop_against_a_recorded_run() {
    let orig = StackDir::new("x", "cut_rec");
    let (sc, run) = record_with(
        &orig,
        300,
        &["--lockstep"],
        "\n[monitor]\nrecord = [\"bin\", \"mcap\"]\n",
    );
    // The same controller, from samples.bin and from the live MCAP: every command again,
    // bit for bit.
    for (i, record) in [run.clone(), run.join("samples.mcap")].iter().enumerate() {
        let stack = StackDir::new("x", &format!("cut_same{i}"));
        let out = stack.dir.join("same");
        let (o, j) = under_test(record, &sc, &out, &stack, &[]);
        let stdout = String::from_utf8_lossy(&o.stdout);
        assert!(
            o.status.success(),
            "{stdout}{}",
            String::from_utf8_lossy(&o.stderr)
        );
        let c = &j["commands"];
        assert_eq!(c["compared"], 300, "{j}");
        assert_eq!(c["identical"], 300, "{j}");
        assert_eq!(c["beyond_tolerance"], 0, "{j}");
        assert_eq!(c["max_abs_u_diff"], 0.0, "{j}");
        assert_eq!(c["rms_u_diff"], 0.0, "{j}");
        assert_eq!(c["first_k_beyond_tolerance"], serde_json::Value::Null);
        assert_eq!(j["replayed"]["sensor_samples"], 300);
        assert_eq!(j["controller_ended"], "exit 0", "it ended on END_OF_RUN");
        assert!(stdout.contains("none beyond the tolerance 0"), "{stdout}");
        let csv = std::fs::read_to_string(out.join("commands.csv")).unwrap();
        assert_eq!(csv.lines().count(), 301);
        assert!(csv.lines().skip(1).all(|l| l.ends_with(",0.0")), "{csv}");
        // The recorded u is the record's, the new one the controller's: both columns equal.
        let first: Vec<&str> = csv.lines().nth(1).unwrap().split(',').collect();
        assert_eq!(first[4], first[5]);
    }
    // Another λ: it differs, from the first tick its change shows in.
    let retuned = orig.dir.join("lambda5.toml");
    let text = std::fs::read_to_string(&sc).unwrap();
    assert!(text.contains("lambda = 10.0"));
    std::fs::write(&retuned, text.replace("lambda = 10.0", "lambda = 5.0")).unwrap();
    let stack = StackDir::new("x", "cut_l5");
    let out = stack.dir.join("l5");
    let (o, j) = under_test(&run, &retuned, &out, &stack, &[]);
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(o.status.code(), Some(1), "differences: exit 1\n{stdout}");
    let c = &j["commands"];
    assert_eq!(c["compared"], 300, "{j}");
    assert!(c["beyond_tolerance"].as_u64().unwrap() > 0, "{j}");
    assert!(c["max_abs_u_diff"].as_f64().unwrap() > 0.0, "{j}");
    assert!(c["rms_u_diff"].as_f64().unwrap() > 0.0, "{j}");
    let first = c["first_k_beyond_tolerance"].as_u64().unwrap();
    assert!(
        stdout.contains(&format!("the first at k = {first}")),
        "{stdout}"
    );
    assert_eq!(j["law"], "uhpc (Ny = 18, λ = 5)");
    // Within a tolerance larger than any difference: exit 0, the differences still shown.
    let stack = StackDir::new("x", "cut_tol");
    let out = stack.dir.join("tol");
    let (o, j) = under_test(&run, &retuned, &out, &stack, &["--tolerance", "1e9"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(j["commands"]["beyond_tolerance"], 0);
    assert!(j["commands"]["max_abs_u_diff"].as_f64().unwrap() > 0.0);
    // Bad input: exit 2, the flag, its value and its limit named; nothing started.
    let stack = StackDir::new("x", "cut_bad");
    let bad = stack.dir.join("bad");
    for (extra, want) in [
        (
            vec!["--tolerance", "-1"],
            "--tolerance -1: must be a number ≥ 0 (units of u)",
        ),
        (
            vec!["--answer-timeout", "0"],
            "--answer-timeout 0: must be a number of seconds in (0, 3600]",
        ),
        (
            vec!["--speed", "-2"],
            "--speed -2: must be a number in (0, 10000]",
        ),
    ] {
        let (o, _) = under_test(&run, &sc, &bad, &stack, &extra);
        assert_eq!(o.status.code(), Some(2), "{extra:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(want), "{extra:?}: {err}");
    }
    let unstable = stack.dir.join("neg.toml");
    std::fs::write(&unstable, text.replace("lambda = 10.0", "lambda = -1.0")).unwrap();
    let (o, _) = under_test(&run, &unstable, &bad, &stack, &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("field `controller.lambda` = -1: must be a finite number >= 0"),
        "{err}"
    );
    // A live MCAP cut in half: refused, the whole messages before the break counted.
    let mcap = std::fs::read(run.join("samples.mcap")).unwrap();
    let cut = stack.dir.join("cut.mcap");
    std::fs::write(&cut, &mcap[..mcap.len() / 2]).unwrap();
    let (o, _) = under_test(&cut, &sc, &bad, &stack, &[]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("the MCAP file breaks at message "), "{err}");
    let (o, _) = under_test(&stack.dir.join("nope"), &sc, &bad, &stack, &[]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("nope does not exist (a record is a run directory")
    );
    assert!(!bad.exists(), "nothing written for bad input");
    // --out belongs to --controller-under-test.
    let o = Command::new(bin("hil"))
        .args(["replay", run.to_str().unwrap(), "--out"])
        .arg(&bad)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--controller-under-test"));
}
