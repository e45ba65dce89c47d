//! Controllers written in Python (the `hil` package in `python/`, on PyPI's
//! `iceoryx2==0.10.0`), run by `hil run` as a launch file's `command`: they close the same
//! shared-memory loop as `hil-controller`, with the same tick rules, restarts and reports.
//!
//! The Python side runs in the tests' own virtual environment (`hil_tests::python`), with
//! the package installed from `python/` as a user would install it.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use crate::support::reentry;

use hil_tests::python::venv_python;
use hil_tests::{StackDir, bin, find_pid, workspace};
use serde_json::Value;

/// The PID gains of the tests' PID scenario (those `hil design --law pid` derives from the
/// paper's model, rounded).
const PID: &str = "law = \"pid\"\nkp = 0.0777\nki = 0.2222\nkd = 0.0189\n";

/// `scenarios/fig4.toml` with `samples` ticks, its `[controller]` table replaced by
/// `controller` (when given) and `extra` appended.
fn scenario(
    case: &StackDir,
    name: &str,
    samples: u64,
    controller: Option<&str>,
    extra: &str,
) -> PathBuf {
    let base = std::fs::read_to_string(workspace().join("scenarios/fig4.toml")).unwrap();
    let mut text = format!("samples = {samples}\n");
    let mut in_controller = false;
    for line in base.lines() {
        if line.starts_with("samples") {
            continue;
        }
        if line.starts_with('[') {
            in_controller = line.trim() == "[controller]";
            if in_controller && let Some(c) = controller {
                text.push_str("[controller]\n");
                text.push_str(c);
                continue;
            }
        } else if in_controller && controller.is_some() {
            continue;
        }
        text.push_str(line);
        text.push('\n');
    }
    text.push_str(extra);
    let p = case.dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// The command of a Python controller: the venv's interpreter and `script` (relative to
/// the workspace), then `args`.
fn python(script: &str, args: &[&str]) -> Vec<String> {
    let mut v = vec![
        venv_python().display().to_string(),
        workspace().join(script).display().to_string(),
    ];
    v.extend(args.iter().map(|a| a.to_string()));
    v
}

/// A launch file for `sc` on the case's stack, time `time` (`lockstep` or a scale), the
/// controller given by `command` (`None`: hil-controller), `controller_extra` appended to
/// its table.
fn launch(
    case: &StackDir,
    sc: &Path,
    time: &str,
    command: Option<&[String]>,
    controller_extra: &str,
) -> PathBuf {
    let time = match time {
        "lockstep" => "[time]\nmode = \"lockstep\"\n".to_string(),
        scale => format!("[time]\nmode = \"scaled\"\nscale = {scale}\n"),
    };
    let mut text = format!(
        "stack = \"{}\"\nscenario = \"{}\"\n{time}",
        case.stack(),
        sc.display()
    );
    if let Some(cmd) = command {
        let list: Vec<String> = cmd.iter().map(|a| format!("{a:?}")).collect();
        text.push_str(&format!(
            "[[process]]\nname = \"controller\"\ncommand = [{}]\n{controller_extra}",
            list.join(", ")
        ));
    }
    let p = case.dir.join(if command.is_some() {
        "py.toml"
    } else {
        "rust.toml"
    });
    std::fs::write(&p, text).unwrap();
    p
}

fn hil(args: &[&str]) -> Output {
    hil_tests::hil_output(args)
}

fn text(o: &Output) -> String {
    hil_tests::output_text(o)
}

fn check(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what} failed ({}):\n{}",
        o.status,
        text(o)
    );
}

fn run_to(launch: &Path, out: &Path) -> Output {
    hil(&[
        "run",
        launch.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

fn spawn_run(launch: &Path, out: &Path) -> Child {
    Command::new(bin("hil"))
        .args([
            "run",
            launch.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

fn finish(mut child: Child, limit: Duration) -> Output {
    let t0 = Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed() > limit {
            let _ = child.kill();
            panic!("hil run did not finish within {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().unwrap()
}

fn report(dir: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).expect("report.json"))
        .unwrap()
}

/// The columns of trajectory.csv by name, and its rows.
fn csv(p: &Path) -> (Vec<String>, Vec<Vec<String>>) {
    let t = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    let mut lines = t.lines();
    let head: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows = lines
        .map(|l| l.split(',').map(String::from).collect())
        .collect();
    (head, rows)
}

#[test]
fn a_python_pid_in_lockstep_equals_the_rust_pid_row_for_row_and_replays_against_its_record() {
    let case = StackDir::new("py", "pid");
    let sc = scenario(&case, "pid.toml", 1200, Some(PID), "");
    let rust = case.dir.join("rust");
    let py = case.dir.join("python");
    check(
        &run_to(&launch(&case, &sc, "lockstep", None, ""), &rust),
        "Rust PID",
    );
    let cmd = python("examples/python/pid.py", &[]);
    let o = run_to(&launch(&case, &sc, "lockstep", Some(&cmd), ""), &py);
    check(&o, "Python PID");
    let a = std::fs::read_to_string(rust.join("trajectory.csv")).unwrap();
    let b = std::fs::read_to_string(py.join("trajectory.csv")).unwrap();
    assert_eq!(a.lines().count(), 1201, "{a:.300}");
    if let Some((i, (x, y))) = a
        .lines()
        .zip(b.lines())
        .enumerate()
        .find(|(_, (x, y))| x != y)
    {
        panic!(
            "trajectory.csv differs first at line {}:\n  Rust   {x}\n  Python {y}",
            i + 1
        );
    }
    assert_eq!(a.lines().count(), b.lines().count());
    // The report shows the Python controller as it shows the Rust one.
    let r = report(&py);
    assert_eq!(r["lost_samples"].as_u64(), Some(0), "{r}");
    let ctl = &r["processes"]["controller"]["totals"];
    assert_eq!(ctl["iterations"].as_u64(), Some(1200), "{ctl}");

    // hil replay --controller-under-test takes the Python program too: open loop against
    // the Rust run's record, every command equal.
    let rep = StackDir::new("pyr", "replay");
    let out = rep.dir.join("cut");
    let mut args = vec![
        "replay".to_string(),
        rust.display().to_string(),
        "--controller-under-test".into(),
        sc.display().to_string(),
        "--out".into(),
        out.display().to_string(),
        "--stack".into(),
        rep.stack().into(),
        "--".into(),
    ];
    args.extend(cmd);
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = hil(&args);
    check(&o, "hil replay --controller-under-test -- python pid.py");
    let cmp: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("comparison.json")).unwrap())
            .unwrap();
    assert_eq!(
        cmp["commands"]["max_abs_u_diff"].as_f64(),
        Some(0.0),
        "{cmp}"
    );
}

#[test]
fn a_python_rst_law_from_hil_design_runs_the_rust_uhpc_within_1e_9() {
    let case = StackDir::new("py", "rst");
    let sc = scenario(&case, "uhpc.toml", 1200, None, "");
    let rust = case.dir.join("rust");
    let py = case.dir.join("python");
    check(
        &run_to(&launch(&case, &sc, "lockstep", None, ""), &rust),
        "Rust UHPC",
    );
    let cmd = python("examples/python/rst.py", &[]);
    check(
        &run_to(&launch(&case, &sc, "lockstep", Some(&cmd), ""), &py),
        "Python RST",
    );
    let (head, a) = csv(&rust.join("trajectory.csv"));
    let (head_b, b) = csv(&py.join("trajectory.csv"));
    assert_eq!(head, head_b);
    assert_eq!(a.len(), 1200);
    assert_eq!(a.len(), b.len());
    let mut worst = (0.0f64, String::new(), 0usize);
    for (col, name) in head.iter().enumerate() {
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            if let (Ok(x), Ok(y)) = (x[col].parse::<f64>(), y[col].parse::<f64>()) {
                let d = (x - y).abs();
                if d > worst.0 || (x.is_nan() != y.is_nan()) {
                    worst = (if d.is_nan() { f64::INFINITY } else { d }, name.clone(), i);
                }
            }
        }
    }
    assert!(
        worst.0 <= 1e-9,
        "largest difference {} in column {} at row {}",
        worst.0,
        worst.1,
        worst.2
    );
}

#[test]
fn a_killed_python_controller_is_restarted_and_re_enters_bumplessly() {
    let case = StackDir::new("py", "kill9");
    let sc = scenario(
        &case,
        "scenario.toml",
        3000,
        Some(PID),
        "[plant.watchdog]\nperiods = 3\nsafe_value = 0.2\n",
    );
    let cmd = python("examples/python/pid.py", &[]);
    let out = case.dir.join("run");
    let run = spawn_run(&launch(&case, &sc, "100", Some(&cmd), ""), &out);
    case.wait_loop_running();
    let pid = find_pid("python3", case.stack()).expect("the Python controller runs");
    std::thread::sleep(Duration::from_millis(1000));
    // SAFETY: kill(2) on the test's own Python controller.
    unsafe { libc::kill(pid, libc::SIGKILL) };
    let o = finish(run, Duration::from_secs(90));
    let all = text(&o);
    assert!(o.status.success(), "{all}");
    assert!(all.contains("restarting it (1 of 3)"), "{all}");
    let log = std::fs::read_to_string(out.join("controller.log")).unwrap();
    assert!(log.contains("re-entering at tick"), "{log}");
    let r = report(&out);
    assert_eq!(
        r["services"]["command"]["restarts"].as_u64(),
        Some(1),
        "{}",
        r["services"]
    );
    assert!(
        r["processes"]["plant"]["totals"]["watchdog_trips"]
            .as_u64()
            .unwrap()
            >= 1
    );
    // Every sensor sample was recorded through the outage, and the first command of the
    // restarted controller equals the Rust law's resumed from the same history, within 1e-9.
    assert_eq!(reentry::sensors(&out).len(), 3000);
    reentry::check(&out, &sc, 0.2);
}

#[test]
fn a_late_python_controller_is_counted_command_late_and_trips_the_watchdog() {
    let case = StackDir::new("py", "late");
    let sc = scenario(
        &case,
        "scenario.toml",
        400,
        None,
        "[plant.watchdog]\nperiods = 3\nsafe_value = 0.2\n",
    );
    let cmd = python("tests/python/late_controller.py", &["--late-from", "100"]);
    let out = case.dir.join("run");
    let o = run_to(&launch(&case, &sc, "100", Some(&cmd), ""), &out);
    check(&o, "late Python controller");
    let r = report(&out);
    let plant = &r["processes"]["plant"]["totals"];
    assert!(
        plant["misses_command_late"].as_u64().unwrap() >= 4,
        "{plant}"
    );
    assert!(plant["watchdog_trips"].as_u64().unwrap() >= 1, "{plant}");
    assert_eq!(r["lost_samples"].as_u64(), Some(0), "{r}");
}

#[test]
fn a_wrong_mirror_and_a_second_controller_are_refused_with_the_reason() {
    let case = StackDir::new("py", "refuse");
    let sc = scenario(&case, "scenario.toml", 100_000, None, "");
    let out = case.dir.join("run");
    let run = spawn_run(&launch(&case, &sc, "100", None, ""), &out);
    case.wait_loop_running();
    let py = venv_python();
    let wrong = Command::new(&py)
        .arg(workspace().join("tests/python/wrong_mirror.py"))
        .args(["--stack", case.stack()])
        .output()
        .unwrap();
    let second = Command::new(&py)
        .arg(workspace().join("examples/python/rst.py"))
        .args(["--scenario", sc.to_str().unwrap(), "--stack", case.stack()])
        .output()
        .unwrap();
    // SAFETY: kill(2) on the test's own hil run.
    unsafe { libc::kill(run.id() as i32, libc::SIGINT) };
    let _ = finish(run, Duration::from_secs(60));
    let w = text(&wrong);
    eprintln!("wrong mirror: {w}");
    assert_eq!(wrong.status.code(), Some(2), "{w}");
    let service = format!("hil/{}/sensor", case.stack());
    assert!(
        w.contains(&service)
            && w.contains("hil::SensorSample")
            && w.contains("64")
            && w.contains("40"),
        "{w}"
    );
    let s = text(&second);
    assert_eq!(second.status.code(), Some(2), "{s}");
    assert!(s.contains("already has a controller"), "{s}");
}

#[test]
fn a_missing_program_or_one_that_dies_before_readiness_is_named_with_its_command() {
    let case = StackDir::new("py", "missing");
    let sc = scenario(&case, "scenario.toml", 50, None, "");
    let missing = vec!["no-such-python-xyz".to_string(), "ctl.py".into()];
    let o = run_to(
        &launch(&case, &sc, "lockstep", Some(&missing), ""),
        &case.dir.join("a"),
    );
    let t = text(&o);
    assert_eq!(o.status.code(), Some(2), "{t}");
    assert!(
        t.contains("process `controller`")
            && t.contains("no-such-python-xyz ctl.py")
            && t.contains("not on PATH"),
        "{t}"
    );
    let dies = python("tests/python/no_such_script.py", &[]);
    let o = run_to(
        &launch(&case, &sc, "lockstep", Some(&dies), ""),
        &case.dir.join("b"),
    );
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(
        t.contains("controller (command `")
            && t.contains("no_such_script.py")
            && t.contains("before it was ready"),
        "{t}"
    );
}

#[test]
fn a_live_setpoint_reaches_the_python_controller_and_sigint_ends_it_cleanly() {
    let case = StackDir::new("py", "setpoint");
    let sc = scenario(&case, "scenario.toml", 100_000, Some(PID), "");
    let cmd = python("examples/python/pid.py", &[]);
    let out = case.dir.join("run");
    let run = spawn_run(&launch(&case, &sc, "100", Some(&cmd), ""), &out);
    case.wait_loop_running();
    std::thread::sleep(Duration::from_millis(300));
    let sp = hil(&["setpoint", "2.0", "--hold", "--stack", case.stack()]);
    check(&sp, "hil setpoint");
    assert!(
        String::from_utf8_lossy(&sp.stdout).contains("tracks y_r = 2"),
        "{}",
        text(&sp)
    );
    // One outside the plant's range is refused before it is sent: hil setpoint reads the
    // range from the scenario the (Python) controller runs (the wire's refusal by either
    // controller: tests/tests/it/setpoints.rs).
    let bad = hil(&[
        "setpoint",
        "1e6",
        "--stack",
        case.stack(),
        "--timeout-s",
        "1",
    ]);
    assert_eq!(bad.status.code(), Some(2), "{}", text(&bad));
    assert!(text(&bad).contains("[0, 6]"), "{}", text(&bad));
    // SAFETY: kill(2) on the test's own hil run: it stops every process with SIGINT.
    unsafe { libc::kill(run.id() as i32, libc::SIGINT) };
    let o = finish(run, Duration::from_secs(30));
    let all = text(&o);
    assert!(
        all.contains("controller (pid") && all.contains("exit 0"),
        "{all}"
    );
    let log = std::fs::read_to_string(out.join("controller.log")).unwrap();
    assert!(log.contains("stopped by signal"), "{log}");
    let r = report(&out);
    let sp = &r["setpoints"][0];
    assert_eq!(sp["value"].as_f64(), Some(2.0), "{sp}");
    assert_eq!(sp["hold"], "for_good", "{sp}");
    let ctl = &r["processes"]["controller"]["totals"];
    assert!(ctl["iterations"].as_u64().unwrap() >= 1, "{ctl}");
}

#[test]
fn the_python_packages_own_unit_tests_pass() {
    // python/tests: the pure parts (scenario, reference schedule, sequence numbers, rt
    // settings) and the loop's rules against scripted services, in stacks of their own.
    let o = Command::new(venv_python())
        .args(["-m", "unittest", "discover", "-s", "python/tests", "-v"])
        .current_dir(workspace())
        .output()
        .unwrap();
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(t.contains("OK"), "{t}");
}
