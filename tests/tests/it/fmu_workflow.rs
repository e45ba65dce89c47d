//! The README's workflow on a plant of one's own ("Bring your own plant"), end to end on a
//! second FMU: the pythonfmu tank of `examples/fmu/tank.py` (a first-order process with
//! dead time, K = 2 K/kW, tau = 5 s, theta = 0.9 s). `hil identify --live` fits a model
//! from two live runs on it, `hil design` makes a law of that model, `hil run` runs the law
//! on the tank, and `hil soak` runs it again with its accounting. (The README runs the same
//! steps on the CSTR packed as an FMU, `tests/tests/it/readme.rs`.)
//!
//! What is asserted holds on a loaded 2-core host: the fit (R², the gain and time constant
//! it finds), the tracking once settled, and that the soak accounts for every sample; no
//! latency. The scenarios name the FMU relative to themselves and are passed as relative
//! paths from their directory, as a user would: the scenario copies that `hil identify`
//! and `hil soak` write into their output directories must still find it (they did not:
//! both named it relative to a directory the copy is not in). The second test makes the
//! same point for a launch file given to `hil identify` with a relative `--out`, on the
//! CSTR FMU in lockstep, where the fit must be the offline one exactly.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

use hil_tests::fmu_fixtures as fx;
use hil_tests::{StackDir, bin};

/// The tank: dead time 0.9 s = 3 periods, plus the period u(k) is held: d = 4.
const DELAY: usize = 4;
/// Its static gain, K/kW, and time constant, s (tank.py's defaults).
const GAIN: f64 = 2.0;
const TAU: f64 = 5.0;

/// `hil ARGS` from `dir` with `env`.
fn hil(dir: &Path, args: &[&str], env: &[(String, String)]) -> Output {
    Command::new(bin("hil"))
        .args(args)
        .current_dir(dir)
        .envs(env.iter().map(|(k, v)| (k.as_str(), v.as_str())))
        .output()
        .expect("hil runs")
}

fn ok(o: &Output, what: &str) {
    assert!(
        o.status.success(),
        "{what}: exit {:?}\nstdout:\n{}\nstderr:\n{}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

fn json(p: &Path) -> Value {
    let text = std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).unwrap()
}

/// The `[plant]` tables of the tank: the FMU next to the scenario, its libpython preloaded
/// (instead of `LD_PRELOAD`, as tests/tests/it/fmu.rs does), u in [0, 20] kW.
fn tank_plant(libpython: &str) -> String {
    format!(
        "[plant]\nkind = \"fmu\"\nu_range = [0.0, 20.0]\n\
         [plant.fmu]\nfile = \"Tank.fmu\"\ninput = \"u\"\noutput = \"y\"\npreload = [{libpython:?}]\n"
    )
}

#[test]
fn a_pythonfmu_tank_is_identified_live_then_a_law_designed_from_it_tracks_and_soaks() {
    let case = StackDir::new("w", "tank");
    let dir = &case.dir;
    fx::tank_fmu(dir);
    let env = hil_tests::python::python_env();
    let libpython = env
        .iter()
        .find(|(k, _)| k == "LD_PRELOAD")
        .map(|(_, v)| v.clone())
        .expect("python_env names libpython");
    let env: Vec<(String, String)> = env.into_iter().filter(|(k, _)| k != "LD_PRELOAD").collect();
    let stack = case.stack();

    // 1. Identification, live: open loop (no model of the tank is needed to excite it),
    // u = 2.5 ± 1 kW as a PRBS held 4 periods, output noise σ² = 0.001, 600 ticks per run
    // at ×100. The law of [controller] is not used open loop (a scenario needs one).
    std::fs::write(
        dir.join("identify.toml"),
        format!(
            "name = \"tank-identify\"\nsamples = 600\nseed = 2\n\
             [controller]\nlaw = \"uhpc\"\nny = 20\nlambda = 1.0\n\
             [excitation]\namplitude = 1.0\nhold = 4\nseed = 3\nopen_loop = true\noffset = 2.5\n\
             {}\n[[events]]\nkind = \"noise\"\nt = 0.0\nvariance = 0.001\n",
            tank_plant(&libpython)
        ),
    )
    .unwrap();
    let d = DELAY.to_string();
    let o = hil(
        dir,
        &[
            "identify",
            "identify.toml",
            "--live",
            "--time-scale",
            "100",
            "--na",
            "1",
            "--nb",
            "0",
            "--nc",
            "1",
            "--d",
            &d,
            "--stack",
            stack,
            "--out",
            "ident",
        ],
        &env,
    );
    ok(&o, "hil identify --live on the tank");
    let rep = json(&dir.join("ident/identify.json"));
    // The tank is linear: the one-step R² is 0.999 on a quiet host; a held command at each
    // deadline miss of a loaded one costs a little of it.
    let r2 = rep["r2_prediction"].as_f64().unwrap();
    assert!(r2 >= 0.95, "R² = {r2}: {rep}");
    for (run, name) in rep["runs"]
        .as_array()
        .unwrap()
        .iter()
        .zip(["estimation", "validation"])
    {
        assert_eq!(run["run"], name, "{rep}");
        assert_eq!(run["expected_samples"], 600, "{run}");
        assert_eq!(run["lost_samples"], 0, "{run}");
    }
    // It is the tank: A = 1 − a q⁻¹ with a = e^(−Ts/tau), and a gain B(1)/A(1) = K.
    let a1 = rep["a"][1].as_f64().unwrap();
    let b0 = rep["b"][0].as_f64().unwrap();
    let a_true = -(-0.3 / TAU).exp();
    assert!((a1 - a_true).abs() < 0.01, "a1 = {a1}, the tank's {a_true}");
    let gain = b0 / (1.0 + a1);
    assert!(
        (gain - GAIN).abs() < 0.1 * GAIN,
        "gain {gain}, the tank's {GAIN}"
    );
    assert_eq!(rep["d"], DELAY);

    // 2. A law designed from the identified model.
    let o = hil(
        dir,
        &[
            "design",
            "--json",
            "--law",
            "uhpc",
            "--ny",
            "20",
            "--lambda",
            "1",
            "--model",
            "ident/model.toml",
        ],
        &[],
    );
    ok(&o, "hil design from the identified model");
    let design: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(design["stable"], true, "{design}");

    // 3. That law on the tank: the identified model (the keys of a model, as the README's
    // workflow takes them) as the scenario's [model]; 5 K, then 8 K from 60 s.
    let model: String = std::fs::read_to_string(dir.join("ident/model.toml"))
        .unwrap()
        .lines()
        .filter(|l| {
            ["a =", "b =", "c =", "d ="]
                .iter()
                .any(|k| l.starts_with(k))
        })
        .map(|l| format!("{l}\n"))
        .collect();
    std::fs::write(
        dir.join("track.toml"),
        format!(
            "name = \"tank-track\"\nsamples = 400\n\
             [controller]\nlaw = \"uhpc\"\nny = 20\nlambda = 1.0\n\
             [reference]\nsteps = [{{ t = 0.0, value = 5.0 }}, {{ t = 60.0, value = 8.0 }}]\n\
             {}[model]\n{model}",
            tank_plant(&libpython)
        ),
    )
    .unwrap();
    let o = hil(
        dir,
        &[
            "run",
            "track.toml",
            "--time-scale",
            "100",
            "--stack",
            stack,
            "--out",
            "track",
        ],
        &env,
    );
    ok(&o, "hil run of the designed law on the tank");
    let r = json(&dir.join("track/report.json"));
    assert_eq!(r["plant"]["kind"], "fmu", "{r}");
    assert_eq!(r["samples"], 400, "{r}");
    let rows = hil_common::trajectory::read_csv(
        &std::fs::read_to_string(dir.join("track/trajectory.csv")).unwrap(),
    )
    .unwrap();
    // Settled: the last 20 s within 1 % of 8 K.
    for row in &rows[rows.len() - 67..] {
        assert_eq!(row.y_r, 8.0);
        assert!(
            (row.y - 8.0).abs() < 0.08,
            "y = {} at t = {} s, settled on 8",
            row.y,
            row.t
        );
    }

    // 4. A short soak of it: 5 s at ×100, every sample accounted for.
    let o = hil(
        dir,
        &[
            "soak",
            "track.toml",
            "--duration",
            "5s",
            "--time-scale",
            "100",
            "--stack",
            stack,
            "--out",
            "soak",
        ],
        &env,
    );
    ok(&o, "hil soak of the designed law on the tank");
    let s = json(&dir.join("soak/soak.json"));
    let expected = (5.0f64 * 100.0 / 0.3).ceil() as u64;
    assert_eq!(s["samples"], expected, "{s}");
    let timing = &s["timing"];
    assert_eq!(timing["expected_samples"], expected, "{s}");
    assert_eq!(timing["samples"], expected, "{s}");
    assert_eq!(timing["lost_samples"], 0, "{s}");
    assert!(timing["divergence"].is_null(), "{s}");
    let procs: Vec<&str> = s["processes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["process"].as_str().unwrap())
        .collect();
    assert!(procs.contains(&"hil-plant"), "{procs:?}");
    assert_eq!(json(&dir.join("soak/report.json"))["plant"]["kind"], "fmu");
}

#[test]
fn a_live_lockstep_identification_through_a_launch_file_on_the_cstr_fmu_equals_the_offline_one() {
    // The README's experiment on the CSTR packed as an FMU, through a launch file, every
    // path relative (the launch file's scenario, the scenario's FMU, --out): the launch
    // file and the scenario that `hil identify` writes into OUT for each run must still
    // name the right files. In lockstep no command is ever held, so the fit is the one of
    // the offline experiment on the built-in CSTR, bit for bit.
    let case = StackDir::new("w", "launch");
    let dir = &case.dir;
    let fmu = dir.join("fmu");
    std::fs::create_dir_all(&fmu).unwrap();
    let o = hil(dir, &["fmu", "pack-cstr", "--out", "fmu/cstr.fmu"], &[]);
    ok(&o, "hil fmu pack-cstr");
    let shipped = hil_tests::workspace().join("scenarios/fmu/identify.toml");
    std::fs::copy(&shipped, fmu.join("identify.toml")).unwrap();
    std::fs::write(
        dir.join("launch.toml"),
        format!(
            "stack = {:?}\nscenario = \"fmu/identify.toml\"\n",
            case.stack()
        ),
    )
    .unwrap();
    let orders = ["--na", "1", "--nb", "0", "--nc", "1", "--samples", "300"];
    let mut args = vec!["identify", "launch.toml", "--lockstep", "--out", "live"];
    args.extend(orders);
    ok(&hil(dir, &args, &[]), "hil identify through a launch file");
    // The same experiment offline, on the built-in CSTR: the scenario without its plant.
    let text = std::fs::read_to_string(&shipped).unwrap();
    let builtin: String = {
        let (head, rest) = text.split_once("[plant]").unwrap();
        let (_, events) = rest.split_once("[[events]]").unwrap();
        format!("{head}[[events]]{events}")
    };
    std::fs::write(dir.join("builtin.toml"), builtin).unwrap();
    let mut args = vec!["identify", "builtin.toml", "--out", "offline"];
    args.extend(orders);
    ok(
        &hil(dir, &args, &[]),
        "hil identify offline on the built-in CSTR",
    );
    let live = json(&dir.join("live/identify.json"));
    let offline = json(&dir.join("offline/identify.json"));
    for key in ["a", "b", "c", "r2_prediction"] {
        assert_eq!(live[key], offline[key], "{key}: {live} against {offline}");
    }
    assert_eq!(live["runs"].as_array().map(Vec::len), Some(2), "{live}");
}
