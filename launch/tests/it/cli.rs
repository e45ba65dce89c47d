//! The `hil design` and `hil simulate` command-line contract, run as a user would.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn hil(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hil"))
        .args(args)
        .output()
        .expect("run hil")
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .unwrap()
        .to_path_buf()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hil-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn json(args: &[&str]) -> serde_json::Value {
    let out = hil(args);
    assert!(
        out.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(
        text.trim().lines().count(),
        1,
        "exactly one JSON object: {text}"
    );
    serde_json::from_str(&text).unwrap()
}

#[test]
fn a_partial_pid_keeps_the_default_gains_and_a_scenario_is_a_model_file() {
    let default = json(&["design", "--json", "--law", "pid"]);
    let kp = json(&["design", "--json", "--law", "pid", "--kp", "0.1"]);
    let (d, g) = (&default["pid_gains"], &kp["pid_gains"]);
    assert_eq!(g[0].as_f64(), Some(0.1));
    assert_eq!(
        (g[1].as_f64(), g[2].as_f64()),
        (d[1].as_f64(), d[2].as_f64())
    );
    assert!(d[1].as_f64().unwrap() > 0.2, "{d}");
    let fig4 = root().join("scenarios/fig4.toml");
    let v = json(&[
        "design",
        "--json",
        "--law",
        "uhpc",
        "--ny",
        "18",
        "--lambda",
        "10",
        "--model",
        fig4.to_str().unwrap(),
    ]);
    let paper = json(&[
        "design", "--json", "--law", "uhpc", "--ny", "18", "--lambda", "10",
    ]);
    assert_eq!(v["r"], paper["r"]);
}

#[test]
fn design_json_carries_the_contract_fields_and_table_4_counts() {
    for (args, params, eff) in [
        (
            vec!["--law", "uhpc", "--ny", "18", "--lambda", "10"],
            27,
            10,
        ),
        (vec!["--law", "gpc", "--ny", "18", "--lambda", "10"], 24, 24),
        (vec!["--law", "gmv", "--lambda", "15"], 10, 10),
        (vec!["--law", "mv"], 10, 9), // R = HE = B, written with deg H = na; its last coefficient is 0
        (vec!["--law", "pid"], 8, 8),
        (
            vec![
                "--law", "pid", "--kp", "0.1", "--ki", "0.2", "--kd", "0.01", "--tf", "0.05",
            ],
            9,
            9,
        ),
    ] {
        let mut a = vec!["design", "--json"];
        a.extend(args.iter());
        let v = json(&a);
        for key in [
            "law",
            "ny",
            "lambda",
            "r",
            "s",
            "t",
            "parameters",
            "parameters_effective",
            "ms",
            "mt",
            "gain_margin_db",
            "phase_margin_deg",
            "closed_loop_poles",
            "stable",
        ] {
            assert!(v.get(key).is_some(), "{args:?}: missing {key}");
        }
        assert_eq!(v["parameters"], params, "{args:?}");
        assert_eq!(v["parameters_effective"], eff, "{args:?}");
        assert_eq!(v["stable"], true, "{args:?}");
        assert!(v["ms"].as_f64().unwrap() >= 1.0);
    }
    // GPC's t lists Ny preview gains; UHPC's r is trimmed to 3 coefficients.
    let g = json(&[
        "design", "--json", "--law", "gpc", "--ny", "18", "--lambda", "10",
    ]);
    assert_eq!(g["t"].as_array().unwrap().len(), 18);
    let u = json(&[
        "design", "--json", "--law", "uhpc", "--ny", "18", "--lambda", "10",
    ]);
    assert_eq!(u["r"].as_array().unwrap().len(), 3);
    assert_eq!(u["r_full"].as_array().unwrap().len(), 20);
    // The readable table names the same things.
    let t = hil(&["design", "--law", "uhpc", "--ny", "6", "--lambda", "4"]);
    let text = String::from_utf8(t.stdout).unwrap();
    assert!(
        text.contains("M_S") && text.contains("parameters") && text.contains("stable"),
        "{text}"
    );
}

#[test]
fn design_reads_a_model_file() {
    let d = tmp("model");
    std::fs::create_dir_all(&d).unwrap();
    let f = d.join("model.toml");
    std::fs::write(&f, "a = [1.0, -0.9]\nb = [0.1]\nc = [1.0]\nd = 2\n").unwrap();
    let v = json(&[
        "design",
        "--json",
        "--law",
        "uhpc",
        "--ny",
        "4",
        "--lambda",
        "1",
        "--model",
        f.to_str().unwrap(),
    ]);
    assert_eq!(v["d"], 2);
    assert_eq!(v["stable"], true);
    assert_eq!(v["warnings"], serde_json::json!([]));
}

#[test]
fn design_says_what_its_figures_do_not_on_extreme_models() {
    let d = tmp("extreme");
    std::fs::create_dir_all(&d).unwrap();
    let model = |name: &str, text: &str| {
        let f = d.join(name);
        std::fs::write(&f, text).unwrap();
        f.to_str().unwrap().to_string()
    };
    // B(1) = 0: a pole at z = 1 with integral action; not called stable, and said why.
    let zero_gain = model(
        "zero-gain.toml",
        "a = [1.0, -0.8]\nb = [0.1, -0.1]\nd = 1\n",
    );
    let out = hil(&[
        "design", "--law", "gmv", "--lambda", "1", "--model", &zero_gain,
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{text}");
    assert!(text.contains("stable         NO"), "{text}");
    assert!(
        text.contains("warning        B(1) = 0e0: the model has no static gain"),
        "{text}"
    );
    // A common root of A and B outside the unit circle: in the JSON warnings.
    let common = model(
        "common.toml",
        "a = [1.0, -1.7, 0.6]\nb = [0.1, -0.12]\nd = 1\n",
    );
    let v = json(&["design", "--json", "--law", "mv", "--model", &common]);
    assert_eq!(v["stable"], false);
    let w = v["warnings"].as_array().unwrap();
    assert!(
        w.iter()
            .any(|w| w.as_str().unwrap().contains("no law can stabilize it")),
        "{w:?}"
    );
    // r0 lost in round-off: refused with exit 2 and the reason.
    let tiny = model(
        "tiny-b0.toml",
        "a = [1.0, -0.8]\nb = [1e-290, 0.2]\nd = 1\n",
    );
    let out = hil(&["design", "--law", "mv", "--model", &tiny]);
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("r0 = 1e-290") && err.contains("MAX_R0_RATIO"),
        "{err}"
    );
}

fn refused(args: &[&str], needles: &[&str]) {
    let out = hil(args);
    assert!(!out.status.success(), "{args:?} was accepted");
    let err = String::from_utf8_lossy(&out.stderr);
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
    }
}

#[test]
fn bad_arguments_and_files_are_refused_naming_field_and_value() {
    refused(
        &["design", "--law", "uhpc", "--ny", "0", "--lambda", "10"],
        &["controller.ny", "0"],
    );
    // λ = 0 is a valid but very different design: the laws that weigh the control need it
    // said; a flag the law does not take is refused rather than ignored.
    refused(
        &["design", "--law", "uhpc", "--ny", "18"],
        &["--law uhpc needs --lambda"],
    );
    refused(
        &[
            "design", "--law", "uhpc", "--ny", "18", "--lambda", "10", "--kp", "1",
        ],
        &["--kp does not apply to --law uhpc", "--ny, --lambda"],
    );
    refused(
        &["design", "--law", "gmv", "--lambda", "5", "--nu", "3"],
        &["--nu does not apply to --law gmv"],
    );
    refused(
        &["design", "--law", "uhpc", "--ny", "5", "--lambda", "-3"],
        &["controller.lambda", "-3"],
    );
    refused(
        &[
            "design", "--law", "gpc", "--ny", "5", "--nu", "9", "--lambda", "1",
        ],
        &["controller.nu", "9"],
    );
    refused(&["design", "--law", "banana"], &["banana"]);
    let d = tmp("bad");
    std::fs::create_dir_all(&d).unwrap();
    let c = d.join("c.toml");
    std::fs::write(&c, "a = [1.0, -0.9]\nb = [0.1]\nc = [1.0, -2.5]\n").unwrap();
    refused(
        &["design", "--law", "gmv", "--model", c.to_str().unwrap()],
        &["model.c", "2.5"],
    );
    let s = d.join("s.toml");
    std::fs::write(
        &s,
        "samples = 10\n[controller]\nlaw = \"uhpc\"\nny = 5\nlambda = 1\nhorizon = 3\n",
    )
    .unwrap();
    refused(
        &[
            "simulate",
            s.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
        ],
        &["s.toml", "horizon"],
    );
    std::fs::write(&s, "samples = 10\n[controller]\nlaw = \"uhpc\"\nny = 5\nlambda = 1\n[[events]]\nkind = \"noise\"\nt = 1\nvariance = -1\n").unwrap();
    refused(
        &[
            "simulate",
            s.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
        ],
        &["events[0].variance", "-1"],
    );
    let fig4 = root().join("scenarios/fig4.toml");
    refused(
        &[
            "simulate",
            fig4.to_str().unwrap(),
            "--ny",
            "0",
            "--out",
            d.to_str().unwrap(),
        ],
        &["controller.ny"],
    );
}

#[test]
fn every_shipped_scenario_simulates_deterministically() {
    let dir = root().join("scenarios");
    let mut n = 0;
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "toml") {
            continue;
        }
        let name = p.file_stem().unwrap().to_string_lossy().to_string();
        let (a, b) = (tmp(&format!("{name}-a")), tmp(&format!("{name}-b")));
        for out in [&a, &b] {
            let o = hil(&[
                "simulate",
                p.to_str().unwrap(),
                "--out",
                out.to_str().unwrap(),
            ]);
            assert!(
                o.status.success(),
                "{name}: {}",
                String::from_utf8_lossy(&o.stderr)
            );
            let line = String::from_utf8(o.stdout).unwrap();
            assert!(line.contains("completed"), "{name}: {line}");
        }
        let ta = std::fs::read_to_string(a.join("trajectory.csv")).unwrap();
        assert_eq!(
            ta,
            std::fs::read_to_string(b.join("trajectory.csv")).unwrap(),
            "{name}"
        );
        assert!(ta.starts_with("t,y_r,y,u,du\n"));
        let sc = hil_common::Scenario::from_file(&p).unwrap();
        assert_eq!(ta.lines().count() as u64, sc.samples + 1, "{name}");
        let ix: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(a.join("indices.json")).unwrap())
                .unwrap();
        for k in [
            "ise", "iae", "isu", "tvc", "var_du", "var_u", "var_y", "var_phi",
        ] {
            assert!(ix[k].as_f64().unwrap().is_finite(), "{name}: {k}");
        }
        n += 1;
    }
    assert!(n >= 15, "found {n} scenarios");
}

#[test]
fn fig4_tracks_all_three_operating_points_and_rejects_the_load() {
    let out = tmp("fig4");
    let o = hil(&[
        "simulate",
        root().join("scenarios/fig4.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let rows = hil_common::trajectory::read_csv(
        &std::fs::read_to_string(out.join("trajectory.csv")).unwrap(),
    )
    .unwrap();
    // Settled before each step and before the end: 1.0 at 149.7 s, 3.0 at 243.9 s (load
    // at 244.2 s), 3.0 again at 399.9 s (load rejected), 5.0 at 599.7 s.
    for (k, want) in [(499usize, 1.0), (813, 3.0), (1333, 3.0), (1999, 5.0)] {
        assert!((rows[k].y - want).abs() < 1e-3, "y({k}) = {}", rows[k].y);
    }
    assert!(
        (rows[814].y - 3.6).abs() < 1e-3,
        "load +0.6 at k = 814: {}",
        rows[814].y
    );
}

#[test]
fn a_diverging_run_says_so_and_writes_no_nan() {
    let d = tmp("div");
    std::fs::create_dir_all(&d).unwrap();
    let s = d.join("div.toml");
    // A PID with an absurd gain on the CSTR drives the state out of its range.
    std::fs::write(
        &s,
        "samples = 400\n[controller]\nlaw = \"pid\"\nkp = -400.0\nki = 0.0\nkd = 0.0\n",
    )
    .unwrap();
    // The design already predicts the instability: refused unless asked for.
    refused(
        &[
            "simulate",
            s.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
        ],
        &["unstable closed loop", "allow_unstable"],
    );
    std::fs::write(
        &s,
        "samples = 400\n[controller]\nlaw = \"pid\"\nkp = -400.0\nki = 0.0\nkd = 0.0\nallow_unstable = true\n",
    )
    .unwrap();
    let o = hil(&[
        "simulate",
        s.to_str().unwrap(),
        "--out",
        d.to_str().unwrap(),
    ]);
    // A diverged run writes its files but exits 1: it did not do what was asked.
    assert_eq!(o.status.code(), Some(1));
    let line = String::from_utf8(o.stdout).unwrap();
    assert!(line.contains("diverged at t = "), "{line}");
    let ix: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("indices.json")).unwrap()).unwrap();
    assert!(ix["diverged_at_s"].as_f64().unwrap() > 0.0);
    let traj = std::fs::read_to_string(d.join("trajectory.csv")).unwrap();
    assert!(!traj.contains("NaN") && !traj.contains("inf"));
}

#[test]
fn identify_writes_a_model_that_design_accepts() {
    let out = tmp("ident");
    let o = hil(&[
        "identify",
        root().join("scenarios/identify.toml").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("identify.json")).unwrap()).unwrap();
    assert!(rep["r2_prediction"].as_f64().unwrap() >= 0.95, "{rep}");
    for f in ["model.toml", "identify.md", "fit.svg"] {
        assert!(out.join(f).exists(), "{f}");
    }
    assert!(
        std::fs::read_to_string(out.join("fit.svg"))
            .unwrap()
            .contains("<svg")
    );
    let v = json(&[
        "design",
        "--json",
        "--law",
        "uhpc",
        "--ny",
        "18",
        "--lambda",
        "10",
        "--model",
        out.join("model.toml").to_str().unwrap(),
    ]);
    assert_eq!(v["stable"], true);
    // Recorded data of a run works as input too.
    let sim = tmp("ident-sim");
    assert!(
        hil(&[
            "simulate",
            root().join("scenarios/fig4.toml").to_str().unwrap(),
            "--out",
            sim.to_str().unwrap()
        ])
        .status
        .success()
    );
    let o = hil(&[
        "identify",
        sim.join("trajectory.csv").to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn identify_refuses_bad_data() {
    let d = tmp("ident-bad");
    std::fs::create_dir_all(&d).unwrap();
    let write = |name: &str, rows: &dyn Fn(usize) -> String, n: usize| {
        let p = d.join(name);
        let mut s = String::from("t,y_r,y,u,du\n");
        for k in 0..n {
            s.push_str(&rows(k));
            s.push('\n');
        }
        std::fs::write(&p, s).unwrap();
        p
    };
    let short = write(
        "short.csv",
        &|k| format!("{k},1,{},{},0", k as f64 * 0.1, (k % 3) as f64),
        40,
    );
    refused(
        &[
            "identify",
            short.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
        ],
        &["too few"],
    );
    let flat = write(
        "flat.csv",
        &|k| format!("{k},1,{},0.5,0", (k as f64).sin()),
        600,
    );
    refused(
        &[
            "identify",
            flat.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
        ],
        &["constant", "excite"],
    );
    let nan = write(
        "nan.csv",
        &|k| {
            format!(
                "{k},1,{},{},0",
                if k == 77 {
                    "NaN".to_string()
                } else {
                    (k as f64).sin().to_string()
                },
                (k % 5) as f64
            )
        },
        600,
    );
    refused(
        &[
            "identify",
            nan.to_str().unwrap(),
            "--out",
            d.to_str().unwrap(),
        ],
        &["y[77]", "NaN"],
    );
}

/// `hil identify ARGS --out OUT` on scenarios/identify.toml: its identify.json, and
/// identify.md.
fn identify_json(out: &Path, extra: &[&str]) -> (serde_json::Value, String) {
    let sc = root().join("scenarios/identify.toml");
    let mut args = vec![
        "identify",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    let o = hil(&args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let rep =
        serde_json::from_str(&std::fs::read_to_string(out.join("identify.json")).unwrap()).unwrap();
    (
        rep,
        std::fs::read_to_string(out.join("identify.md")).unwrap(),
    )
}

#[test]
fn every_excitation_flag_acts_on_a_scenario_with_an_excitation_table() {
    // scenarios/identify.toml has [excitation] (±0.2, hold 4, seed 3, closed loop): each
    // flag given replaces its field, alone, without --amplitude.
    let (base, md) = identify_json(&tmp("x-base"), &[]);
    assert!(
        md.contains("(PRBS ±0.2 held 4 samples, dither on the law)"),
        "{md}"
    );
    for (flag, shown) in [
        (vec!["--open-loop"], "(PRBS ±0.2 held 4 samples, open loop)"),
        (
            vec!["--open-loop", "--offset", "0.5"],
            "(PRBS ±0.2 held 4 samples, open loop)",
        ),
        (
            vec!["--hold", "8"],
            "(PRBS ±0.2 held 8 samples, dither on the law)",
        ),
        (
            vec!["--seed", "7"],
            "(PRBS ±0.2 held 4 samples, dither on the law)",
        ),
    ] {
        let out = tmp(&format!("x-{}", flag.join("")));
        let (rep, md) = identify_json(&out, &flag);
        assert!(md.contains(shown), "{flag:?}: {md}");
        assert_ne!(rep["a"], base["a"], "{flag:?} did not change the model");
    }
    // The offset moves the open-loop experiment.
    let (ol, _) = identify_json(&tmp("x-ol"), &["--open-loop"]);
    let (off, _) = identify_json(&tmp("x-ol-off"), &["--open-loop", "--offset", "0.5"]);
    assert_ne!(ol["a"], off["a"]);
}

#[test]
fn an_identify_flag_that_would_not_act_is_refused_naming_it() {
    let d = tmp("x-refused");
    let sc = root().join("scenarios/identify.toml");
    let sc = sc.to_str().unwrap();
    let o = d.to_str().unwrap();
    let csv = d.join("t.csv");
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(&csv, "t,y_r,y,u,du\n").unwrap();
    let csv = csv.to_str().unwrap();
    for (args, needles) in [
        (
            vec!["identify", sc, "--offset", "2.5", "--out", o],
            vec!["command line: field `--offset` = 2.5:", "--open-loop"],
        ),
        (
            vec!["identify", csv, "--seed", "7", "--out", o],
            vec!["`--seed 7`", "recorded data", "it would be ignored"],
        ),
        (
            vec!["identify", csv, "--open-loop", "--out", o],
            vec!["`--open-loop`", "recorded data"],
        ),
        (
            vec!["identify", sc, "--validate", csv, "--out", o],
            vec!["`--validate", "applies to recorded data"],
        ),
        (
            vec!["identify", sc, "--time-scale", "100", "--out", o],
            vec!["`--time-scale 100`", "live experiment", "add --live"],
        ),
    ] {
        let out = hil(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: `{n}` not in: {err}");
        }
        assert!(!d.join("model.toml").exists(), "{args:?} wrote a model");
    }
}

#[test]
fn a_model_that_fails_its_free_run_validation_is_flagged_as_such() {
    let out = tmp("x-flagged");
    let sc = root().join("scenarios/identify.toml");
    let o = hil(&[
        "identify",
        sc.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    let rep: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("identify.json")).unwrap()).unwrap();
    // One step ahead it passes (0.9938), its free run does not (−7.2057).
    assert!(rep["r2_prediction"].as_f64().unwrap() >= 0.95, "{rep}");
    assert!(rep["r2_simulation"].as_f64().unwrap() < 0.0, "{rep}");
    assert_eq!(rep["failed_validations"], serde_json::json!(["free_run"]));
    assert!(
        stdout.contains("(free run: fails its validation, below 0)")
            && !stdout.contains("one-step: fails"),
        "{stdout}"
    );
    assert!(
        stderr.contains("hil: warning: the model fails its free-run validation: R² = -7.2057"),
        "{stderr}"
    );
    let md = std::fs::read_to_string(out.join("identify.md")).unwrap();
    assert!(
        !md.contains("No warnings") && md.contains("- the model fails its free-run validation"),
        "{md}"
    );
    let model = std::fs::read_to_string(out.join("model.toml")).unwrap();
    assert!(
        model.contains("# WARNING: the model fails its free-run validation"),
        "{model}"
    );
}
