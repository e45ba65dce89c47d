//! FMU plants end to end, with real FMUs only: the CSTR packed from this repository's own
//! library (FMI 2.0 and 3.0), an FMU built by `pythonfmu` from `examples/fmu/tank.py`, and
//! `tests/fmu/faulty.c` compiled here, plus the broken archives of
//! `hil_tests::fmu_fixtures`.
//!
//! Isolation: each test has its own stack name and scratch directory ([`StackDir`]). No
//! test's name may be a prefix of another's: a stack's cleanup removes the `/dev/shm` files
//! that start with its iceoryx2 prefix `hil_<stack>_`, which also match a stack named
//! `<stack>_more` (seen: `cstr_fmu` removed a running `cstr_fmu_rk4`'s event service).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

use hil_tests::fmu_fixtures as fx;
use hil_tests::{StackDir, bin, workspace};

fn hil(args: &[&str]) -> Output {
    hil_env(args, &[])
}

fn hil_env(args: &[&str], env: &[(String, String)]) -> Output {
    Command::new(bin("hil"))
        .args(args)
        .envs(env.iter().map(|(k, v)| (k.as_str(), v.as_str())))
        .output()
        .expect("hil runs")
}

fn text(o: &Output) -> String {
    format!(
        "exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    )
}

fn ok(o: &Output, what: &str) {
    assert!(o.status.success(), "{what}: {}", text(o));
}

/// The CSTR FMU of `fmi` (2 or 3) packed into `dir`.
fn cstr_fmu(dir: &Path, fmi: u8) -> PathBuf {
    let out = dir.join(format!("cstr{fmi}.fmu"));
    let o = hil(&[
        "fmu",
        "pack-cstr",
        "--fmi",
        &fmi.to_string(),
        "--out",
        out.to_str().unwrap(),
    ]);
    ok(&o, "hil fmu pack-cstr");
    out
}

/// `scenarios/fig4.toml` cut to `samples` ticks with `plant` as its `[plant]` tables.
fn scenario(case: &StackDir, name: &str, samples: u64, plant: &str) -> PathBuf {
    let base = std::fs::read_to_string(workspace().join("scenarios/fig4.toml")).unwrap();
    let body: String = base
        .lines()
        .filter(|l| !l.starts_with("samples"))
        .map(|l| format!("{l}\n"))
        .collect();
    let p = case.dir.join(name);
    std::fs::write(&p, format!("samples = {samples}\n{body}{plant}")).unwrap();
    p
}

/// `[plant]` tables of an FMU plant on `fmu` with u → `u`, y ← `y`, and `extra` lines in
/// `[plant.fmu]`.
fn fmu_plant(fmu: &Path, extra: &str) -> String {
    format!(
        "[plant]\nkind = \"fmu\"\n[plant.fmu]\nfile = {:?}\ninput = \"u\"\noutput = \"y\"\n{extra}",
        fmu.display().to_string()
    )
}

/// The CSTR FMU's plant, recording x1.
fn cstr_fmu_plant(fmu: &Path, extra: &str) -> String {
    fmu_plant(fmu, &format!("record = [\"x1\"]\n{extra}"))
}

/// `hil run` of `sc` at `--time-scale scale` on the case's stack into `run`.
fn scaled(case: &StackDir, sc: &Path, run: &Path, scale: &str) -> Output {
    hil(&[
        "run",
        sc.to_str().unwrap(),
        "--time-scale",
        scale,
        "--stack",
        case.stack(),
        "--out",
        run.to_str().unwrap(),
    ])
}

fn simulate(sc: &Path, out: &Path) -> Output {
    hil(&[
        "simulate",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

fn lockstep(case: &StackDir, sc: &Path, out: &Path, env: &[(String, String)]) -> Output {
    hil_env(
        &[
            "run",
            sc.to_str().unwrap(),
            "--lockstep",
            "--stack",
            case.stack(),
            "--out",
            out.to_str().unwrap(),
        ],
        env,
    )
}

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&read(p)).unwrap()
}

#[test]
fn the_cstr_fmu_of_either_fmi_version_equals_the_built_in_emulator_in_lockstep() {
    let case = StackDir::new("f", "cstr_both");
    let builtin = scenario(&case, "builtin.toml", 600, "");
    let b = case.dir.join("builtin");
    ok(&simulate(&builtin, &b), "simulate the built-in CSTR");
    for fmi in [2, 3] {
        let fmu = cstr_fmu(&case.dir, fmi);
        let sc = scenario(
            &case,
            &format!("fmu{fmi}.toml"),
            600,
            &cstr_fmu_plant(&fmu, ""),
        );
        let sim = case.dir.join(format!("sim{fmi}"));
        ok(&simulate(&sc, &sim), "simulate the FMU");
        let run = case.dir.join(format!("run{fmi}"));
        ok(&lockstep(&case, &sc, &run, &[]), "lockstep run of the FMU");
        let reference = read(&b.join("trajectory.csv"));
        assert_eq!(
            read(&sim.join("trajectory.csv")),
            reference,
            "FMI {fmi}: hil simulate on the FMU differs from the built-in CSTR"
        );
        assert_eq!(
            read(&run.join("trajectory.csv")),
            reference,
            "FMI {fmi}: the lockstep run on the FMU differs from the built-in CSTR"
        );
        // What ran is in the report, with the plant step's cost.
        let r = json(&run.join("report.json"));
        assert_eq!(r["plant"]["kind"], "fmu");
        assert_eq!(r["plant"]["fmi_version"], format!("{fmi}.0"));
        assert_eq!(r["plant"]["model_identifier"], "hil_cstr");
        assert_eq!(r["plant"]["sha256"].as_str().unwrap().len(), 64);
        assert_eq!(r["plant"]["plant_step_us"]["count"], 599);
        let md = read(&run.join("report.md"));
        assert!(
            md.contains("## Plant: FMU") && md.contains("Plant step"),
            "{md}"
        );
        // The recorded output x1 is the emulator's state, tick by tick.
        let csv = read(&run.join("fmu_outputs.csv"));
        assert_eq!(csv.lines().next(), Some("k,t,x1"));
        assert_eq!(csv.lines().count(), 601, "a header and one row per tick");
    }
}

#[test]
fn rk4_sub_steps_inside_the_fmu_equal_the_cstr_rk4_emulator() {
    let case = StackDir::new("f", "cstr_fmu_rk4");
    let builtin = scenario(
        &case,
        "builtin.toml",
        300,
        "[plant]\nkind = \"cstr-rk4\"\nsubsteps = 10\n",
    );
    let b = case.dir.join("builtin");
    ok(&simulate(&builtin, &b), "simulate cstr-rk4");
    let fmu = cstr_fmu(&case.dir, 2);
    let sc = scenario(
        &case,
        "fmu.toml",
        300,
        &cstr_fmu_plant(&fmu, "parameters = { substeps = 10 }\n"),
    );
    let run = case.dir.join("run");
    ok(
        &lockstep(&case, &sc, &run, &[]),
        "lockstep run of the RK4 FMU",
    );
    assert_eq!(
        read(&run.join("trajectory.csv")),
        read(&b.join("trajectory.csv"))
    );
}

#[test]
fn a_scaled_run_on_an_fmu_completes_with_its_plant_step_histogram() {
    let case = StackDir::new("f", "scaled");
    let fmu = cstr_fmu(&case.dir, 3);
    let sc = scenario(&case, "fmu.toml", 400, &cstr_fmu_plant(&fmu, ""));
    let run = case.dir.join("run");
    let o = scaled(&case, &sc, &run, "100");
    ok(&o, "scaled run");
    let r = json(&run.join("report.json"));
    assert_eq!(r["plant"]["plant_step_us"]["count"], 399);
    // The period the steps are compared with is the scaled one: 3 ms.
    assert_eq!(r["plant"]["period_us"], 3000.0);
}

#[test]
fn inspect_and_check_describe_an_fmu_before_it_runs() {
    let case = StackDir::new("f", "inspect");
    let fmu = cstr_fmu(&case.dir, 3);
    let o = hil(&["fmu", "inspect", fmu.to_str().unwrap(), "--json"]);
    ok(&o, "inspect --json");
    let j: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(j["fmi_version"], "3.0");
    assert_eq!(j["model_name"], "hil_cstr");
    assert_eq!(j["co_simulation"]["model_identifier"], "hil_cstr");
    assert_eq!(j["runs_here"], true);
    assert_eq!(j["platforms"], serde_json::json!(["x86_64-linux"]));
    let u = j["variables"]
        .as_array()
        .unwrap()
        .iter()
        .find(|v| v["name"] == "u")
        .unwrap();
    assert_eq!(u["causality"], "input");
    assert_eq!(u["type"], "Real");
    assert_eq!(u["declared_as"], "Float64");
    assert!(j["default_experiment"]["step_size"].is_number());
    let o = hil(&[
        "fmu",
        "check",
        fmu.to_str().unwrap(),
        "--periods",
        "50",
        "--time-scale",
        "100",
    ]);
    ok(&o, "check");
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("fits at ×100: plant step p99"), "{out}");
    assert!(out.contains("y with u = 0 held: 0, 0.1727"), "{out}");
}

/// A broken archive made from a good FMU into a directory.
type Fixture = fn(&Path, &Path) -> PathBuf;

/// Each broken archive, and what its refusal must say.
#[test]
fn bad_fmus_are_refused_with_the_reason_and_exit_2_before_anything_starts() {
    let case = StackDir::new("f", "bad");
    let good = fx::faulty_fmu(&case.dir);
    let expect: &[(&str, Fixture, &str)] = &[
        ("not_a_zip", fx::not_a_zip, "not a zip archive"),
        (
            "without_md",
            fx::without_model_description,
            "no modelDescription.xml",
        ),
        (
            "malformed",
            fx::malformed_model_description,
            "not well-formed XML",
        ),
        ("me_only", fx::model_exchange_only, "model-exchange FMU"),
        (
            "no_binary",
            fx::no_binary_for_platform,
            "binaries for win64",
        ),
        (
            "missing_symbol",
            fx::missing_symbol,
            "does not export fmi2DoStep",
        ),
        ("zip_slip", fx::zip_slip, "has a `..` component"),
        ("absolute", fx::absolute_path_entry, "is an absolute path"),
        ("symlink", fx::symlink_entry, "is a symbolic link"),
        ("many", fx::too_many_entries, "MAX_FMU_ENTRIES"),
        ("bomb", fx::zip_bomb, "MAX_FMU_UNPACKED_BYTES"),
    ];
    for (name, make, says) in expect {
        let d = case.dir.join(name);
        std::fs::create_dir_all(&d).unwrap();
        let bad = make(&good, &d);
        let sc = scenario(&case, &format!("{name}.toml"), 20, &fmu_plant(&bad, ""));
        let o = simulate(&sc, &case.dir.join(format!("{name}-sim")));
        assert_eq!(o.status.code(), Some(2), "{name}: {}", text(&o));
        assert!(
            String::from_utf8_lossy(&o.stderr).contains(says),
            "{name}: {}",
            text(&o)
        );
        if *name == "zip_slip" {
            assert!(
                !case.dir.join("evil.txt").exists()
                    && !d.parent().unwrap().join("evil.txt").exists()
            );
        }
    }
    // hil run refuses before it starts a process (the archive is checked in preflight,
    // except a missing symbol, which only loading finds: the plant then exits 2).
    let bad = fx::zip_slip(&good, &case.dir);
    let sc = scenario(&case, "run.toml", 20, &fmu_plant(&bad, ""));
    let o = lockstep(&case, &sc, &case.dir.join("run"), &[]);
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        !String::from_utf8_lossy(&o.stdout).contains("ready"),
        "{}",
        text(&o)
    );
    // An FMU that returns NULL from fmi2Instantiate: named, with its last message.
    let null = fx::faulty_fmu_with_mode(&case.dir, 6);
    let sc = scenario(&case, "null.toml", 20, &fmu_plant(&null, ""));
    let o = simulate(&sc, &case.dir.join("null-sim"));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("fmi2Instantiate returned NULL"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_mapping_that_does_not_fit_the_fmu_names_the_field_and_the_close_matches() {
    let case = StackDir::new("f", "mapping");
    let fmu = cstr_fmu(&case.dir, 2);
    let cases = [
        (
            "input = \"uu\"\noutput = \"y\"\n",
            "`plant.fmu.input` = \"uu\"",
            "did you mean `u`",
        ),
        (
            "input = \"u\"\noutput = \"u\"\n",
            "`plant.fmu.output` = \"u\"",
            "causality `input`, not `output`",
        ),
        (
            "input = \"x1\"\noutput = \"y\"\n",
            "`plant.fmu.input` = \"x1\"",
            "causality `output`, not `input`",
        ),
        (
            "input = \"u\"\noutput = \"y\"\nparameters = { substep = 2 }\n",
            "plant.fmu.parameters.substep",
            "did you mean `substeps`",
        ),
        (
            "input = \"u\"\noutput = \"y\"\nparameters = { y = 2.0 }\n",
            "plant.fmu.parameters.y",
            "is not a parameter",
        ),
        (
            "input = \"u\"\noutput = \"y\"\nparameters = { substeps = 2.5 }\n",
            "plant.fmu.parameters.substeps",
            "an Integer variable",
        ),
        (
            "input = \"u\"\noutput = \"y\"\nrecord = [\"x2\"]\n",
            "plant.fmu.record[0]",
            "no variable of that name",
        ),
    ];
    for (i, (table, field, says)) in cases.iter().enumerate() {
        let sc = scenario(
            &case,
            &format!("m{i}.toml"),
            20,
            &format!(
                "[plant]\nkind = \"fmu\"\n[plant.fmu]\nfile = {:?}\n{table}",
                fmu.display().to_string()
            ),
        );
        let o = simulate(&sc, &case.dir.join(format!("m{i}")));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{table}: {}", text(&o));
        assert!(
            err.contains(field) && err.contains(says),
            "{table}: {}",
            text(&o)
        );
    }
}

#[test]
fn a_do_step_error_ends_the_run_as_a_divergence_naming_the_tick_and_the_fmus_message() {
    let case = StackDir::new("f", "step_error");
    let fmu = fx::faulty_fmu(&case.dir);
    for (mode, status) in [(1, "Error"), (2, "Discard"), (3, "Fatal")] {
        let sc = scenario(
            &case,
            &format!("e{mode}.toml"),
            60,
            &fmu_plant(
                &fmu,
                &format!("parameters = {{ mode = {mode}, fault_time = 3.0 }}\n"),
            ),
        );
        let run = case.dir.join(format!("run{mode}"));
        let o = lockstep(&case, &sc, &run, &[]);
        assert_eq!(o.status.code(), Some(1), "mode {mode}: {}", text(&o));
        let r = json(&run.join("report.json"));
        let f = &r["plant"]["failure"];
        // The step from t = 3.0 s is the one of tick 11 (t_10 = 3.0 → t_11).
        assert_eq!(f["k"], 11, "mode {mode}: {r}");
        assert_eq!(f["function"], "fmi2DoStep");
        assert_eq!(f["status"], status);
        let said = ["tank ruptured", "step discarded", "fatal fault"][mode - 1];
        assert!(f["last_log"].as_str().unwrap().contains(said), "{f}");
        let md = read(&run.join("report.md"));
        assert!(
            md.contains("The FMU failed at tick 11") && md.contains(said),
            "{md}"
        );
        let log = read(&run.join("plant.log"));
        assert!(
            log.contains(&format!("fmu [logStatus{status}]")) && log.contains(said),
            "{log}"
        );
        // As a divergence: the recording ends with the tick before.
        assert_eq!(read(&run.join("trajectory.csv")).lines().count(), 1 + 11);
    }
}

#[test]
fn a_pythonfmu_tank_closes_the_loop_and_lockstep_equals_simulate() {
    let case = StackDir::new("f", "tank");
    let fmu = fx::tank_fmu(&case.dir);
    let env = hil_tests::python::python_env();
    let libpython = env
        .iter()
        .find(|(k, _)| k == "LD_PRELOAD")
        .map(|(_, v)| v.clone())
        .expect("python_env names libpython");
    // The tank without LD_PRELOAD: libpython named in plant.fmu.preload instead.
    let env: Vec<(String, String)> = env.into_iter().filter(|(k, _)| k != "LD_PRELOAD").collect();
    // A first-order tank, K = 2 K/kW, tau = 5 s, dead time 0.9 s: its discrete model at
    // Ts = 0.3 s for the design (a = e^(-0.3/5)), UHPC tracking 5 K then 8 K.
    let a = (-0.3f64 / 5.0).exp();
    let b = 2.0 * (1.0 - a);
    let text = format!(
        "name = \"tank\"\nsamples = 400\n[model]\na = [1.0, {}]\nb = [{b}]\nd = 4\n\
         [controller]\nlaw = \"uhpc\"\nny = 20\nlambda = 1.0\n\
         [reference]\nsteps = [{{ t = 0.0, value = 5.0 }}, {{ t = 60.0, value = 8.0 }}]\n\
         [plant]\nkind = \"fmu\"\nu_range = [0.0, 20.0]\n[plant.fmu]\nfile = {:?}\ninput = \"u\"\noutput = \"y\"\npreload = [{libpython:?}]\n",
        -a,
        fmu.display().to_string()
    );
    let sc = case.dir.join("tank.toml");
    std::fs::write(&sc, text).unwrap();
    let sim = case.dir.join("sim");
    let o = hil_env(
        &[
            "simulate",
            sc.to_str().unwrap(),
            "--out",
            sim.to_str().unwrap(),
        ],
        &env,
    );
    ok(&o, "simulate the tank");
    let run = case.dir.join("run");
    ok(
        &lockstep(&case, &sc, &run, &env),
        "lockstep run of the tank",
    );
    let rows = read(&run.join("trajectory.csv"));
    assert_eq!(
        rows,
        read(&sim.join("trajectory.csv")),
        "lockstep equals simulate"
    );
    // It tracks: the last 10 s within 1 % of 8 K.
    let ys: Vec<f64> = rows
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(2).unwrap().parse().unwrap())
        .collect();
    for y in &ys[ys.len() - 33..] {
        assert!((y - 8.0).abs() < 0.08, "y = {y} at the end: {ys:?}");
    }
    let r = json(&run.join("report.json"));
    assert_eq!(
        r["plant"]["generation_tool"]
            .as_str()
            .map(|t| t.starts_with("PythonFMU")),
        Some(true),
        "{}",
        r["plant"]
    );
}

#[test]
fn an_fmu_that_crashes_the_plant_is_reported_with_the_signal_and_the_run_ends_with_its_report() {
    let case = StackDir::new("f", "crash");
    let fmu = fx::faulty_fmu(&case.dir);
    // At ×10 the crash comes 0.9 s of wall clock after the start: hil run has seen the
    // plant ready by then (a lockstep run would crash in its first milliseconds).
    let sc = scenario(
        &case,
        "crash.toml",
        60,
        &fmu_plant(&fmu, "parameters = { mode = 4, fault_time = 9.0 }\n"),
    );
    let run = case.dir.join("run");
    let o = scaled(&case, &sc, &run, "10");
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("plant ended") && err.contains("signal 11"),
        "{}",
        text(&o)
    );
    // faulty.c logs "segfault now" right before its invalid access in DoStep.
    assert!(
        err.contains("its last line: hil-plant: fmu [logStatusError] Error: segfault now"),
        "{}",
        text(&o)
    );
    // The run still has its report, up to the last tick the plant published: tick 30
    // (t = 9.0 s), whose successor's DoStep crashed.
    assert!(json(&run.join("report.json")).is_object());
    let rows = read(&run.join("trajectory.csv"));
    assert!(rows.lines().last().unwrap().starts_with("9,"), "{rows}");
    // The crashed plant's unpack directory (hil-fmu-<pid>-*) is removed when hil run
    // ends (by this run, or by a parallel test's run that ended first).
    let out = String::from_utf8_lossy(&o.stdout);
    let pid = out
        .lines()
        .find_map(|l| l.trim().strip_prefix("hil run:   plant (pid "))
        .and_then(|r| r.split(')').next())
        .expect("hil run names the plant's pid");
    let left: Vec<_> = std::fs::read_dir(std::env::temp_dir())
        .unwrap()
        .flatten()
        .filter(|e| {
            e.file_name()
                .to_string_lossy()
                .starts_with(&format!("hil-fmu-{pid}-"))
        })
        .collect();
    assert!(left.is_empty(), "{left:?} left behind\n{}", text(&o));
}

#[test]
fn an_fmu_that_hangs_in_do_step_is_ended_after_its_timeout_and_the_run_reports() {
    let case = StackDir::new("f", "hang");
    let fmu = fx::faulty_fmu(&case.dir);
    let sc = scenario(
        &case,
        "hang.toml",
        60,
        &fmu_plant(
            &fmu,
            "step_timeout_s = 1.0\nparameters = { mode = 5, fault_time = 3.0 }\n",
        ),
    );
    let run = case.dir.join("run");
    let o = lockstep(&case, &sc, &run, &[]);
    assert_eq!(o.status.code(), Some(1), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("plant ended with signal 6"), "{}", text(&o));
    assert!(
        err.contains(
            "the DoStep calls of tick 11 have not returned within 1.0 s (plant.fmu.step_timeout_s)"
        ),
        "{}",
        text(&o)
    );
    assert!(json(&run.join("report.json")).is_object());
    assert_eq!(read(&run.join("trajectory.csv")).lines().count(), 1 + 11);
    // hil simulate is guarded alike.
    let o = Command::new(bin("hil"))
        .args(["simulate", sc.to_str().unwrap(), "--out"])
        .arg(case.dir.join("sim"))
        .output()
        .unwrap();
    assert!(!o.status.success(), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("have not returned within 1.0 s"),
        "{}",
        text(&o)
    );
}

#[test]
fn a_do_step_slower_than_the_period_is_the_plants_lateness_with_its_cause() {
    let case = StackDir::new("f", "slow");
    let fmu = fx::faulty_fmu(&case.dir);
    // From t = 3 s every DoStep sleeps 2 h × 0.1 = 60 ms of wall clock, twice the 30 ms
    // period of ×10: the plant falls behind by its own work.
    let sc = scenario(
        &case,
        "slow.toml",
        60,
        &fmu_plant(
            &fmu,
            "parameters = { mode = 7, fault_time = 3.0, slow_factor = 0.1 }\n",
        ),
    );
    let run = case.dir.join("run");
    let o = scaled(&case, &sc, &run, "10");
    ok(&o, "a run on a slow FMU");
    let f = json(&run.join("fmu.json"));
    // Ticks 11..=59 step slowly: 49 of them, each at least 60 ms against 30 ms.
    assert_eq!(f["steps_slower_than_period"], 49, "{f}");
    let r = json(&run.join("report.json"));
    assert!(
        r["deadline_misses_by_cause"]["plant_late"]
            .as_u64()
            .unwrap()
            > 0,
        "{}",
        r["deadline_misses_by_cause"]
    );
    let log = read(&run.join("plant.log"));
    assert!(
        log.contains("the plant's model took") && log.contains("not a host stall"),
        "{log}"
    );
}
