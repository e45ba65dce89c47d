//! The FMU fixtures of `hil_tests::fmu_fixtures` are what they claim to be: fmpy (in the
//! tests' venv, `hil_tests::python::venv_python`) validates and simulates the good ones,
//! the C host of `tests/fmu/host.c` runs them outside Python (the pythonfmu Tank with
//! nothing but `python_env()` and a system `PATH`) and agrees with fmpy, each fault mode
//! of `faulty` does what faulty.c says, and every broken archive carries its defect.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use hil_tests::fmu_fixtures::{self as fx, TOO_MANY_ENTRIES, ZIP_BOMB_BYTES};
use hil_tests::python::{python_env, venv_python};

/// A scratch directory, removed when the test passes.
struct Scratch(PathBuf);

impl Scratch {
    fn new(test: &str) -> Self {
        let d = std::env::temp_dir().join(format!("hil-fmu-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("scratch directory");
        Self(d)
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::thread::panicking() {
            eprintln!("kept {} for inspection", self.0.display());
        } else {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// Run `script` with the venv's Python (fmpy importable), `args` as `sys.argv[1:]`;
/// returns its stdout, panics with its stderr when it fails.
fn fmpy(script: &str, args: &[&Path]) -> String {
    let out = Command::new(venv_python())
        .arg("-c")
        .arg(script)
        .args(args)
        .output()
        .expect("the venv's python runs");
    assert!(
        out.status.success(),
        "python failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8")
}

/// fmpy's problems with each FMU of `sys.argv[1:]`, one line each ("[]" when valid).
const VALIDATE: &str = "import sys\n\
from fmpy.validation import validate_fmu\n\
for p in sys.argv[1:]:\n    print(validate_fmu(p))\n";

/// fmpy.simulate_fmu of the FMU argv[1] over 100 steps of 0.3 s with u held at 1 from
/// t = 0, start values from argv[2:] (name=value), printing "t y" per output point.
const SIMULATE: &str = "import sys, numpy as np, fmpy\n\
start = {k: float(v) for k, v in (a.split('=') for a in sys.argv[2:])}\n\
u = np.array([(0.0, 1.0), (30.0, 1.0)], dtype=[('time', np.float64), ('u', np.float64)])\n\
r = fmpy.simulate_fmu(sys.argv[1], start_time=0.0, stop_time=30.0, step_size=0.3,\n\
    output_interval=0.3, input=u, output=['y'], start_values=start)\n\
for t, y in zip(r['time'], r['y']):\n    print(repr(float(t)), repr(float(y)))\n";

/// "t y" lines as pairs.
fn series(text: &str) -> Vec<(f64, f64)> {
    text.lines()
        .map(|l| {
            let mut w = l
                .split_whitespace()
                .map(|x| x.parse::<f64>().expect("a number"));
            (w.next().expect("t"), w.next().expect("y"))
        })
        .collect()
}

/// The C host on the unpacked FMU `root` (model identifier `id`), `u` held, `steps` of
/// 0.3 s, extra start values `starts`, in an environment holding only `env`.
fn host(
    exe: &Path,
    root: &Path,
    id: &str,
    steps: u32,
    starts: &[&str],
    env: &[(String, String)],
) -> Output {
    Command::new(exe)
        .arg(root)
        .arg(id)
        .args(["1", &steps.to_string(), "0.3"])
        .args(starts)
        .env_clear()
        .envs(env.iter().map(|(k, v)| (k, v)))
        .stdin(Stdio::null())
        .output()
        .expect("the host runs")
}

/// A system `PATH` (its python3, if any, is not the venv's base interpreter: the embedded
/// interpreter must not take its standard library from there).
fn system_path() -> Vec<(String, String)> {
    vec![("PATH".into(), "/usr/bin:/bin".into())]
}

fn stdout_series(out: &Output) -> Vec<(f64, f64)> {
    series(&String::from_utf8_lossy(&out.stdout))
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

#[test]
fn faulty_validates_simulates_and_fails_as_told() {
    let s = Scratch::new("faulty");
    let fmu = fx::faulty_fmu(&s.0);
    assert_eq!(fmpy(VALIDATE, &[&fmu]).trim(), "[]");
    // The lag y' = -y + u from y = 0 with u = 1, integrated exactly: 1 - exp(-t).
    let sim = series(&fmpy(SIMULATE, &[&fmu]));
    assert_eq!(sim.len(), 101);
    for &(t, y) in &sim {
        assert!((y - (1.0 - (-t).exp())).abs() < 1e-12, "t {t}: y {y}");
    }

    let exe = fx::host_binary(&s.0);
    let root = fx::unpack(&fmu, &s.0.join("faulty"));
    let run = |starts: &[&str], steps| host(&exe, &root, "faulty", steps, starts, &system_path());
    let normal = run(&[], 100);
    assert!(normal.status.success(), "{}", stderr(&normal));
    let ys = stdout_series(&normal);
    assert_eq!(ys.len(), 100);
    for (k, &(t, y)) in ys.iter().enumerate() {
        assert!((t - sim[k + 1].0).abs() < 1e-9 && (y - sim[k + 1].1).abs() < 1e-12);
    }

    // Faults at t = 0.9: the steps from 0, 0.3 and 0.6 pass, the one from 0.9 fails.
    let at = "r:101=0.9";
    for (mode, status, message) in [
        (1, "fmi2Error", "tank ruptured"),
        (2, "fmi2Discard", "step discarded"),
        (3, "fmi2Fatal", "fatal fault"),
    ] {
        let out = run(&[&format!("i:100={mode}"), at], 10);
        let err = stderr(&out);
        assert_eq!(out.status.code(), Some(1), "mode {mode}: {err}");
        assert_eq!(stdout_series(&out).len(), 3, "mode {mode}");
        assert!(err.contains(message), "mode {mode}: {err}");
        assert!(
            err.contains(&format!("fmi2DoStep returned {status}")),
            "mode {mode}: {err}"
        );
    }
    let segv = run(&["i:100=4", at], 10);
    use std::os::unix::process::ExitStatusExt;
    assert_eq!(
        segv.status.signal(),
        Some(libc::SIGSEGV),
        "{}",
        stderr(&segv)
    );
    assert_eq!(stdout_series(&segv).len(), 3);
    // Mode 7: 3 normal steps, then 7 each sleeping 2 * 0.3 * 0.05 = 30 ms.
    let t0 = Instant::now();
    let slow = run(&["i:100=7", at, "r:102=0.05"], 10);
    assert!(slow.status.success(), "{}", stderr(&slow));
    assert!(
        t0.elapsed() >= Duration::from_millis(7 * 30),
        "{:?}",
        t0.elapsed()
    );
    assert_eq!(
        stdout_series(&slow),
        ys[..10].to_vec(),
        "a slow step is still right"
    );
    // Mode 5 hangs inside the step from 0.9 and stays there.
    let mut hang = Command::new(&exe)
        .arg(&root)
        .args(["faulty", "1", "10", "0.3", "i:100=5", at])
        .env_clear()
        .stdout(Stdio::piped())
        .spawn()
        .expect("the host runs");
    std::thread::sleep(Duration::from_millis(500));
    assert!(hang.try_wait().expect("wait").is_none(), "mode 5 returned");
    hang.kill().expect("kill the hung host");
    hang.wait().expect("reap");
    let mut text = String::new();
    hang.stdout
        .take()
        .unwrap()
        .read_to_string(&mut text)
        .unwrap();
    assert_eq!(series(&text).len(), 3, "{text}");
    // An unknown mode fails the initialization.
    let bad = run(&["i:100=9"], 1);
    assert!(stderr(&bad).contains("unknown mode 9"), "{}", stderr(&bad));

    // Mode 6 is compiled in: fmi2Instantiate logs why and returns NULL.
    let m6 = fx::faulty_fmu_with_mode(&s.0, 6);
    assert_eq!(m6.file_name().unwrap(), "faulty_mode6.fmu");
    assert_eq!(fmpy(VALIDATE, &[&m6]).trim(), "[]");
    let root6 = fx::unpack(&m6, &s.0.join("faulty6"));
    let out = host(&exe, &root6, "faulty", 1, &[], &system_path());
    let err = stderr(&out);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.contains("mode 6") && err.contains("fmi2Instantiate returned NULL"),
        "{err}"
    );
}

#[test]
fn the_pythonfmu_tank_runs_under_fmpy_and_in_a_c_host_alike() {
    let s = Scratch::new("tank");
    let fmu = fx::tank_fmu(&s.0);
    assert_eq!(fx::model_identifier(&fmu), "Tank");
    let me = fx::model_exchange_only(&fmu, &s.0);
    assert_eq!(fmpy(VALIDATE, &[&fmu, &me]).trim(), "[]\n[]");

    let exe = fx::host_binary(&s.0);
    let root = fx::unpack(&fmu, &s.0.join("tank"));
    // Defaults K = 2, tau = 5 s, theta = 0.9 s, y0 = 0, and a non-default run.
    for starts in [vec![], vec!["K=0.5", "tau=2", "theta=1.5", "y0=3"]] {
        let args: Vec<PathBuf> = std::iter::once(fmu.clone())
            .chain(starts.iter().map(PathBuf::from))
            .collect();
        let refs: Vec<&Path> = args.iter().map(PathBuf::as_path).collect();
        let sim = series(&fmpy(SIMULATE, &refs));
        assert_eq!(sim.len(), 101);
        let p = |n: &str, d: f64| {
            starts
                .iter()
                .find_map(|a| a.strip_prefix(&format!("{n}=")))
                .map_or(d, |v| v.parse().unwrap())
        };
        let (k, tau, theta, y0) = (p("K", 2.0), p("tau", 5.0), p("theta", 0.9), p("y0", 0.0));
        // Exact per step with u held: the continuous response at the sample instants,
        // from rest at y0 (input y0/K before t = 0) to the step to u = 1 at t = theta.
        for &(t, y) in &sim {
            let want = if t < theta - 1e-9 {
                y0
            } else {
                k + (y0 - k) * (-(t - theta) / tau).exp()
            };
            assert!(
                (y - want).abs() < 1e-9,
                "{starts:?} t {t}: y {y}, want {want}"
            );
        }

        // The C host, started from a clean environment (a system PATH) plus python_env().
        let mut env = system_path();
        env.extend(python_env());
        // fmi2SetReal of the host takes value references: K 2, tau 3, theta 4, y0 5.
        let vrs: Vec<String> = starts
            .iter()
            .map(|a| {
                let (n, v) = a.split_once('=').unwrap();
                let vr = ["K", "tau", "theta", "y0"]
                    .iter()
                    .position(|x| *x == n)
                    .unwrap()
                    + 2;
                format!("r:{vr}={v}")
            })
            .collect();
        let vrs: Vec<&str> = vrs.iter().map(String::as_str).collect();
        let out = host(&exe, &root, "Tank", 100, &vrs, &env);
        assert!(out.status.success(), "env {env:?}: {}", stderr(&out));
        let ys = stdout_series(&out);
        assert_eq!(ys.len(), 100, "{}", stderr(&out));
        for (i, &(t, y)) in ys.iter().enumerate() {
            let (ts, yf) = sim[i + 1];
            assert!(
                (t - ts).abs() < 1e-9 && (y - yf).abs() < 1e-12,
                "{starts:?} step {i}: host ({t}, {y}), fmpy ({ts}, {yf})"
            );
        }
    }

    // Why LD_PRELOAD: without libpython preloaded the FMU's library does not even load.
    let env: Vec<(String, String)> = python_env()
        .into_iter()
        .filter(|(k, _)| k != "LD_PRELOAD")
        .chain(system_path())
        .collect();
    let out = host(&exe, &root, "Tank", 1, &[], &env);
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("undefined symbol"),
        "{}",
        stderr(&out)
    );
}

#[test]
fn every_broken_archive_has_its_defect() {
    let s = Scratch::new("broken");
    let good = fx::faulty_fmu(&s.0);
    let t0 = Instant::now();
    let paths: Vec<(&str, PathBuf)> = fx::BROKEN
        .iter()
        .map(|(name, build)| {
            let p = build(&good, &s.0);
            assert_eq!(p, s.0.join(format!("{name}.fmu")));
            (*name, p)
        })
        .collect();
    eprintln!(
        "built {} broken archives in {:?}",
        paths.len(),
        t0.elapsed()
    );
    let path = |n: &str| &paths.iter().find(|(m, _)| *m == n).unwrap().1;
    let open = |n: &str| {
        zip::ZipArchive::new(std::fs::File::open(path(n)).unwrap())
            .unwrap_or_else(|e| panic!("{n}: {e}"))
    };
    let names = |n: &str| -> Vec<String> { open(n).file_names().map(str::to_string).collect() };

    assert!(zip::ZipArchive::new(std::fs::File::open(path("not_a_zip")).unwrap()).is_err());
    assert!(!names("without_model_description").contains(&"modelDescription.xml".into()));
    assert!(names("without_model_description").contains(&"binaries/linux64/faulty.so".into()));
    let mut bin = names("no_binary_for_platform");
    bin.sort();
    assert_eq!(bin, ["binaries/win64/faulty.dll", "modelDescription.xml"]);
    let xml = fx::model_description(path("model_exchange_only"));
    assert!(
        xml.contains("<ModelExchange modelIdentifier=\"faulty\"") && !xml.contains("<CoSimulation")
    );

    // fmpy: the description-level defects are found, model exchange alone is valid.
    let report = fmpy(
        VALIDATE,
        &[
            path("without_model_description"),
            path("malformed_model_description"),
            path("model_exchange_only"),
        ],
    );
    let lines: Vec<&str> = report.lines().collect();
    assert_eq!(lines.len(), 3, "{report}");
    assert_ne!(lines[0], "[]", "{report}");
    assert_ne!(lines[1], "[]", "{report}");
    assert_eq!(lines[2], "[]", "{report}");

    // The library of missing_symbol lacks fmi2DoStep, and nothing else.
    let exe = fx::host_binary(&s.0);
    let root = fx::unpack(path("missing_symbol"), &s.0.join("missing_symbol"));
    let out = host(&exe, &root, "faulty", 1, &[], &system_path());
    assert!(
        stderr(&out).contains("symbol fmi2DoStep is missing"),
        "{}",
        stderr(&out)
    );

    let mut z = open("zip_slip");
    let e = z.by_name("../evil.txt").expect("the ../ entry");
    assert!(e.enclosed_name().is_none());
    drop(e);
    let mut z = open("absolute_path_entry");
    let e = z.by_name("/tmp/evil.txt").expect("the absolute entry");
    assert!(e.enclosed_name().is_none());
    drop(e);
    let mut z = open("symlink_entry");
    let mut e = z.by_name("resources/evil").expect("the symlink entry");
    assert!(e.is_symlink(), "mode {:o}", e.unix_mode().unwrap_or(0));
    let mut target = String::new();
    e.read_to_string(&mut target).unwrap();
    assert_eq!(target, "/etc");
    drop(e);
    assert_eq!(open("too_many_entries").len(), TOO_MANY_ENTRIES + 2);
    let size = std::fs::metadata(path("zip_bomb")).unwrap().len();
    let mut z = open("zip_bomb");
    let e = z.by_name("resources/bomb.bin").expect("the bomb");
    assert_eq!(e.size(), ZIP_BOMB_BYTES);
    assert!(ZIP_BOMB_BYTES > 1 << 30 && size < 8 << 20, "{size} bytes");
}
