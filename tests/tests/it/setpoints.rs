//! Live setpoints and the plant's setpoint range: a typo is refused before it acts, by
//! `hil setpoint` at once with the range, and by either controller (Rust or Python) on the
//! wire (`SETPOINT_REFUSED` on its next command); `hil setpoint` waits for a stack that is
//! still starting.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use hil_tests::python::venv_python;
use hil_tests::{StackDir, bin, workspace};

fn hil(args: &[&str]) -> Output {
    hil_tests::hil_output(args)
}

fn text(o: &Output) -> String {
    hil_tests::output_text(o)
}

/// A launch file for fig4 with `samples` ticks at ×100 on the case's stack, with the
/// controller `command` (`None`: hil-controller).
fn launch(case: &StackDir, samples: u64, command: Option<Vec<String>>) -> PathBuf {
    let sc = case.fig4_scenario(samples, "");
    let mut text = format!(
        "stack = \"{}\"\nscenario = \"{}\"\n[time]\nmode = \"scaled\"\nscale = 100\n",
        case.stack(),
        sc.display()
    );
    if let Some(cmd) = command {
        let list: Vec<String> = cmd.iter().map(|a| format!("{a:?}")).collect();
        text.push_str(&format!(
            "[[process]]\nname = \"controller\"\ncommand = [{}]\n",
            list.join(", ")
        ));
    }
    let p = case.dir.join("launch.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn spawn_run(launch: &Path, out: &Path) -> Child {
    Command::new(bin("hil"))
        .args([
            "run",
            launch.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap()
}

fn stop(mut run: Child) {
    // SAFETY: kill(2) on the test's own hil run: it stops its processes with SIGINT.
    unsafe { libc::kill(run.id() as i32, libc::SIGINT) };
    let t0 = Instant::now();
    while run.try_wait().unwrap().is_none() {
        if t0.elapsed() > Duration::from_secs(30) {
            let _ = run.kill();
            panic!("hil run did not stop within 30 s of SIGINT");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

#[test]
fn a_setpoint_outside_the_range_is_refused_by_hil_setpoint_and_on_the_wire_by_either_controller() {
    let rst_py = vec![
        venv_python().display().to_string(),
        workspace()
            .join("examples/python/rst.py")
            .display()
            .to_string(),
    ];
    for (name, command) in [("rust", None), ("python", Some(rst_py))] {
        let case = StackDir::new("spr", name);
        let run = spawn_run(&launch(&case, 100_000, command), &case.dir.join("run"));
        case.wait_loop_running();
        // hil setpoint checks the range of the scenario the controller runs: refused at
        // once, with the range, exit 2.
        let t0 = Instant::now();
        let o = hil(&["setpoint", "50", "--stack", case.stack()]);
        let refused_in = t0.elapsed();
        // Sent straight onto the service (no check of hil setpoint's own): the controller
        // refuses it and says so on its next command.
        let wire = Command::new(venv_python())
            .arg(workspace().join("tests/python/send_setpoint.py"))
            .args(["--stack", case.stack(), "--value", "50"])
            .output()
            .unwrap();
        // One inside the range applies.
        let ok = hil(&["setpoint", "2.0", "--stack", case.stack()]);
        stop(run);
        let t = text(&o);
        assert_eq!(o.status.code(), Some(2), "{name}: {t}");
        assert!(
            t.contains("setpoint 50") && t.contains("[0, 6]") && t.contains("plant.setpoint_range"),
            "{name}: {t}"
        );
        assert!(
            refused_in < Duration::from_secs(5),
            "{name}: refused after {refused_in:?}, not at once"
        );
        let w = text(&wire);
        assert!(
            wire.status.success() && w.contains("refused at tick") && w.contains("y_r = 1"),
            "{name}: {w}"
        );
        assert!(ok.status.success(), "{name}: {}", text(&ok));
        let log = std::fs::read_to_string(case.dir.join("run/controller.log")).unwrap();
        assert!(
            log.contains("setpoint 50 refused") && log.contains("[0, 6]"),
            "{name}: {log}"
        );
    }
}

#[test]
fn hil_setpoint_waits_for_a_stack_that_is_still_starting() {
    let case = StackDir::new("spw", "wait");
    // Started first, as `hil run … &` followed at once by `hil setpoint` would be.
    let sp = Command::new(bin("hil"))
        .args(["setpoint", "2.0", "--stack", case.stack(), "--wait-s", "60"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(300));
    let run = spawn_run(&launch(&case, 100_000, None), &case.dir.join("run"));
    let o = sp.wait_with_output().unwrap();
    stop(run);
    let t = text(&o);
    assert!(o.status.success(), "{t}");
    assert!(
        t.contains("waiting up to 60 s") && t.contains("tracks y_r = 2"),
        "{t}"
    );
    // Without a stack it gives up after the wait, naming the stack.
    let o = hil(&[
        "setpoint",
        "2.0",
        "--stack",
        "spw-nothing-here",
        "--wait-s",
        "0.5",
    ]);
    let t = text(&o);
    assert!(!o.status.success(), "{t}");
    assert!(
        t.contains("spw-nothing-here") && t.contains("no running controller"),
        "{t}"
    );
}
