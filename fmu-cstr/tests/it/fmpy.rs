//! The packed FMUs under an independent importer, fmpy 0.3.32: `validate_fmu` finds no
//! problem in either archive, and `simulate_fmu` over 200 steps of 0.3 s with a fixed input
//! gives y and x1 bit-identical to the plant crate's `step_discrete` iterated over the same
//! communication steps, and within 1e-12 of the emulator's fixed Ts = 0.3 iteration. A
//! diverging run fails in DoStep with the reason logged under `logStatusError`, through
//! fmpy's FMI 2.0 logger (which formats the variadic arguments) and its FMI 3.0 callback.
//!
//! fmpy runs in the Python virtual environment `<workspace>/target/py-venv`, created on
//! first use ([`fmpy_python`]); a failing `pip install` fails the test with pip's output.

use crate::support;

use std::fs::{self, File};
use std::path::{Path, PathBuf};
use std::process::Command;

use hil_common::scenario::CstrParams;
use hil_fmu_cstr::FmiVersion;
use hil_plant::cstr::CstrState;
use support::{STEPS, TS, input, packed, reference};

/// What the environment needs: fmpy at the version the FMUs are checked against (it pulls
/// in numpy, lxml, ...), and numpy for the input signal.
const REQUIREMENTS: [&str; 2] = ["fmpy==0.3.32", "numpy"];

/// Run `cmd`, panicking with its output if it cannot start or fails.
fn run(what: &str, cmd: &mut Command) -> String {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: {cmd:?} cannot run: {e}"));
    assert!(
        out.status.success(),
        "{what} failed ({}): {cmd:?}\n--- stderr ---\n{}\n--- stdout ---\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr),
        String::from_utf8_lossy(&out.stdout)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The `python3` of `<workspace>/target/py-venv` with fmpy 0.3.32 importable.
///
/// Under an exclusive `flock` on `target/py-venv.lock` (the lock the workspace's other
/// Python tests take, so one process at a time creates or changes the environment): an
/// existing environment whose fmpy is 0.3.32 is used as it is (whatever else it holds);
/// otherwise it is created if missing (`python3 -m venv`) and `pip install fmpy==0.3.32
/// numpy` runs in it. A failure panics with the failing command's output: the test fails,
/// it is never skipped.
fn fmpy_python() -> PathBuf {
    let workspace = Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("the crate is a workspace member");
    let target = workspace.join("target");
    fs::create_dir_all(&target).expect("target/");
    let lock = File::options()
        .create(true)
        .truncate(false)
        .write(true)
        .open(target.join("py-venv.lock"))
        .expect("target/py-venv.lock");
    lock.lock().expect("flock target/py-venv.lock");
    let venv = target.join("py-venv");
    let python = venv.join("bin/python3");
    let has_fmpy = || {
        python.is_file()
            && Command::new(&python)
                .args([
                    "-c",
                    "import fmpy, numpy, sys; sys.exit(fmpy.__version__ != '0.3.32')",
                ])
                .output()
                .is_ok_and(|o| o.status.success())
    };
    if !has_fmpy() {
        if !python.is_file() {
            eprintln!("creating the Python environment {}", venv.display());
            run(
                "creating the Python virtual environment",
                Command::new("python3")
                    .args(["-m", "venv"])
                    .arg(&venv)
                    .current_dir(workspace),
            );
        }
        run(
            "pip install fmpy",
            Command::new(&python)
                .args([
                    "-m",
                    "pip",
                    "install",
                    "--disable-pip-version-check",
                    "--no-input",
                    "--quiet",
                ])
                .args(REQUIREMENTS),
        );
        assert!(has_fmpy(), "fmpy 0.3.32 not importable after pip install");
    }
    python
}

/// Validates both archives, simulates them with the input of `inputs.csv` and writes
/// `<name>.csv` (time, y, x1, every float as Python's round-tripping `repr`) and
/// `report.json` (problems, the diverging run's exception and log).
const SCRIPT: &str = r#"
import csv, json, sys
import numpy as np
import fmpy
from fmpy.validation import validate_fmu

fmu2, fmu3, inputs_csv, out_dir = sys.argv[1:5]
with open(inputs_csv) as f:
    rows = list(csv.reader(f))[1:]
signals = np.zeros(len(rows), dtype=[('time', np.float64), ('u', np.float64)])
signals['time'] = [float(r[0]) for r in rows]
signals['u'] = [float(r[1]) for r in rows]
stop = float(signals['time'][-1])

report = {}
for name, path in (('fmi2', fmu2), ('fmi3', fmu3)):
    entry = {'problems': validate_fmu(path)}
    result = fmpy.simulate_fmu(path, start_time=0.0, stop_time=stop, output_interval=0.3,
                               step_size=0.3, input=signals, output=['y', 'x1'])
    with open(f'{out_dir}/{name}.csv', 'w') as f:
        f.write('time,y,x1\n')
        for row in result:
            f.write(f"{float(row['time'])!r},{float(row['y'])!r},{float(row['x1'])!r}\n")
    messages = []
    if name == 'fmi2':
        def logger(env, instance_name, status, category, message):
            messages.append([int(status), category.decode(), message.decode()])
    else:
        def logger(env, status, category, message):
            messages.append([int(status), category.decode(), message.decode()])
    try:
        fmpy.simulate_fmu(path, start_time=0.0, stop_time=stop, output_interval=0.3,
                          start_values={'da': 1000.0}, input=signals, output=['y'],
                          logger=logger)
        entry['diverged'] = None
    except Exception as e:
        entry['diverged'] = str(e)
    entry['messages'] = messages
    report[name] = entry

with open(f'{out_dir}/report.json', 'w') as f:
    json.dump(report, f, indent=1)
"#;

/// Read `time,y,x1` rows.
fn read_csv(path: &Path) -> Vec<[f64; 3]> {
    let text = fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("time,y,x1"));
    lines
        .map(|l| {
            let v: Vec<f64> = l
                .split(',')
                .map(|x| x.parse().unwrap_or_else(|e| panic!("{x:?} in {l:?}: {e}")))
                .collect();
            [v[0], v[1], v[2]]
        })
        .collect()
}

#[test]
fn fmpy_validates_both_fmus_and_simulates_them_bit_identically() {
    let python = fmpy_python();
    let dir = tempfile::tempdir().unwrap();
    let fmu2 = packed(dir.path(), FmiVersion::Fmi2);
    let fmu3 = packed(dir.path(), FmiVersion::Fmi3);

    // The input, sampled on the communication grid t_k = k·0.3 (k = 0..=STEPS). fmpy sets
    // the input at the start of each step, at t_k, before DoStep(t_k, h), and holds it over
    // the step (the FMU cannot interpolate inputs). Between samples it interpolates
    // linearly, but at t_k itself — the only times it asks — the weights are exactly 0 and 1
    // (t_k is computed the same way here and in fmpy: k·0.3 in double precision), so it
    // sets exactly u(k): the input is piecewise constant, u(k) over [t_k, t_{k+1}), as the
    // emulator's u(k-1) of eq (37).
    let t = |k: usize| k as f64 * TS;
    let mut csv = String::from("time,u\n");
    for k in 0..=STEPS {
        csv.push_str(&format!("{},{}\n", t(k), input(k)));
    }
    let inputs = dir.path().join("inputs.csv");
    fs::write(&inputs, csv).unwrap();
    let script = dir.path().join("run_fmpy.py");
    fs::write(&script, SCRIPT).unwrap();
    run(
        "the fmpy script",
        Command::new(&python)
            .arg(&script)
            .arg(&fmu2)
            .arg(&fmu3)
            .arg(&inputs)
            .arg(dir.path()),
    );

    let report: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(dir.path().join("report.json")).unwrap()).unwrap();
    let p = CstrParams::default();
    let rest = CstrState { x1: 0.0, x2: 0.0 };
    // fmpy's communication points are t_{k+1} = (k+1)·0.3 and its step sizes
    // h_k = t_{k+1} - t_k, which differ from 0.3 in the last bits (0.9 - 0.6 =
    // 0.29999999999999993): the FMU integrates over the h it is given, so the exact
    // counterpart is the plant iterated over those h_k.
    let same_steps = reference(&p, rest, 0, STEPS, |k| t(k + 1) - t(k));
    let fixed_ts = reference(&p, rest, 0, STEPS, |_| TS);
    for name in ["fmi2", "fmi3"] {
        let entry = &report[name];
        assert_eq!(
            entry["problems"],
            serde_json::json!([]),
            "{name}: fmpy.validation.validate_fmu"
        );
        let rows = read_csv(&dir.path().join(format!("{name}.csv")));
        assert_eq!(
            rows.len(),
            STEPS + 1,
            "{name}: one row per communication point"
        );
        let mut largest = 0.0_f64;
        for (k, row) in rows.iter().enumerate() {
            assert_eq!(row[0], t(k), "{name}: time at k = {k}");
            let (x, e) = (same_steps[k], fixed_ts[k]);
            assert_eq!(row[1].to_bits(), x.x2.to_bits(), "{name}: y at k = {k}");
            assert_eq!(row[2].to_bits(), x.x1.to_bits(), "{name}: x1 at k = {k}");
            largest = largest
                .max((row[1] - e.x2).abs())
                .max((row[2] - e.x1).abs());
        }
        assert!(
            largest <= 1e-12,
            "{name}: {largest:e} from the fixed-Ts iteration"
        );
        eprintln!(
            "{name}: fmpy's y and x1 bit-identical to step_discrete over fmpy's step sizes; \
             largest difference from the fixed Ts = 0.3 iteration {largest:e}"
        );

        let diverged = entry["diverged"]
            .as_str()
            .unwrap_or_else(|| panic!("{name}: the Da = 1000 run did not fail: {entry}"));
        let function = format!("{name}DoStep");
        assert!(diverged.contains(&function), "{name}: {diverged}");
        let messages = entry["messages"].as_array().unwrap();
        assert!(
            messages.iter().any(|m| m[0] == 3
                && m[1] == "logStatusError"
                && m[2]
                    .as_str()
                    .is_some_and(|s| s.contains(&format!("{function}: the state is not finite")))),
            "{name}: {messages:?}"
        );
    }
}
