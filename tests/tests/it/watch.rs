//! Watching a running stack from outside: `hil ls`, `hil top` (once, as JSON, and live
//! under tmux) and the monitor's metrics endpoint scraped by an independent parser
//! (Python `prometheus_client`, installed by the test like `modbus.rs` installs pymodbus).
//!
//! Each test runs its own stack at `--time-scale 100` (3 ms per tick), long enough (90 s)
//! to outlast a loaded host's slow start of the watchers, stops it with SIGINT once it has
//! seen what it needs, and asserts counts and accounting only, never latencies.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

use hil_common::services::ServiceId;
use hil_common::transport::missing_services;
use hil_tests::{StackDir, bin};
use serde_json::Value;

/// Python `prometheus_client` pinned for the scrape parser.
const PROMETHEUS_CLIENT: &str = "0.21.1";

/// A stack of this test, stopped (SIGINT, then wait) when dropped, also on failure.
struct Running {
    dir: StackDir,
    run: Child,
    out: PathBuf,
}

impl Running {
    /// `hil run` fig4 with `samples` ticks and `extra` TOML at `--time-scale 100`, returned
    /// once its plant is ready.
    fn start(test: &str, samples: u64, extra: &str) -> Self {
        let dir = StackDir::new("w", test);
        let sc = dir.fig4_scenario(samples, extra);
        let out = dir.dir.join("run");
        let run = Command::new(bin("hil"))
            .args([
                "run",
                sc.to_str().unwrap(),
                "--time-scale",
                "100",
                "--stack",
            ])
            .arg(dir.stack())
            .arg("--out")
            .arg(&out)
            .stdout(std::fs::File::create(dir.dir.join("run.stdout")).unwrap())
            .stderr(Stdio::null())
            .spawn()
            .expect("hil run starts");
        let me = Self { dir, run, out };
        let t0 = Instant::now();
        while missing_services(&me.dir.names, &[ServiceId::Ready("plant".into())])
            .map(|m| !m.is_empty())
            .unwrap_or(true)
        {
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "the stack never came up"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
        me
    }

    fn stack(&self) -> &str {
        self.dir.stack()
    }

    /// Stop the run with SIGINT (as Ctrl+C would) and read its report.
    fn stop(&mut self) -> Value {
        // SAFETY: kill only signals our own child.
        unsafe { libc::kill(self.run.id() as i32, libc::SIGINT) };
        let st = self.run.wait().expect("hil run ends");
        assert_eq!(st.code(), Some(130), "hil run stopped by SIGINT: {st}");
        // Not a terminal: the usual lines, no progress line.
        let stdout = std::fs::read_to_string(self.dir.dir.join("run.stdout")).unwrap();
        assert!(stdout.contains("hil run: plant ready"), "{stdout}");
        assert!(
            !stdout.contains("ticks ·"),
            "a progress line in a pipe: {stdout}"
        );
        let text = std::fs::read_to_string(self.out.join("report.json")).expect("report.json");
        serde_json::from_str(&text).expect("report.json parses")
    }
}

impl Drop for Running {
    fn drop(&mut self) {
        if let Ok(None) = self.run.try_wait() {
            // SAFETY: kill only signals our own child.
            unsafe { libc::kill(self.run.id() as i32, libc::SIGINT) };
            let _ = self.run.wait();
        }
    }
}

fn hil(args: &[&str]) -> Output {
    Command::new(bin("hil"))
        .args(args)
        .output()
        .expect("hil runs")
}

fn json_of(out: &Output, what: &str) -> Value {
    assert!(
        out.status.success(),
        "{what}: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout)
        .unwrap_or_else(|e| panic!("{what}: {e}: {}", String::from_utf8_lossy(&out.stdout)))
}

fn u(v: &Value, ptr: &str) -> u64 {
    v.pointer(ptr)
        .and_then(Value::as_u64)
        .unwrap_or_else(|| panic!("{ptr} in {v}"))
}

#[test]
fn ls_and_top_once_follow_a_running_stack() {
    let mut s = Running::start("lstop", 30_000, "");
    let ls = json_of(&hil(&["ls", "--json"]), "hil ls --json");
    let me = ls["stacks"]
        .as_array()
        .unwrap()
        .iter()
        .find(|e| e["stack"] == s.stack())
        .unwrap_or_else(|| panic!("{} not listed: {ls}", s.stack()));
    assert_eq!(me["status"], "running");
    assert_eq!(me["time_mode"], "scaled");
    assert_eq!(me["time_scale"], 100.0);
    assert_eq!(me["law"], "uhpc");
    assert_eq!(me["ticks_expected"], 30_000);
    let mut roles: Vec<&str> = me["processes"]
        .as_array()
        .unwrap()
        .iter()
        .inspect(|p| {
            assert_eq!(p["state"], "alive", "{p}");
            assert!(p["pid"].as_i64().unwrap() > 0, "{p}");
        })
        .map(|p| p["role"].as_str().unwrap())
        .collect();
    roles.sort();
    assert_eq!(roles, ["controller", "monitor", "plant"]);
    assert!(u(me, "/ticks_done") > 0, "{me}");

    let top = || {
        json_of(
            &hil(&["top", "--once", "--json", "--stack", s.stack()]),
            "hil top --once",
        )
    };
    let a = top();
    let b = top();
    assert_eq!(a["meta"]["stack"], s.stack());
    for (x, what) in [(&a, "first"), (&b, "second")] {
        let procs = x["processes"].as_array().unwrap();
        assert_eq!(procs.len(), 3, "{what}: {x}");
        assert!(
            u(x, "/view/sensors") > 0 && u(x, "/latency_us/sensor_to_command/window/count") > 0
        );
        let plant = procs.iter().find(|p| p["role"] == "plant").unwrap();
        assert!(
            plant["iterations_per_s"].as_f64().unwrap() > 0.0,
            "{what}: {plant}"
        );
        assert!(plant["rss_kib"].as_u64().unwrap() > 0);
    }
    assert!(u(&b, "/ticks_done") > u(&a, "/ticks_done"), "{a}\n{b}");
    let iters = |x: &Value| {
        x["processes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["role"] == "plant")
            .and_then(|p| p["iterations"].as_u64())
            .unwrap()
    };
    assert!(iters(&b) > iters(&a));

    // As text: the live view's sections with their headers, not bare latency rows.
    let text = hil(&["top", "--once", "--stack", s.stack()]);
    assert!(
        text.status.success(),
        "{}",
        String::from_utf8_lossy(&text.stderr)
    );
    let text = String::from_utf8(text.stdout).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    assert!(
        lines[0].starts_with(&format!("stack {} · scaled ×100", s.stack())),
        "{text}"
    );
    let at = |head: &str| {
        lines
            .iter()
            .position(|l| l.starts_with(head))
            .unwrap_or_else(|| panic!("no line `{head}…` in\n{text}"))
    };
    let p = at("process ");
    assert!(
        lines[p].contains("pid") && lines[p].contains("iter/s"),
        "{text}"
    );
    let mut listed: Vec<&str> = lines[p + 1..p + 4]
        .iter()
        .map(|l| l.split_whitespace().next().unwrap())
        .collect();
    listed.sort();
    assert_eq!(listed, ["controller", "monitor", "plant"], "{text}");
    assert!(lines[at("misses ")].contains("watchdog trips"), "{text}");
    assert!(lines[at("this view: ")].contains("missed"), "{text}");
    let l = at("latency µs");
    assert!(
        lines[l].contains("p99.9") && lines[l].contains("count"),
        "{text}"
    );
    assert!(lines[l + 1].starts_with("sensor→command"), "{text}");

    // An unknown stack: non-zero, and the message lists the stacks that do run.
    let none = hil(&["top", "--once", "--stack", "no-such-stack"]);
    assert!(!none.status.success());
    let err = String::from_utf8_lossy(&none.stderr);
    assert!(
        err.contains("no-such-stack") && err.contains(s.stack()),
        "{err}"
    );

    let report = s.stop();
    // What the view counted is part of what the run counted.
    assert!(u(&b, "/counters/deadline_misses") <= u(&report, "/deadline_misses"));
    assert!(iters(&b) <= u(&report, "/processes/plant/totals/iterations"));
    assert!(u(&b, "/ticks_done") < u(&report, "/samples"));
    // The view let go of the stack: nothing of it runs any more.
    let ls = json_of(&hil(&["ls", "--json"]), "hil ls --json");
    assert!(
        !ls["stacks"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["stack"] == s.stack() && e["status"] == "running"),
        "{ls}"
    );
}

#[test]
fn several_watchers_attach_to_one_stack_at_once() {
    let mut s = Running::start("many", 30_000, "");
    // Four `hil top --once --json` and a `hil ls` at the same time, with the loop's own
    // subscriber: 6 of the 8 slots of `sensor`, `command` and `stats` (one is left for the
    // `hil ls` of another test of this file, which attaches to every stack). With 4 slots
    // per service, two of the tops were refused.
    let spawn = |args: &[&str]| {
        Command::new(bin("hil"))
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("hil runs")
    };
    let once = ["top", "--once", "--json", "--stack", s.stack()];
    let tops: Vec<Child> = (0..4).map(|_| spawn(&once)).collect();
    let ls = spawn(&["ls", "--json"]);
    for (i, t) in tops.into_iter().enumerate() {
        let v = json_of(&t.wait_with_output().unwrap(), &format!("hil top {i}"));
        assert_eq!(v["meta"]["stack"], s.stack());
        assert!(u(&v, "/view/sensors") > 0, "top {i}: {v}");
        assert!(u(&v, "/view/commands") > 0, "top {i}: {v}");
    }
    let ls = json_of(&ls.wait_with_output().unwrap(), "hil ls --json");
    assert!(
        ls["stacks"]
            .as_array()
            .unwrap()
            .iter()
            .any(|e| e["stack"] == s.stack() && e["status"] == "running"),
        "{ls}"
    );
    // The loop went on: nothing it sent was lost to the watchers.
    let report = s.stop();
    assert_eq!(u(&report, "/lost_samples"), 0, "{report}");
}

/// tmux, installed with apt-get when missing; `None` (the test then skips) if that fails.
fn tmux() -> Option<&'static str> {
    static HAS: OnceLock<bool> = OnceLock::new();
    let ok = *HAS.get_or_init(|| {
        let has = || {
            Command::new("tmux")
                .arg("-V")
                .output()
                .is_ok_and(|o| o.status.success())
        };
        if has() {
            return true;
        }
        let _ = Command::new("apt-get")
            .args(["install", "-y", "-q", "tmux"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status();
        has()
    });
    ok.then_some("tmux")
}

#[test]
fn top_draws_under_tmux_and_quits_on_q() {
    let Some(tmux) = tmux() else {
        eprintln!("skipped: tmux is not installed and `apt-get install -y tmux` failed");
        return;
    };
    let s = Running::start("tmux", 30_000, "");
    let session = format!("hiltop{}", std::process::id());
    let status = s.dir.dir.join("top.status");
    let errors = s.dir.dir.join("top.err");
    let cmd = format!(
        "{} top --stack {} 2> {}; echo $? > {}",
        bin("hil").display(),
        s.stack(),
        errors.display(),
        status.display()
    );
    let ok = Command::new(tmux)
        .args([
            "new-session",
            "-d",
            "-s",
            &session,
            "-x",
            "140",
            "-y",
            "45",
            &cmd,
        ])
        .status()
        .unwrap();
    assert!(ok.success(), "tmux new-session");
    struct Kill(String);
    impl Drop for Kill {
        fn drop(&mut self) {
            let _ = Command::new("tmux")
                .args(["kill-session", "-t", &self.0])
                .output();
        }
    }
    let _kill = Kill(session.clone());
    let capture = || {
        let o = Command::new(tmux)
            .args(["capture-pane", "-p", "-t", &session])
            .output()
            .unwrap();
        String::from_utf8_lossy(&o.stdout).into_owned()
    };
    let t0 = Instant::now();
    let screen = loop {
        let c = capture();
        // A percentile row with numbers in it: the loop's latency reached the screen.
        let row = c
            .lines()
            .find(|l| l.starts_with("sensor→command"))
            .map(|l| {
                l.split_whitespace()
                    .skip(1)
                    .filter(|w| w.parse::<f64>().is_ok_and(|v| v > 0.0))
                    .count()
            });
        if c.contains(&format!("stack {}", s.stack())) && row.is_some_and(|n| n >= 5) {
            break c;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "hil top never drew:\n{c}\nstderr: {}",
            std::fs::read_to_string(&errors).unwrap_or_default()
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    assert!(
        screen.contains("plant") && screen.contains("controller"),
        "{screen}"
    );
    Command::new(tmux)
        .args(["send-keys", "-t", &session, "q"])
        .status()
        .unwrap();
    let t0 = Instant::now();
    while !status.is_file() || std::fs::read_to_string(&status).unwrap().trim().is_empty() {
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "hil top did not quit on q"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(std::fs::read_to_string(&status).unwrap().trim(), "0");
    // The terminal is restored: the shell's prompt-less pane shows no alternate screen.
    let after = capture();
    assert!(
        !after.contains("latency µs"),
        "the view is still on screen:\n{after}"
    );
}

/// Install Python `prometheus_client` once for this test process when missing.
fn ensure_prometheus_client() {
    hil_tests::ensure_python_package(
        "prometheus_client",
        &format!("prometheus-client=={PROMETHEUS_CLIENT}"),
    );
}

/// Scrapes `url`, parses it with prometheus_client's OpenMetrics parser and prints what the
/// test checks as JSON; exits 3 when the endpoint cannot be reached.
const SCRAPE_PY: &str = r#"
import json, sys, urllib.request
from prometheus_client.openmetrics.parser import text_string_to_metric_families
try:
    text = urllib.request.urlopen(sys.argv[1], timeout=5).read().decode()
except Exception as e:
    print(f"cannot scrape: {e}", file=sys.stderr)
    sys.exit(3)
out = {"counters": {}, "histograms": {}}
for fam in text_string_to_metric_families(text):
    if fam.type == "counter":
        for s in fam.samples:
            if s.name.endswith("_total"):
                key = s.name + "".join(f"|{k}={v}" for k, v in sorted(s.labels.items()) if k != "stack")
                out["counters"][key] = s.value
    if fam.type == "histogram":
        buckets = sorted((float(s.labels["le"]), s.value) for s in fam.samples if s.name.endswith("_bucket"))
        count = [s.value for s in fam.samples if s.name.endswith("_count")][0]
        # JSON has no infinity: the +Inf bucket's bound is written as the string "+Inf".
        out["histograms"][fam.name] = {
            "buckets": [[le if le != float("inf") else "+Inf", v] for le, v in buckets],
            "count": count,
        }
print(json.dumps(out))
"#;

fn scrape(py: &Path, url: &str) -> Result<Value, String> {
    let o = Command::new("python3").arg(py).arg(url).output().unwrap();
    if o.status.success() {
        Ok(serde_json::from_slice(&o.stdout).unwrap())
    } else {
        Err(String::from_utf8_lossy(&o.stderr).into_owned())
    }
}

#[test]
fn metrics_are_scraped_during_the_run_and_the_endpoint_closes_after() {
    ensure_prometheus_client();
    // Below the ephemeral range: a port bind(0) handed out could be taken by any outgoing
    // connection before the monitor binds it.
    let port = hil_tests::device::free_port();
    let url = format!("http://127.0.0.1:{port}/metrics");
    let mut s = Running::start(
        "metrics",
        30_000,
        &format!("\n[monitor]\nmetrics = \"127.0.0.1:{port}\"\n"),
    );
    let py = s.dir.dir.join("scrape.py");
    std::fs::write(&py, SCRAPE_PY).unwrap();
    let a = scrape(&py, &url).expect("first scrape");
    std::thread::sleep(Duration::from_millis(1500));
    let b = scrape(&py, &url).expect("second scrape");
    let c = |v: &Value, k: &str| {
        v["counters"][k]
            .as_f64()
            .unwrap_or_else(|| panic!("{k} in {v}"))
    };
    let sensors = "hil_samples_total|service=sensor";
    assert!(c(&b, sensors) > c(&a, sensors), "{a}\n{b}");
    let commands = "hil_samples_total|service=command";
    assert!(c(&b, commands) > c(&a, commands));
    for k in [
        "hil_deadline_misses_total|cause=command_late",
        "hil_deadline_misses_total|cause=plant_late",
        "hil_watchdog_trips_total",
        "hil_samples_lost_total|service=sensor",
    ] {
        assert!(c(&b, k) >= c(&a, k), "{k}");
    }
    for name in [
        "hil_sensor_to_command_seconds",
        "hil_control_law_seconds",
        "hil_tick_lateness_seconds",
    ] {
        let h = &b["histograms"][name];
        let buckets: Vec<(f64, f64)> = h["buckets"]
            .as_array()
            .unwrap_or_else(|| panic!("{name} in {b}"))
            .iter()
            .map(|p| {
                let le = if p[0] == "+Inf" {
                    f64::INFINITY
                } else {
                    p[0].as_f64().unwrap()
                };
                (le, p[1].as_f64().unwrap())
            })
            .collect();
        let count = h["count"].as_f64().unwrap();
        assert!(count > 0.0, "{name}");
        // Cumulative buckets: never decreasing; the per-bucket counts sum to the count.
        let per_bucket: Vec<f64> = buckets
            .iter()
            .scan(0.0, |prev, &(_, v)| {
                let d = v - *prev;
                *prev = v;
                Some(d)
            })
            .collect();
        assert!(per_bucket.iter().all(|&d| d >= 0.0), "{name}: {buckets:?}");
        assert_eq!(per_bucket.iter().sum::<f64>(), count, "{name}");
        assert!(buckets.last().unwrap().0.is_infinite());
    }
    let report = s.stop();
    assert!(c(&b, sensors) <= u(&report, "/samples") as f64);
    let after = scrape(&py, &url);
    assert!(
        after.is_err(),
        "the endpoint still answers after the run: {after:?}"
    );
    assert!(after.unwrap_err().contains("cannot scrape"));
}

/// Run `cmd` (a shell command line) in a detached tmux session of 160 × 30 until it ends
/// (at most `limit`), capturing the pane every 100 ms and once after it ended; returns its
/// exit code, the last line seen while it ran that contains `needle` (the lowest on the
/// pane), and the one it left on the pane as it ended.
fn on_tmux(
    tmux: &str,
    dir: &Path,
    cmd: &str,
    needle: &str,
    limit: Duration,
) -> (String, Option<String>, Option<String>) {
    let status = dir.join("tmux.status");
    let _ = std::fs::remove_file(&status);
    // One session per test (its directory's name is unique), as the tests run in parallel:
    // tmux refuses a second session of the same name. tmux does not take `.` or `:`.
    let session: String = dir
        .file_name()
        .unwrap()
        .to_string_lossy()
        .chars()
        .map(|c| if c == '.' || c == ':' { '_' } else { c })
        .collect();
    // The pane stays up a while after the command, so that what it printed last (an error)
    // can be read once the status is written.
    let line = format!("{cmd}; echo $? > {}; sleep 30", status.display());
    let ok = Command::new(tmux)
        .args([
            "new-session",
            "-d",
            "-s",
            &session,
            "-x",
            "160",
            "-y",
            "30",
            &line,
        ])
        .status()
        .unwrap();
    assert!(ok.success(), "tmux new-session");
    struct Kill(String);
    impl Drop for Kill {
        fn drop(&mut self) {
            let _ = Command::new("tmux")
                .args(["kill-session", "-t", &self.0])
                .output();
        }
    }
    let _kill = Kill(session.clone());
    let t0 = Instant::now();
    let mut seen = None;
    while !status.is_file() {
        let o = Command::new(tmux)
            .args(["capture-pane", "-p", "-t", &session])
            .output()
            .unwrap();
        let c = String::from_utf8_lossy(&o.stdout).into_owned();
        if let Some(l) = c.lines().rfind(|l| l.contains(needle)) {
            seen = Some(l.to_string());
        }
        assert!(t0.elapsed() < limit, "`{cmd}` did not end:\n{c}");
        std::thread::sleep(Duration::from_millis(100));
    }
    std::thread::sleep(Duration::from_millis(100));
    // What the command left on the terminal as it ended.
    let o = Command::new(tmux)
        .args(["capture-pane", "-p", "-t", &session])
        .output()
        .unwrap();
    let c = String::from_utf8_lossy(&o.stdout).into_owned();
    let left = c.lines().rfind(|l| l.contains(needle)).map(str::to_string);
    let code = std::fs::read_to_string(&status).unwrap().trim().to_string();
    if code != "0" {
        let o = Command::new(tmux)
            .args(["capture-pane", "-p", "-S", "-200", "-t", &session])
            .output()
            .unwrap();
        eprintln!(
            "`{cmd}` exited with {code}; its terminal:\n{}",
            String::from_utf8_lossy(&o.stdout)
        );
    }
    (code, seen, left)
}

#[test]
fn run_draws_one_progress_line_on_a_terminal() {
    let Some(tmux) = tmux() else {
        eprintln!("skipped: tmux is not installed and `apt-get install -y tmux` failed");
        return;
    };
    let dir = StackDir::new("w", "progress");
    let sc = dir.fig4_scenario(3000, "");
    let cmd = format!(
        "{} run {} --time-scale 100 --stack {} --out {}",
        bin("hil").display(),
        sc.display(),
        dir.stack(),
        dir.dir.join("run").display(),
    );
    let (code, seen, left) = on_tmux(
        tmux,
        &dir.dir,
        &cmd,
        "/3000 ticks ·",
        Duration::from_secs(120),
    );
    assert_eq!(code, "0");
    let line = seen.expect("no progress line was drawn");
    assert!(
        line.contains("misses") && line.contains("watchdog trips") && line.contains("elapsed"),
        "{line}"
    );
    // The line ends showing the run's final figures: those of its summary line, from the
    // report.
    let line = left.expect("the progress line was not left on the terminal");
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.dir.join("run/report.json")).unwrap())
            .unwrap();
    let n = |p: &str| {
        p.split('.')
            .fold(&r, |x, k| &x[k])
            .as_u64()
            .unwrap_or_else(|| panic!("{p}: {r}"))
    };
    let count = format!("{}/3000 ticks · ", n("samples"));
    let counters = format!(
        " left · lost {} · misses {} ({} plant late, {} command late) · watchdog trips {}",
        n("lost_samples"),
        n("deadline_misses"),
        n("deadline_misses_by_cause.plant_late"),
        n("deadline_misses_by_cause.command_late"),
        n("watchdog_trips_by_cause.trips"),
    );
    assert!(
        line.contains(&count) && line.contains(&counters),
        "the progress line's last state `{line}` is not the summary's `{count}` … `{counters}`"
    );
}

#[test]
fn identify_live_draws_the_line_of_each_experiment_on_a_terminal() {
    let Some(tmux) = tmux() else {
        eprintln!("skipped: tmux is not installed and `apt-get install -y tmux` failed");
        return;
    };
    let dir = StackDir::new("w", "identprog");
    let cmd = format!(
        "{} identify {} --live --samples 400 --time-scale 100 --stack {} --out {}",
        bin("hil").display(),
        hil_tests::workspace()
            .join("scenarios/identify.toml")
            .display(),
        dir.stack(),
        dir.dir.join("ident").display(),
    );
    // The validation run comes last: its line is the last one seen, either while it runs
    // (y against y_r) or, as 400 ticks at 100× take about a second, already in its final
    // state (the run's figures, ending with the ISE, which a 160-column pane may cut).
    let (code, seen, _) = on_tmux(
        tmux,
        &dir.dir,
        &cmd,
        "/400 ticks ·",
        Duration::from_secs(180),
    );
    assert_eq!(code, "0", "hil identify --live failed");
    let line = seen.expect("no progress line was drawn");
    assert!(
        line.starts_with("validation ")
            && line.contains("misses")
            && (line.contains("y_r") || line.contains("diverged")),
        "{line}"
    );
}

#[test]
fn bench_loop_draws_its_round_trips_on_a_terminal() {
    let Some(tmux) = tmux() else {
        eprintln!("skipped: tmux is not installed and `apt-get install -y tmux` failed");
        return;
    };
    let dir = StackDir::new("w", "benchprog");
    let cmd = format!(
        "cd {} && {} bench loop --mode iox-stack --mode udp-blocking --rounds 1 --warmup 100 --iterations 2000 --periodic 3000 --out {}",
        hil_tests::workspace().display(),
        bin("hil").display(),
        dir.dir.join("bench").display(),
    );
    // 2 modes × (100 + 2000 + 3000) round trips.
    let (code, seen, _) = on_tmux(
        tmux,
        &dir.dir,
        &cmd,
        "/10200 round trips ·",
        Duration::from_secs(120),
    );
    assert_eq!(code, "0", "hil bench loop failed");
    let line = seen.expect("no progress line was drawn");
    assert!(line.contains("round 1/1 · "), "{line}");
}

#[test]
fn a_run_waits_for_a_tool_attached_to_its_stack_and_names_it_if_it_stays() {
    let dir = StackDir::new("w", "attached");
    let sc = dir.fig4_scenario(300, "");
    let run = |out: &Path| {
        Command::new(bin("hil"))
            .args([
                "run",
                sc.to_str().unwrap(),
                "--time-scale",
                "100",
                "--stack",
            ])
            .arg(dir.stack())
            .arg("--out")
            .arg(out)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("hil run starts")
    };
    // A tool's node, as `hil top` or `hil ls` holds one while it watches a stack.
    let tool = hil_common::transport::Transport::open(&dir.names, "top-4242").unwrap();
    let named = format!("`top-4242` (pid {})", std::process::id());

    // It stays: the run is refused after the grace, naming it, and writes nothing.
    let stays = dir.dir.join("stays");
    let o = run(&stays).wait_with_output().unwrap();
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(2), "{out}\n{err}");
    assert!(
        out.contains(&format!("hil run: waiting up to 5 s for {named}")),
        "{out}"
    );
    assert!(
        err.contains(&format!(
            "has no loop running, but {named} stayed attached to it for 5 s"
        )),
        "{err}"
    );
    assert!(!stays.exists(), "the refused run wrote {}", stays.display());

    // It lets go while the run waits: the run starts and completes.
    let goes = dir.dir.join("goes");
    let mut child = run(&goes);
    let mut stdout = std::io::BufReader::new(child.stdout.take().unwrap());
    let mut first = String::new();
    std::io::BufRead::read_line(&mut stdout, &mut first).unwrap();
    assert!(first.contains("hil run: waiting up to 5 s for"), "{first}");
    drop(tool);
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut stdout, &mut rest).unwrap();
    let st = child.wait().unwrap();
    assert!(st.success(), "{first}{rest}");
    assert!(goes.join("report.json").is_file(), "{rest}");
}

#[test]
fn ls_clean_says_when_a_stack_has_nothing_to_clean() {
    // A stack with leftovers (a file planted under its prefix, as a killed run's node
    // counter stays in /dev/shm): removed, and said so.
    let left = StackDir::new("r2", "cleanleft");
    let planted = PathBuf::from(format!(
        "/dev/shm/{}planted.global_mgmt",
        left.names.iox_prefix()
    ));
    std::fs::write(&planted, [0u8; 16]).unwrap();
    let o = hil(&["ls", "--clean", left.stack()]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{out}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        out.contains(&format!("stack `{}` cleaned", left.stack())),
        "{out}"
    );
    assert!(!planted.exists(), "{} is left", planted.display());

    // A misspelt name: nothing of it on this host. Not "cleaned": exit 1, the name, and
    // where it looked.
    let typo = format!("{}x", left.stack());
    let o = hil(&["ls", "--clean", &typo]);
    let (out, err) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert_eq!(o.status.code(), Some(1), "{out}\n{err}");
    assert!(
        !out.contains("cleaned") && !err.contains("cleaned"),
        "{out}\n{err}"
    );
    assert!(
        err.contains(&format!(
            "--clean {typo}: stack `{typo}` has nothing to clean on this host"
        )) && err.contains("stacks on this host: "),
        "{err}"
    );
}
