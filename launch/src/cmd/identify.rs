//! `hil identify`: from an excitation experiment or recorded data to a model file.

use anyhow::{Context, Result, bail};
use hil_common::Scenario;
use hil_common::samples::quality;
use hil_common::scenario::ExcitationSpec;
use hil_common::trajectory::read_csv;
use hil_controller::ident::Orders;
use hil_controller::ident::els::ElsOptions;
use hil_controller::ident::validate::{
    MIN_R2_PREDICTION, MIN_R2_SIMULATION, ValidationFailure, failures,
};
use hil_launch::ident_experiment::{
    ExcitationFlags, FAULTY_FRACTION_WARNING, IdentReport, Records, RunHealth, experiments, fit,
};
use hil_monitor::chart::{self, Axis, Curve, Figure, Frame, Panel, PlotError, Split, Style};
use hil_monitor::record::{Sample, read_file};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Arguments of `hil identify`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A scenario (runs an excitation experiment on the emulator) or recorded data of an
    /// earlier run: `trajectory.csv` or `samples.bin`.
    pub input: PathBuf,
    /// Excitation signal (scenario input only).
    #[arg(long, value_parser = ["prbs"], default_value = "prbs")]
    pub excitation: String,
    /// PRBS amplitude ±A, units of u (default: the scenario's [excitation], else 0.2).
    /// Each excitation flag given replaces its field of the scenario's [excitation].
    #[arg(long)]
    pub amplitude: Option<f64>,
    /// Samples per experiment (default: the scenario's).
    #[arg(long)]
    pub samples: Option<u64>,
    /// Samples each PRBS bit is held (default: the scenario's [excitation], else 4).
    #[arg(long)]
    pub hold: Option<u32>,
    /// PRBS seed; the validation run uses seed + 1 (default: the scenario's [excitation],
    /// else 3).
    #[arg(long)]
    pub seed: Option<u32>,
    /// Drive the plant open loop (u = offset ± A) instead of dithering a stabilizing law
    /// (default: the scenario's [excitation] open_loop, else closed loop).
    #[arg(long)]
    pub open_loop: bool,
    /// Open-loop level of u, units of u (default: the scenario's [excitation] offset, else
    /// plant.u0); an open-loop experiment only.
    #[arg(long, allow_negative_numbers = true)]
    pub offset: Option<f64>,
    /// Validation data (trajectory.csv or samples.bin) of recorded input; default: the
    /// input's second half. An experiment validates on its own second run.
    #[arg(long)]
    pub validate: Option<PathBuf>,
    /// Order of A.
    #[arg(long, default_value_t = 2)]
    pub na: usize,
    /// Order of B.
    #[arg(long, default_value_t = 1)]
    pub nb: usize,
    /// Order of C.
    #[arg(long, default_value_t = 2)]
    pub nc: usize,
    /// Delay, samples.
    #[arg(long, default_value_t = 1)]
    pub d: usize,
    /// ELS forgetting factor in (0, 1].
    #[arg(long, default_value_t = 1.0)]
    pub forgetting: f64,
    /// ELS initial covariance P(0) = p0·I.
    #[arg(long, default_value_t = 1e4)]
    pub p0: f64,
    /// ELS passes over the estimation data (0 counts as 1, at most 100).
    #[arg(long, default_value_t = 2)]
    pub passes: usize,
    /// Run the two experiments on the live stack (`hil run`, on whatever plant the file
    /// names: emulator or hardware bridge) instead of the offline emulator; implied by a
    /// launch file. The runs go to OUT/estimation and OUT/validation.
    #[arg(long)]
    pub live: bool,
    /// Live experiments: stack name (default: the launch file's `stack`, else `identify`).
    #[arg(long)]
    pub stack: Option<String>,
    /// Output directory: model.toml, identify.json, identify.md, fit.svg.
    #[arg(long)]
    pub out: PathBuf,
    /// Time mode of the live experiments (a scale or lockstep: not for hardware); last,
    /// because its help heading also heads the arguments after it.
    #[command(flatten, next_help_heading = "Time mode of the live experiments")]
    pub time: hil_common::time_mode::TimeModeArgs,
}

/// Stack name of live experiments on a bare scenario without `--stack`.
pub const DEFAULT_STACK: &str = "identify";

/// What a model is identified from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Source {
    /// A `trajectory.csv` or `samples.bin` of an earlier run.
    Recorded,
    /// An experiment on the emulator, in this process.
    Offline,
    /// An experiment on the live stack (`--live`, or a launch file).
    Live,
}

/// Why a flag given would not act.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Misplaced {
    /// An experiment's flag, on recorded data.
    Experiment,
    /// A live experiment's flag, on an offline one.
    Live,
    /// A flag of recorded data, on an experiment.
    Recorded,
}

impl Misplaced {
    /// The refusal of `flag` (with its value) on `input`.
    fn refusal(self, flag: &str, input: &Path) -> String {
        let input = input.display();
        let why = match self {
            Misplaced::Experiment => format!(
                "sets up an experiment (a scenario or a launch file as input), and {input} is recorded data"
            ),
            Misplaced::Live => format!(
                "applies to a live experiment (--live, or a launch file as input), and the experiment on {input} runs offline, in-process"
            ),
            Misplaced::Recorded => format!(
                "applies to recorded data, and {input} sets up an experiment, which validates on its own second run (next PRBS seed, reference × 1.05)"
            ),
        };
        let hint = if self == Misplaced::Live {
            " (add --live)"
        } else {
            ""
        };
        format!("command line: `{flag}` {why}; it would be ignored{hint}")
    }
}

/// The flags given (each with its value, as typed) that would not act on `source`, with
/// why: a flag given must act or be refused.
fn misplaced_flags(a: &Args, source: Source) -> Vec<(String, Misplaced)> {
    let shown = |flag: &str, v: Option<String>| v.map(|v| format!("{flag} {v}"));
    let time = if a.time.lockstep {
        Some("--lockstep".to_string())
    } else {
        shown("--time-scale", a.time.time_scale.map(|v| v.to_string()))
    };
    let stack = shown("--stack", a.stack.clone());
    let mut out = Vec::new();
    match source {
        Source::Recorded => {
            let given = [
                shown("--amplitude", a.amplitude.map(|v| v.to_string())),
                shown("--samples", a.samples.map(|v| v.to_string())),
                shown("--hold", a.hold.map(|v| v.to_string())),
                shown("--seed", a.seed.map(|v| v.to_string())),
                a.open_loop.then(|| "--open-loop".to_string()),
                shown("--offset", a.offset.map(|v| v.to_string())),
                a.live.then(|| "--live".to_string()),
                stack,
                time,
            ];
            out.extend(
                given
                    .into_iter()
                    .flatten()
                    .map(|f| (f, Misplaced::Experiment)),
            );
        }
        Source::Offline => {
            out.extend(
                [stack, time]
                    .into_iter()
                    .flatten()
                    .map(|f| (f, Misplaced::Live)),
            );
        }
        Source::Live => {}
    }
    if source != Source::Recorded
        && let Some(v) = &a.validate
    {
        out.push((format!("--validate {}", v.display()), Misplaced::Recorded));
    }
    out
}

/// The scenario and, for a launch file, the launch file of the live experiment `name` in
/// `out` (`estimation` or `validation`); returns the file `hil run` is to run. The launch
/// file names the scenario beside it by its file name: a relative `scenario` is taken from
/// the launch file's directory, so a path that starts with a relative `out` would name
/// `out/out/…`.
fn write_experiment_files(
    out: &Path,
    name: &str,
    s: &Scenario,
    launch: Option<&hil_common::launchfile::LaunchFile>,
) -> Result<PathBuf> {
    let scenario_name = format!("{name}-scenario.toml");
    let scenario = out.join(&scenario_name);
    std::fs::write(&scenario, toml::to_string(s)?)
        .with_context(|| format!("cannot write {}", scenario.display()))?;
    let Some(l) = launch else {
        return Ok(scenario);
    };
    let file = out.join(format!("{name}-launch.toml"));
    std::fs::write(&file, l.to_toml(&scenario_name))
        .with_context(|| format!("cannot write {}", file.display()))?;
    Ok(file)
}

/// Load recorded u, y from a `trajectory.csv` or a `samples.bin`.
pub fn load_records(path: &Path) -> Result<Records> {
    let name = path.display().to_string();
    if path.extension().is_some_and(|e| e == "csv") {
        let text = hil_common::config::read::read_text(
            path,
            &name,
            hil_common::config::read::MAX_TRAJECTORY_FILE_BYTES,
            "MAX_TRAJECTORY_FILE_BYTES",
        )?;
        let rows = read_csv(&text).map_err(|e| anyhow::anyhow!("{name}: {e}"))?;
        return Ok(Records::from_rows(&rows));
    }
    if path.extension().is_some_and(|e| e == "bin") {
        // The reader's error already carries the OS error; `{e}` only, not its source again.
        let recs =
            read_file(path).map_err(|e| anyhow::anyhow!("{name}: cannot read samples: {e}"))?;
        let mut y = BTreeMap::new();
        let mut u = BTreeMap::new();
        for r in recs {
            match r.sample {
                Sample::Sensor(s) if s.quality == quality::GOOD => {
                    y.insert(s.k, s.y);
                }
                Sample::Command(c) => {
                    u.insert(c.k, c.u);
                }
                _ => {}
            }
        }
        // Every tick that has both halves, in stretches of consecutive ticks: a tick
        // without a good reading or without its command ends one (a recorded k may be any
        // u64, u64::MAX included).
        let mut rec = Records::default();
        let mut prev: Option<u64> = None;
        for (&k, &yk) in &y {
            let Some(&uk) = u.get(&k) else {
                prev = None;
                continue;
            };
            if !rec.u.is_empty() && prev.and_then(|p| p.checked_add(1)) != Some(k) {
                rec.breaks.push(rec.u.len());
            }
            rec.u.push(uk);
            rec.y.push(yk);
            prev = Some(k);
        }
        return Ok(rec);
    }
    bail!("{name}: expected a scenario (.toml), a trajectory.csv or a samples.bin")
}

/// Run the estimation and validation experiments with `hil run` and read their samples.
fn live_experiments(
    a: &Args,
    launch: Option<&hil_common::launchfile::LaunchFile>,
    sc: &Scenario,
    x: ExcitationSpec,
) -> Result<(Records, Records, Vec<RunHealth>)> {
    let (est, val) = hil_launch::ident_experiment::experiment_scenarios(sc, x);
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create", a.out.display()))?;
    let mut out = Vec::new();
    let mut health = Vec::new();
    for (name, s) in [("estimation", est), ("validation", val)] {
        let file = write_experiment_files(&a.out, name, &s, launch)?;
        let dir = a.out.join(name);
        let code = super::run::main(super::run::Args {
            file,
            time: a.time,
            out: Some(dir.clone()),
            stack: Some(
                a.stack
                    .clone()
                    .or_else(|| launch.map(|l| l.stack.clone()))
                    .unwrap_or_else(|| DEFAULT_STACK.into()),
            ),
            rt: Default::default(),
            floor: None,
            host: None,
            monitor_restart: None,
            label: name.to_string(),
        })?;
        if code != ExitCode::SUCCESS {
            bail!(
                "the {name} run failed (see {}); no model identified",
                dir.display()
            );
        }
        let rec = load_records(&dir.join("samples.bin"))?;
        health.push(run_health(name, &dir, &rec)?);
        out.push(rec);
    }
    let val = out.pop().expect("two runs");
    let est = out.pop().expect("two runs");
    Ok((est, val, health))
}

/// How a live run went, from its report.
fn run_health(name: &str, dir: &Path, kept: &Records) -> Result<RunHealth> {
    let path = dir.join("report.json");
    let r: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(&path)
            .with_context(|| format!("{}: cannot read", path.display()))?,
    )
    .with_context(|| format!("{}: not a report", path.display()))?;
    let n = |k: &str| r[k].as_u64().unwrap_or(0);
    Ok(RunHealth {
        run: name.into(),
        expected_samples: n("expected_samples"),
        deadline_misses: n("deadline_misses"),
        bad_quality_samples: n("bad_quality_samples"),
        lost_samples: n("lost_samples"),
        samples_kept: kept.u.len(),
        stretches: kept.breaks.len() + 1,
    })
}

/// Entry point of `hil identify`.
pub fn main(a: Args) -> Result<ExitCode> {
    let orders = Orders {
        na: a.na,
        nb: a.nb,
        nc: a.nc,
        d: a.d,
    };
    let opt = ElsOptions {
        forgetting: a.forgetting,
        p0: a.p0,
        passes: a.passes,
    };
    let is_toml = a.input.extension().is_some_and(|e| e == "toml");
    let launch = if is_toml {
        let text = hil_common::config::read::read_config(&a.input, &a.input.display().to_string())?;
        hil_common::launchfile::looks_like_launch_file(&text)
            .then(|| hil_common::launchfile::LaunchFile::from_file(&a.input))
            .transpose()?
    } else {
        None
    };
    let source = match (is_toml, a.live || launch.is_some()) {
        (false, _) => Source::Recorded,
        (true, false) => Source::Offline,
        (true, true) => Source::Live,
    };
    if let Some((flag, why)) = misplaced_flags(&a, source).into_iter().next() {
        bail!(why.refusal(&flag, &a.input));
    }
    let mut health = Vec::new();
    let (est, val, source) = if is_toml {
        let scenario_path = launch
            .as_ref()
            .map_or(a.input.clone(), |l| l.scenario.clone());
        let mut sc = Scenario::from_file(&scenario_path)?;
        sc.resolve_paths(&std::env::current_dir()?); // absolute: OUT's copies name the same files
        if let Some(n) = a.samples {
            sc.samples = n;
        }
        let x = ExcitationFlags {
            amplitude: a.amplitude,
            hold: a.hold,
            seed: a.seed,
            open_loop: a.open_loop,
            offset: a.offset,
        }
        .resolve(sc.excitation)?;
        sc.excitation = Some(x);
        sc.validate("command line")?;
        let (e, v) = if source == Source::Live {
            let (e, v, h) = live_experiments(&a, launch.as_ref(), &sc, x)?;
            health = h;
            (e, v)
        } else {
            experiments(&sc, x).map_err(|e| anyhow::anyhow!("{}: {e}", a.input.display()))?
        };
        (
            e,
            v,
            format!(
                "excitation experiment on {} (PRBS ±{} held {} samples, {})",
                a.input.display(),
                x.amplitude,
                x.hold,
                if x.open_loop {
                    "open loop"
                } else {
                    "dither on the law"
                }
            ),
        )
    } else {
        let all = load_records(&a.input)?;
        match &a.validate {
            Some(v) => (
                all,
                load_records(v)?,
                format!("{} validated on {}", a.input.display(), v.display()),
            ),
            None => {
                let half = all.u.len() / 2;
                let (e, v) = all.split(half);
                (
                    e,
                    v,
                    format!(
                        "{} (first half estimation, second half validation)",
                        a.input.display()
                    ),
                )
            }
        }
    };
    let why: Vec<String> = health
        .iter()
        .filter(|h| h.deadline_misses + h.bad_quality_samples + h.lost_samples > 0)
        .map(RunHealth::describe)
        .collect();
    let mut rep = fit(&est, &val, orders, opt).map_err(|e| {
        if why.is_empty() {
            anyhow::anyhow!("{}: {e}", a.input.display())
        } else {
            anyhow::anyhow!("{}: {e}: {}", a.input.display(), why.join("; "))
        }
    })?;
    for h in &health {
        if h.faulty_fraction() > FAULTY_FRACTION_WARNING {
            rep.warnings.push(format!(
                "{}: the estimate may be unreliable (the plant held the previous command at each miss, and bad reads cut the data); run slower (a lower --time-scale) or fix the link",
                h.describe()
            ));
        }
    }
    rep.runs = health;
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create", a.out.display()))?;
    let spec = rep.model_spec();
    // The residual variance beside the model (the design ignores it; a `[plant] kind =
    // "carma"` plant on this file takes it as the default variance of its e(k)).
    let failed = failures(rep.r2_prediction, rep.r2_simulation);
    let flagged: String = failed
        .iter()
        .map(|f| format!("# WARNING: {f}.\n"))
        .collect();
    let model_text = format!(
        "# Identified by `hil identify` from {source}.\n# R² (one-step prediction, validation) = {:.4}{}\n\
         # R² (free-run simulation, validation) = {:.4}{}\n{flagged}{}\
         # Residual variance σ̂² of the fit (ignored by the design; the default noise of a carma plant):\n\
         noise_variance = {}\n",
        rep.r2_prediction,
        verdict(&failed, "one_step"),
        rep.r2_simulation,
        verdict(&failed, "free_run"),
        toml::to_string(&spec)?,
        toml::Value::Float(rep.noise_variance)
    );
    std::fs::write(a.out.join("model.toml"), model_text)?;
    std::fs::write(
        a.out.join("identify.json"),
        serde_json::to_string_pretty(&rep)? + "\n",
    )?;
    std::fs::write(a.out.join("identify.md"), markdown(&rep, &source))?;
    plot_fit(&rep, &a.out.join("fit.svg"))
        .map_err(|e| anyhow::anyhow!("fit.svg: {}", e.message))?;
    println!(
        "identified A = {:?}, B = {:?}, C = {:?}; R² = {:.4} (one-step{}), {:.4} (free run{}) on {} validation samples → {}",
        rep.a,
        rep.b,
        rep.c,
        rep.r2_prediction,
        verdict(&failed, "one_step"),
        rep.r2_simulation,
        verdict(&failed, "free_run"),
        rep.samples[1],
        a.out.join("model.toml").display()
    );
    for w in &rep.warnings {
        eprintln!("hil: warning: {w}");
    }
    Ok(ExitCode::SUCCESS)
}

/// `: fails its validation, below B` after the R² of validation `name` (`one_step`,
/// `free_run`) when the model fails it, else nothing.
fn verdict(failed: &[ValidationFailure], name: &str) -> String {
    let bound = if name == "one_step" {
        MIN_R2_PREDICTION
    } else {
        MIN_R2_SIMULATION
    };
    if failed.iter().any(|f| f.name() == name) {
        format!(": fails its validation, below {bound}")
    } else {
        String::new()
    }
}

fn poly_str(p: &[f64]) -> String {
    let mut s = String::new();
    for (i, c) in p.iter().enumerate() {
        let _ = match i {
            0 => write!(s, "{c:.4}"),
            1 => write!(s, " {} {:.4}q⁻¹", if *c < 0.0 { '−' } else { '+' }, c.abs()),
            _ => write!(
                s,
                " {} {:.4}q⁻{}",
                if *c < 0.0 { '−' } else { '+' },
                c.abs(),
                superscript(i)
            ),
        };
    }
    s
}

fn superscript(i: usize) -> String {
    i.to_string()
        .chars()
        .map(|c| "⁰¹²³⁴⁵⁶⁷⁸⁹".chars().nth(c as usize - '0' as usize).unwrap())
        .collect()
}

fn roots_str(r: &[[f64; 2]]) -> String {
    r.iter()
        .map(|[re, im]| {
            if im.abs() < 1e-12 {
                format!("{re:.4}")
            } else {
                format!("{re:.4}{im:+.4}j (|·| = {:.4})", (re * re + im * im).sqrt())
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

fn markdown(r: &IdentReport, source: &str) -> String {
    let failed = failures(r.r2_prediction, r.r2_simulation);
    let mut s = format!(
        "# Identification\n\nData: {source}; {} estimation and {} validation samples.\n\n",
        r.samples[0], r.samples[1]
    );
    let _ = writeln!(s, "| polynomial | estimate | roots |\n|---|---|---|");
    let _ = writeln!(s, "| A | {} | {} |", poly_str(&r.a), roots_str(&r.roots_a));
    let _ = writeln!(s, "| B | {} | {} |", poly_str(&r.b), roots_str(&r.roots_b));
    let _ = writeln!(s, "| C | {} | {} |", poly_str(&r.c), roots_str(&r.roots_c));
    let _ = writeln!(
        s,
        "\nd = {}; residual variance σ̂² = {:.4e}.\n",
        r.d, r.noise_variance
    );
    let _ = writeln!(
        s,
        "R² (eq 38) on the validation set: **{:.4}** for the one-step-ahead predictor{}, {:.4} for the free-run simulation A ŷ = q⁻ᵈ B u{}.\n",
        r.r2_prediction,
        verdict(&failed, "one_step"),
        r.r2_simulation,
        verdict(&failed, "free_run")
    );
    let _ = writeln!(
        s,
        "The paper's model (section 5): A = 1 − 1.8419q⁻¹ + 0.8422q⁻², B = 0.0900 − 0.0888q⁻¹, C = 1 − 0.0681q⁻¹ − 0.0401q⁻², R² = 0.9886.\n"
    );
    if !r.runs.is_empty() {
        let _ = writeln!(
            s,
            "| live run | ticks | deadline misses | bad-quality samples | lost | samples kept | stretches |\n|---|---:|---:|---:|---:|---:|---:|"
        );
        for h in &r.runs {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} |",
                h.run,
                h.expected_samples,
                h.deadline_misses,
                h.bad_quality_samples,
                h.lost_samples,
                h.samples_kept,
                h.stretches
            );
        }
        s.push('\n');
    }
    if r.warnings.is_empty() {
        s.push_str("No warnings.\n");
    } else {
        s.push_str("## Warnings\n\n");
        for w in &r.warnings {
            let _ = writeln!(s, "- {w}");
        }
    }
    s.push_str("\n![fit](fit.svg)\n");
    s
}

/// Draw `fit.svg`: the measured y of the validation data (blue) and the model's one-step-ahead
/// prediction (red) against the sample number, the legend under the axes.
fn plot_fit(r: &IdentReport, path: &Path) -> Result<(), PlotError> {
    let (y, pred, _sim) = &r.validation;
    let points = |v: &[f64]| v.iter().enumerate().map(|(k, v)| (k as f64, *v)).collect();
    let y_range = chart::padded_range(y.iter().chain(pred).copied());
    let panels = [Panel {
        caption: format!(
            "validation: measured vs model (R² = {:.4})",
            r.r2_prediction
        ),
        x_desc: "sample k".into(),
        y_desc: "y".into(),
        curves: vec![
            Curve::new("measured y", points(y), Style::Line, 0),
            Curve::new("model, one step ahead", points(pred), Style::Line, 1).with_width(1),
        ],
        x_axis: Axis::Linear(0.0, y.len().max(2) as f64),
        y_axis: Axis::Linear(y_range.start, y_range.end),
        ..Panel::default()
    }];
    Figure {
        title: None,
        size: (1000, 500),
        frame: Frame {
            margin_px: 12,
            margin_right_px: None,
            x_label_px: 36,
            y_label_px: 60,
            caption_font: 18,
            grid: true,
        },
        split: Split::Equal,
        panels: &panels,
    }
    .write(path)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        args: Args,
    }

    fn args(line: &[&str]) -> Args {
        let mut argv = vec!["hil-identify"];
        argv.extend(line);
        Cli::try_parse_from(argv).expect("parses").args
    }

    fn flags(line: &[&str], source: Source) -> Vec<String> {
        misplaced_flags(&args(line), source)
            .into_iter()
            .map(|(f, _)| f)
            .collect()
    }

    #[test]
    fn a_flag_that_would_not_act_on_the_input_is_named_with_its_value() {
        let rec = ["run/samples.bin", "--out", "o"];
        assert!(flags(&rec, Source::Recorded).is_empty());
        let mut line = rec.to_vec();
        line.extend([
            "--seed",
            "7",
            "--open-loop",
            "--hold",
            "8",
            "--offset",
            "-1",
        ]);
        assert_eq!(
            flags(&line, Source::Recorded),
            ["--hold 8", "--seed 7", "--open-loop", "--offset -1"]
        );
        let (flag, why) = misplaced_flags(&args(&line), Source::Recorded).remove(0);
        assert_eq!(
            why.refusal(&flag, Path::new("run/samples.bin")),
            "command line: `--hold 8` sets up an experiment (a scenario or a launch file as input), and run/samples.bin is recorded data; it would be ignored"
        );
        let sc = ["identify.toml", "--out", "o", "--seed", "7", "--open-loop"];
        assert!(flags(&sc, Source::Offline).is_empty());
        let mut line = sc.to_vec();
        line.extend(["--time-scale", "100", "--stack", "s", "--validate", "v.csv"]);
        assert_eq!(
            flags(&line, Source::Offline),
            ["--stack s", "--time-scale 100", "--validate v.csv"]
        );
        assert_eq!(flags(&line, Source::Live), ["--validate v.csv"]);
        // Not given: the scenario's [excitation] decides (no default hides a flag).
        let a = args(&sc[..3]);
        assert_eq!((a.hold, a.seed, a.open_loop), (None, None, false));
    }

    #[test]
    fn a_live_experiment_in_a_relative_out_names_the_scenario_beside_its_launch_file() {
        // A relative OUT, from the tests' current directory to a scratch one.
        let scratch = std::env::temp_dir().join(format!("hil-ident-files-{}", std::process::id()));
        std::fs::create_dir_all(&scratch).unwrap();
        let up = std::env::current_dir().unwrap().components().count() - 1;
        let out = Path::new(&"../".repeat(up)).join(scratch.strip_prefix("/").unwrap());
        assert!(out.is_relative() && out.is_dir(), "{}", out.display());
        let sc = Scenario::from_toml_str(
            "samples = 10\n[controller]\nlaw = \"uhpc\"\nny = 6\nlambda = 4.0\n",
            "t.toml",
        )
        .unwrap();
        let launch =
            hil_common::launchfile::LaunchFile::for_scenario(Path::new("t.toml"), "s").unwrap();
        let file = write_experiment_files(&out, "estimation", &sc, Some(&launch)).unwrap();
        assert_eq!(file, out.join("estimation-launch.toml"));
        // Read back as `hil run` reads it: its scenario is the one written beside it.
        let back = hil_common::launchfile::LaunchFile::from_file(&file).unwrap();
        assert_eq!(back.scenario, out.join("estimation-scenario.toml"));
        assert_eq!(Scenario::from_file(&back.scenario).unwrap().samples, 10);
        // A bare scenario runs as the scenario itself.
        let file = write_experiment_files(&out, "validation", &sc, None).unwrap();
        assert_eq!(file, out.join("validation-scenario.toml"));
        std::fs::remove_dir_all(&scratch).unwrap();
    }
}
