//! CARMA plants end to end (`[plant] kind = "carma"`, `hil_plant::carma`): the paper's
//! identified CSTR model written by hand, run by `hil simulate` and by a lockstep `hil run`
//! of Fig 4's controller (the same trajectory, byte for byte, tracking the reference); the
//! whole loop from `hil identify` to a plant on its `model.toml`; the shipped
//! `scenarios/carma/` files; bad model files refused with exit 2 naming the field.
//!
//! Isolation: each test has its own stack name and scratch directory ([`StackDir`]).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use hil_tests::{StackDir, bin, workspace};

fn hil(args: &[&str]) -> Output {
    Command::new(bin("hil"))
        .args(args)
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

fn read(p: &Path) -> String {
    std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

/// The paper's identified CSTR model (section 5; `ModelSpec::default()`), by hand, in the
/// form `hil identify` writes.
const PAPER_MODEL: &str = "# the paper's model, section 5\n\
    a = [1.0, -1.8419, 0.8422]\n\
    b = [0.0900, -0.0888]\n\
    c = [1.0, -0.0681, -0.0401]\n\
    d = 1\n\
    incremental = true\n";

/// `scenarios/fig4.toml` cut to `samples` ticks with a CARMA plant on `file` (relative
/// to the scenario, which is written into the case's directory as `name`).
fn carma_scenario(case: &StackDir, name: &str, samples: u64, file: &str, extra: &str) -> PathBuf {
    let base = read(&workspace().join("scenarios/fig4.toml"));
    let body: String = base
        .lines()
        .filter(|l| !l.starts_with("samples"))
        .map(|l| format!("{l}\n"))
        .collect();
    let p = case.dir.join(name);
    std::fs::write(
        &p,
        format!(
            "samples = {samples}\n{body}[plant]\nkind = \"carma\"\n[plant.carma]\nfile = {file:?}\n{extra}"
        ),
    )
    .unwrap();
    p
}

fn simulate(sc: &Path, out: &Path) -> Output {
    hil(&[
        "simulate",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ])
}

fn lockstep(case: &StackDir, sc: &Path, out: &Path) -> Output {
    hil(&[
        "run",
        sc.to_str().unwrap(),
        "--lockstep",
        "--stack",
        case.stack(),
        "--out",
        out.to_str().unwrap(),
    ])
}

/// (t, y_r, y) of a trajectory.csv.
fn rows(csv: &str) -> Vec<(f64, f64, f64)> {
    csv.lines()
        .skip(1)
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            (v[0], v[1], v[2])
        })
        .collect()
}

#[test]
fn the_paper_model_as_the_plant_lockstep_equals_simulate_and_tracks() {
    let case = StackDir::new("k", "paper_model");
    std::fs::create_dir_all(case.dir.join("ident")).unwrap();
    std::fs::write(case.dir.join("ident/model.toml"), PAPER_MODEL).unwrap();
    // Relative to the scenario: the run directory's copy of it must be rebased.
    let sc = carma_scenario(
        &case,
        "carma.toml",
        2000,
        "ident/model.toml",
        "noise_variance = 0.0\n",
    );
    let sim = case.dir.join("sim");
    ok(&simulate(&sc, &sim), "hil simulate on the CARMA plant");
    let run = case.dir.join("run");
    ok(
        &lockstep(&case, &sc, &run),
        "lockstep hil run on the CARMA plant",
    );
    let reference = read(&sim.join("trajectory.csv"));
    assert_eq!(
        read(&run.join("trajectory.csv")),
        reference,
        "the lockstep run differs from hil simulate"
    );
    let plant_log = read(&run.join("plant.log"));
    assert!(
        plant_log.contains("hil-plant: carma ")
            && plant_log.contains("(na = 2, nb = 1, nc = 2, d = 1), e(k) of variance 0"),
        "{plant_log}"
    );
    // The loop tracks: the controller was designed from this very model. The settled
    // stretches before each step and before the load (+20 % of 3 at 244 s), and after the
    // load was rejected (the model is nearly an integrator, A(1) = 0.0003: the overshoot of
    // each step takes about 75 s to settle within 0.01).
    let r = rows(&reference);
    assert_eq!(r.len(), 2000);
    assert_eq!(r[0].2, 0.0, "tick 0: the model at rest");
    for (from, to, y_r) in [
        (110.0, 150.0, 1.0),
        (225.0, 244.0, 3.0),
        (330.0, 400.0, 3.0),
        (500.0, 600.0, 5.0),
    ] {
        for &(t, yr, y) in r.iter().filter(|(t, ..)| (from..to).contains(t)) {
            assert_eq!(yr, y_r, "t = {t}");
            assert!((y - y_r).abs() < 0.01, "t = {t}: y = {y}, y_r = {y_r}");
        }
    }
    // The load shows, then is rejected.
    let peak = r
        .iter()
        .filter(|(t, ..)| (244.0..260.0).contains(t))
        .map(|&(_, yr, y)| (y - yr).abs())
        .fold(0.0, f64::max);
    assert!(
        peak > 0.1,
        "the load of 0.6 at 244 s moved y by {peak} only"
    );
}

#[test]
fn identify_then_rehearse_the_loop_against_the_identified_model() {
    let case = StackDir::new("k", "identify_loop");
    let ident = case.dir.join("ident");
    let o = hil(&[
        "identify",
        workspace()
            .join("scenarios/identify.toml")
            .to_str()
            .unwrap(),
        "--out",
        ident.to_str().unwrap(),
    ]);
    ok(&o, "hil identify");
    // model.toml records the fit's residual variance, as identify.json has it.
    let model = read(&ident.join("model.toml"));
    let rep: serde_json::Value = serde_json::from_str(&read(&ident.join("identify.json"))).unwrap();
    let sigma2 = rep["noise_variance"].as_f64().unwrap();
    let line = model
        .lines()
        .find(|l| l.starts_with("noise_variance = "))
        .unwrap_or_else(|| panic!("no noise_variance in model.toml:\n{model}"));
    let written: f64 = line["noise_variance = ".len()..].parse().unwrap();
    assert_eq!(written, sigma2, "{model}");
    // ... which the design ignores.
    let d = hil(&[
        "design",
        "--law",
        "uhpc",
        "--ny",
        "18",
        "--lambda",
        "10",
        "--model",
        ident.join("model.toml").to_str().unwrap(),
    ]);
    ok(&d, "hil design --model on identify's model.toml");
    // The plant takes it as the variance of e(k): a noisy run, reproducible.
    let sc = carma_scenario(&case, "rehearse.toml", 2000, "ident/model.toml", "");
    let sim = case.dir.join("sim");
    ok(&simulate(&sc, &sim), "hil simulate on the identified model");
    let again = case.dir.join("again");
    ok(&simulate(&sc, &again), "hil simulate again");
    let csv = read(&sim.join("trajectory.csv"));
    assert_eq!(csv, read(&again.join("trajectory.csv")), "seeded");
    let r = rows(&csv);
    assert_eq!(r.len(), 2000);
    // Noise-free, the same run is another one.
    let quiet = carma_scenario(
        &case,
        "quiet.toml",
        2000,
        "ident/model.toml",
        "noise_variance = 0.0\n",
    );
    let q = case.dir.join("quiet");
    ok(&simulate(&quiet, &q), "hil simulate, noise-free");
    assert_ne!(read(&q.join("trajectory.csv")), csv);
}

#[test]
fn the_shipped_carma_scenario_runs() {
    let case = StackDir::new("k", "shipped");
    let out = case.dir.join("sim");
    let o = simulate(&workspace().join("scenarios/carma/fig4.toml"), &out);
    ok(&o, "hil simulate scenarios/carma/fig4.toml");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("fig4-carma: uhpc") && stdout.contains("2000 samples, completed"),
        "{stdout}"
    );
    // The shipped file is the paper's model, as written by hand in the first test.
    let shipped = read(&workspace().join("scenarios/carma/paper-model.toml"));
    let values = |t: &str| -> Vec<String> {
        t.lines()
            .filter(|l| !l.starts_with('#') && !l.trim().is_empty())
            .map(|l| l.replace("0.0900", "0.09"))
            .collect()
    };
    assert_eq!(values(&shipped), values(PAPER_MODEL));
}

#[test]
fn bad_model_files_are_refused_with_exit_2_naming_the_field() {
    let case = StackDir::new("k", "bad_input");
    let refused = |file: &str, content: Option<&str>, needles: &[&str]| {
        if let Some(c) = content {
            std::fs::write(case.dir.join(file), c).unwrap();
        }
        let sc = carma_scenario(&case, &format!("{file}.scenario.toml"), 50, file, "");
        let sim = simulate(&sc, &case.dir.join("sim"));
        let run = lockstep(&case, &sc, &case.dir.join(format!("run-{file}")));
        for (what, o) in [("hil simulate", sim), ("hil run --lockstep", run)] {
            assert_eq!(o.status.code(), Some(2), "{what} on {file}: {}", text(&o));
            let err = String::from_utf8_lossy(&o.stderr);
            for n in needles {
                assert!(err.contains(n), "{what} on {file}: no {n:?} in {err}");
            }
            assert!(
                err.contains(&format!("{file}.scenario.toml")),
                "{what}: {err}"
            );
        }
    };
    refused(
        "missing.toml",
        None,
        &["field `plant.carma.file`", "missing.toml", "cannot read"],
    );
    refused(
        "monic.toml",
        Some("a = [2.0, -0.5]\nb = [1.0]\n"),
        &[
            "field `plant.carma.file`",
            "monic.toml: field `model.a[0]` = 2: must be 1",
        ],
    );
    refused(
        "unstable-c.toml",
        Some("a = [1.0, -0.5]\nb = [1.0]\nc = [1.0, -2.5, 1.0]\n"),
        &[
            "unstable-c.toml: field `model.c` = [1.0, -2.5, 1.0]",
            "inside the unit circle",
        ],
    );
    refused(
        "malformed.toml",
        Some("a = [1.0, -0.5\nb = [1.0]\n"),
        &["field `plant.carma.file`", "malformed.toml"],
    );
    // The scenario's own fields: refused before any file is read.
    let sc = carma_scenario(&case, "neg.toml", 50, "x.toml", "noise_variance = -1.0\n");
    let o = simulate(&sc, &case.dir.join("sim"));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("field `plant.carma.noise_variance` = -1: must be a finite variance >= 0"),
        "{err}"
    );
    // A parameter change has no meaning for a model file.
    let sc = carma_scenario(
        &case,
        "pc.toml",
        50,
        "x.toml",
        "[[events]]\nkind = \"param_change\"\nt = 1.0\nda = 0.07\nphi = 20.0\nb = 8.0\nbeta = 0.3\n",
    );
    let o = simulate(&sc, &case.dir.join("sim"));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("field `events[1].kind` = \"param_change\""),
        "{}",
        text(&o)
    );
}
