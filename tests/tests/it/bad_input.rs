//! Bad input of every kind is refused before anything runs, with a message that names the
//! file (or the command line), the field and the value.

use hil_tests::{bin, workspace};
use std::path::PathBuf;
use std::process::Command;

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("hil-bad-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn write(name: &str, text: &str) -> PathBuf {
    let p = dir().join(name);
    std::fs::write(&p, text).unwrap();
    p
}

/// `hil ARGS` must fail and its stderr contain every needle.
fn refused(args: &[&str], needles: &[&str]) {
    let out = Command::new(bin("hil")).args(args).output().unwrap();
    assert!(!out.status.success(), "{args:?} was accepted");
    let err = String::from_utf8_lossy(&out.stderr);
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` missing from: {err}");
    }
}

const OK_CONTROLLER: &str = "[controller]\nlaw = \"uhpc\"\nny = 6\nlambda = 4.0\n";

#[test]
fn at_least_ten_kinds_of_bad_input_are_refused_with_their_messages() {
    // Unique per run: nothing may start, but if a check were missing no two runs collide.
    let stack = format!("bad{}", std::process::id());
    let mut kinds = 0;
    let mut case = |file: &str, text: &str, needles: &[&str]| {
        let p = write(file, text);
        refused(
            &[
                "run",
                p.to_str().unwrap(),
                "--lockstep",
                "--stack",
                &stack,
                "--out",
                dir().join("out").to_str().unwrap(),
            ],
            needles,
        );
        kinds += 1;
    };
    // Scenario files, through `hil run`.
    case(
        "typo.toml",
        &format!("samples = 10\nhorizn = 3\n{OK_CONTROLLER}"),
        &["typo.toml", "horizn"],
    );
    case(
        "ny.toml",
        "[controller]\nlaw = \"uhpc\"\nny = 0\n",
        &["ny.toml", "controller.ny", "0"],
    );
    case(
        "lambda.toml",
        "[controller]\nlaw = \"gpc\"\nny = 5\nlambda = -2.5\n",
        &["lambda.toml", "controller.lambda", "-2.5"],
    );
    case(
        "c.toml",
        &format!("[model]\na = [1.0, -0.9]\nb = [0.1]\nc = [1.0, -2.5]\n{OK_CONTROLLER}"),
        &["model.c", "2.5", "outside the unit circle"],
    );
    case(
        "a.toml",
        &format!("[model]\na = [2.0, -0.9]\nb = [0.1]\n{OK_CONTROLLER}"),
        &["a.toml", "model.a[0]", "2"],
    );
    case(
        "noise.toml",
        &format!("{OK_CONTROLLER}[[events]]\nkind = \"noise\"\nt = 1.0\nvariance = -0.1\n"),
        &["events[0].variance", "-0.1"],
    );
    case(
        "ref.toml",
        &format!(
            "{OK_CONTROLLER}[reference]\nsteps = [{{ t = 0.0, value = 1.0 }}, {{ t = 100.0, value = 2.0 }}, {{ t = 50.0, value = 3.0 }}]\n"
        ),
        &["reference.steps[2].t", "50"],
    );
    case(
        "limits.toml",
        "[controller]\nlaw = \"uhpc\"\nny = 6\nlambda = 4.0\n[controller.limits]\nu_min = 1.0\nu_max = -1.0\n",
        &["controller.limits.u_min", "1"],
    );
    case(
        "unstable.toml",
        "[controller]\nlaw = \"pid\"\nkp = -400.0\nki = 0.0\nkd = 0.0\n",
        &["unstable closed loop", "allow_unstable"],
    );
    case(
        "params.toml",
        &format!("{OK_CONTROLLER}[plant.params]\nda = -0.072\nphi = 20.0\nb = 8.0\nbeta = 0.3\n"),
        &["plant.params.da", "-0.072"],
    );
    case(
        "law.toml",
        "[controller]\nlaw = \"fuzzy\"\n",
        &["law.toml", "fuzzy"],
    );
    // Launch files.
    let sc = workspace().join("scenarios/fig4.toml");
    case(
        "stack.toml",
        &format!("stack = \"no spaces!\"\nscenario = \"{}\"\n", sc.display()),
        &["stack.toml", "stack", "no spaces!"],
    );
    case(
        "mode.toml",
        &format!(
            "stack = \"ok\"\nscenario = \"{}\"\n[time]\nmode = \"warp\"\n",
            sc.display()
        ),
        &["time.mode", "warp"],
    );
    case(
        "dup.toml",
        &format!(
            "stack = \"ok\"\nscenario = \"{}\"\n[[process]]\nname = \"plant\"\n[[process]]\nname = \"plant\"\n",
            sc.display()
        ),
        &["process[1].name", "only once"],
    );
    case(
        "restart.toml",
        &format!(
            "stack = \"ok\"\nscenario = \"{}\"\n[[process]]\nname = \"controller\"\nrestart = \"always-maybe\"\n",
            sc.display()
        ),
        &["process[0].restart", "always-maybe"],
    );
    assert!(kinds >= 10);
    // Command-line arguments.
    let fig4 = sc.to_str().unwrap();
    refused(
        &["run", fig4, "--time-scale", "0", "--stack", &stack],
        &["--time-scale", "0"],
    );
    refused(
        &["design", "--law", "uhpc", "--ny", "4", "--ts", "-1"],
        &["--ts", "-1"],
    );
    refused(&["setpoint", "NaN", "--stack", &stack], &["NaN"]);
    refused(&["soak", fig4, "--duration", "soon"], &["soon"]);
    refused(
        &[
            "simulate",
            "/nonexistent/x.toml",
            "--out",
            dir().to_str().unwrap(),
        ],
        &["/nonexistent/x.toml"],
    );
}

/// `hil ARGS` must exit 2 (bad input) and return its stderr.
fn exit_2(args: &[&str]) -> String {
    let out = Command::new(bin("hil")).args(args).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    err
}

#[test]
fn a_toml_error_keeps_its_lines_names_the_field_and_suggests_the_key() {
    let p = write(
        "lamda.toml",
        "name = \"t\"\nsamples = 10\n[controller]\nlaw = \"uhpc\"\nny = 18\nlamda = 10.0\n",
    );
    let out = dir().join("lamda-out");
    let err = exit_2(&[
        "simulate",
        p.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(
        err.contains(
            "lamda.toml: field `controller.lamda`: TOML parse error at line 6, column 1\n"
        ),
        "{err}"
    );
    assert!(
        err.contains("\n6 | lamda = 10.0\n") && err.contains("^^^^^"),
        "{err}"
    );
    assert!(
        err.contains("did you mean `lambda`?") && !err.contains(" | | "),
        "{err}"
    );
}

#[test]
fn a_launch_file_is_told_from_a_scenario_by_its_keys_and_its_scenario_path_explained() {
    let d = dir().join("kind");
    std::fs::create_dir_all(&d).unwrap();
    let nostack = d.join("nostack.toml");
    std::fs::write(
        &nostack,
        "scenario = \"fig4.toml\"\n[time]\nmode = \"lockstep\"\n",
    )
    .unwrap();
    let err = exit_2(&["run", nostack.to_str().unwrap()]);
    assert!(
        err.contains("missing field `stack`") && err.contains("read as a launch file"),
        "{err}"
    );
    // The README's launch example copied outside the repository.
    let away = d.join("rig.toml");
    std::fs::write(
        &away,
        "stack = \"rig1\"\nscenario = \"scenarios/fig4.toml\"\n",
    )
    .unwrap();
    let err = exit_2(&["run", away.to_str().unwrap()]);
    let tried = d.join("scenarios/fig4.toml");
    assert!(
        err.contains(&format!("cannot read {}", tried.display())),
        "{err}"
    );
    assert!(
        err.contains("taken from the launch file's directory"),
        "{err}"
    );
    // A scenario that is not one says what a scenario needs.
    let bare = d.join("bare.toml");
    std::fs::write(&bare, "samples = 10\n").unwrap();
    let err = exit_2(&["run", bare.to_str().unwrap()]);
    assert!(
        err.contains("read as a scenario") && err.contains("controller"),
        "{err}"
    );
}

#[test]
fn a_launch_that_cannot_work_is_refused_before_any_process_starts() {
    let d = dir().join("preflight");
    std::fs::create_dir_all(&d).unwrap();
    let modbus =
        std::fs::read_to_string(workspace().join("scenarios/hw/cstr_device.toml")).unwrap();
    let sc = d.join("hw.toml");
    std::fs::write(&sc, &modbus).unwrap();
    let launch = d.join("hw-launch.toml");
    let stack = format!("pre{}", std::process::id());
    std::fs::write(
        &launch,
        format!("stack = \"{stack}\"\nscenario = \"hw.toml\"\n"),
    )
    .unwrap();
    let typo = d.join("typo-launch.toml");
    std::fs::write(
        &typo,
        format!("stack = \"{stack}\"\nscenario = \"hw.toml\"\n[[process]]\nname = \"controller\"\nbinary = \"hil-contoller\"\n"),
    )
    .unwrap();
    let doubled = d.join("out-launch.toml");
    std::fs::write(
        &doubled,
        format!("stack = \"{stack}\"\nscenario = \"hw.toml\"\n[[process]]\nname = \"plant\"\nargs = [\"--out\", \"runs/hw\"]\n"),
    )
    .unwrap();
    let out = d.join("out");
    let (l, t, o) = (
        launch.to_str().unwrap(),
        typo.to_str().unwrap(),
        out.to_str().unwrap(),
    );
    let sc_name = sc.display().to_string();
    for (args, needles) in [
        (
            vec!["run", l, "--lockstep", "--out", o],
            vec![sc_name.as_str(), "not --lockstep", l],
        ),
        (
            vec!["run", l, "--time-scale", "100", "--out", o],
            vec![
                sc_name.as_str(),
                "plant.modbus.timeout_ms` = 10",
                "(3000 µs)",
            ],
        ),
        (
            vec!["run", t, "--time-scale", "10", "--out", o],
            vec![t, "process `controller`", "hil-contoller does not exist"],
        ),
        (
            vec!["run", doubled.to_str().unwrap(), "--out", o],
            vec!["process[0].args[0]` = \"--out\""],
        ),
    ] {
        let err = exit_2(&args);
        for n in needles {
            assert!(err.contains(n), "{args:?}: `{n}` missing from: {err}");
        }
        // Refused before anything started: no run directory, no copy of the scenario named.
        assert!(!out.exists(), "{args:?} created {}", out.display());
        assert!(!err.contains("scenario.toml:"), "{err}");
    }
}

#[test]
fn a_soak_on_a_stack_in_use_is_refused_and_writes_nothing() {
    let case = hil_tests::StackDir::new("b", "soakbusy");
    let busy = case.dir.join("busy");
    let mut run = Command::new(bin("hil"))
        .args([
            "run",
            workspace().join("scenarios/fig4.toml").to_str().unwrap(),
        ])
        .args(["--time-scale", "100", "--stack", case.stack(), "--out"])
        .arg(&busy)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let ready = [hil_common::services::ServiceId::Ready("plant".into())];
    let t0 = std::time::Instant::now();
    while hil_common::transport::missing_services(&case.names, &ready)
        .map(|m| !m.is_empty())
        .unwrap_or(true)
    {
        assert!(t0.elapsed().as_secs() < 20, "the stack never came up");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let soak = case.dir.join("soak");
    let out = Command::new(bin("hil"))
        .args([
            "soak",
            workspace().join("scenarios/demo.toml").to_str().unwrap(),
        ])
        .args(["--duration", "3s", "--stack", case.stack(), "--out"])
        .arg(&soak)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("is already running"), "{err}");
    assert!(!soak.exists(), "the refused soak wrote {}", soak.display());
    assert!(run.wait().unwrap().success());
}

#[test]
fn every_process_argument_is_checked_before_the_first_process_starts() {
    let d = dir().join("process-args");
    std::fs::create_dir_all(&d).unwrap();
    let demo = workspace().join("scenarios/demo.toml");
    let stack = format!("r2{}_args", std::process::id());
    let out = d.join("out");
    let o = out.to_str().unwrap();
    // A launch at 1 ms per tick whose `[[process]]` table is `table`.
    let launch = |name: &str, table: &str| {
        let p = d.join(name);
        std::fs::write(
            &p,
            format!(
                "stack = \"{stack}\"\nscenario = \"{}\"\n[time]\nmode = \"scaled\"\nscale = 300\n[[process]]\n{table}\n",
                demo.display()
            ),
        )
        .unwrap();
        p.display().to_string()
    };
    let guard = launch(
        "guard.toml",
        "name = \"plant\"\nargs = [\"--guard-us\", \"5000\"]",
    );
    let typo = launch(
        "typo.toml",
        "name = \"plant\"\nargs = [\"--spinn-us\", \"3\"]",
    );
    let wake = launch(
        "wake.toml",
        "name = \"controller\"\nargs = [\"--wake\", \"sometimes\"]",
    );
    let metrics = launch(
        "metrics.toml",
        "name = \"monitor\"\nargs = [\"--metrics\", \"0.0.0.0:9464\"]",
    );
    let demo = demo.display().to_string();
    for (args, needles) in [
        (
            // Ts = 0.3 s at ×100000 is 3 µs per tick: below the plant's 10 µs.
            vec![
                "run",
                &demo,
                "--time-scale",
                "100000",
                "--stack",
                &stack,
                "--out",
                o,
            ],
            vec![
                "--time-scale 100000: the period would be 3000 ns; at least 10 µs are needed",
                "Ts = 0.3 s in",
                "hil-plant would refuse it at its start, so nothing was started",
            ],
        ),
        (
            vec!["run", &guard, "--out", o],
            vec![
                "--guard-us 5000: the guard must be shorter than the period (1000 µs)",
                "process `plant` with args [\"--guard-us\", \"5000\"]",
                guard.as_str(),
            ],
        ),
        (
            vec!["run", &typo, "--out", o],
            vec![
                "unexpected argument '--spinn-us' found",
                "'--spin-us'",
                "process `plant`",
            ],
        ),
        (
            vec!["run", &wake, "--out", o],
            vec![
                "invalid value 'sometimes' for '--wake",
                "process `controller`",
                "hil-controller would refuse it",
            ],
        ),
        (
            vec!["run", &metrics, "--out", o],
            vec![
                "--metrics 0.0.0.0:9464: must be a loopback address",
                "process `monitor`",
                "hil-monitor would refuse it",
            ],
        ),
    ] {
        let err = exit_2(&args);
        for n in needles {
            assert!(err.contains(n), "{args:?}: `{n}` missing from: {err}");
        }
        // Refused before anything started: no run directory (made before the monitor starts).
        assert!(!out.exists(), "{args:?} created {}", out.display());
    }
}

#[test]
fn a_file_is_told_what_its_kind_lacks_and_not_what_it_has() {
    let d = dir().join("note");
    std::fs::create_dir_all(&d).unwrap();
    // A typo in a scenario that has its [controller] table.
    let typo = d.join("typo.toml");
    std::fs::write(&typo, format!("samples = 10\nhorizn = 3\n{OK_CONTROLLER}")).unwrap();
    let err = exit_2(&["run", typo.to_str().unwrap(), "--lockstep"]);
    assert!(
        err.contains("horizn")
            && err.contains("(read as a scenario: it has a [controller] table")
            && !err.contains("a scenario needs a [controller] table"),
        "{err}"
    );
    // A launch file with `stack` and `scenario`, and a bad [time].
    let sc = workspace().join("scenarios/fig4.toml");
    let warp = d.join("warp.toml");
    std::fs::write(
        &warp,
        format!(
            "stack = \"ok\"\nscenario = \"{}\"\n[time]\nmode = \"warp\"\n",
            sc.display()
        ),
    )
    .unwrap();
    let err = exit_2(&["run", warp.to_str().unwrap()]);
    assert!(
        err.contains("warp")
            && err.contains("(read as a launch file: it has `stack`, `scenario`, [time]")
            && !err.contains("needs `stack` and `scenario`"),
        "{err}"
    );
}

#[test]
fn export_takes_a_samples_bin_as_replay_and_identify_do_and_says_each_error_once() {
    use hil_monitor::record::{Record, RecordWriter, Sample};
    let d = dir().join("export");
    std::fs::create_dir_all(&d).unwrap();
    let record = d.join("samples.bin");
    let mut w = RecordWriter::create(&record).unwrap();
    for k in 0..20u64 {
        let sensor = hil_common::samples::SensorSample {
            seq: k,
            k,
            y: 0.1 * k as f64,
            ..Default::default()
        };
        w.write(&Record {
            t_recv_ns: 1_000 + k,
            sample: Sample::Sensor(sensor),
        })
        .unwrap();
    }
    w.flush().unwrap();
    drop(w);
    std::fs::write(d.join("scenario.toml"), "name = \"t\"\n").unwrap();
    let mcap = d.join("out.mcap");
    let out = Command::new(bin("hil"))
        .args([
            "export",
            record.to_str().unwrap(),
            "--mcap",
            mcap.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("20 messages") && stdout.contains("attached scenario.toml"),
        "{stdout}"
    );
    assert!(mcap.is_file());
    // Each error once: a record cut short, an MCAP file that cannot be written, no record.
    let cut = d.join("cut");
    std::fs::create_dir_all(&cut).unwrap();
    let bytes = std::fs::read(&record).unwrap();
    std::fs::write(cut.join("samples.bin"), &bytes[..bytes.len() - 7]).unwrap();
    let nowhere = d.join("no/such/dir/x.mcap");
    for (args, needle) in [
        (
            vec![
                "export",
                cut.to_str().unwrap(),
                "--mcap",
                mcap.to_str().unwrap(),
            ],
            "file ends inside the record",
        ),
        (
            vec![
                "export",
                record.to_str().unwrap(),
                "--mcap",
                nowhere.to_str().unwrap(),
            ],
            "No such file or directory",
        ),
        (
            vec![
                "export",
                d.join("none").to_str().unwrap(),
                "--mcap",
                mcap.to_str().unwrap(),
            ],
            "no such file or directory",
        ),
    ] {
        let err = exit_2(&args);
        assert_eq!(err.matches(needle).count(), 1, "{args:?}: {err}");
    }
}

#[test]
fn the_device_without_pymodbus_names_the_package_and_version_to_install() {
    // `python3 -S`: without site-packages, where pip puts pymodbus.
    let has = Command::new("python3")
        .args(["-S", "-c", "import pymodbus"])
        .output()
        .unwrap();
    assert!(
        !has.status.success(),
        "pymodbus is importable without site-packages: this test cannot hide it"
    );
    let out = Command::new("python3")
        .args(["-S", "tools/cstr_device.py", "5020"])
        .current_dir(workspace())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(
        err.contains("needs pymodbus 3.16.1 (pymodbus is not installed")
            && err.contains("python3 -m pip install pymodbus==3.16.1")
            && !err.contains("Traceback"),
        "{err}"
    );
    assert!(err.contains(hil_tests::device::PYMODBUS), "{err}");
    // A release without the simulator API the device uses: named with its version.
    let fake = dir().join("fake-pymodbus/pymodbus");
    std::fs::create_dir_all(&fake).unwrap();
    std::fs::write(fake.join("__init__.py"), "__version__ = \"2.5.3\"\n").unwrap();
    let out = Command::new("python3")
        .args(["tools/cstr_device.py", "5020"])
        .env("PYTHONPATH", fake.parent().unwrap())
        .current_dir(workspace())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("(pymodbus 2.5.3 is installed"), "{err}");
}
