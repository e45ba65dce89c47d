//! `hil fmu check FILE [--scenario S] [--periods N] [--u U] [--time-scale X]`: load the
//! FMU, instantiate and initialise it as the plant would, step it N periods with u held,
//! and report the plant step's cost against the period ("fits at ×100: p99 12 µs of
//! 3 ms") and the outputs' first values.
//!
//! Without `--scenario` the mapping is the FMU's only Real input and first Real output,
//! and the period is the default experiment's step size (else the paper's 0.3 s).
//!
//! Exit code 0 when the plant step's p99 fits the period at the time scale, 1 when it does
//! not or the FMU failed a step, 2 when the FMU or the arguments are refused.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use hil_common::Scenario;
use hil_common::clock::MonotonicClock;
use hil_common::time_mode::TimeMode;
use hil_plant::PlantBackend;
use hil_plant::fmu::{Causality, FmuPlant, VarType, unpack};

/// Arguments of `hil fmu check`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The `.fmu` archive.
    pub file: PathBuf,
    /// A scenario whose `[plant.fmu]` table gives the mapping, parameters and period (its
    /// `file` is replaced by FILE).
    #[arg(long)]
    pub scenario: Option<PathBuf>,
    /// Periods to step.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    pub periods: u64,
    /// The input held over every step (default: the scenario's plant.u0, else the input's
    /// start value, else 0).
    #[arg(long, allow_negative_numbers = true)]
    pub u: Option<f64>,
    /// The time scale the cost is compared with: the period is Ts / X.
    #[arg(long, default_value_t = 1.0)]
    pub time_scale: f64,
}

/// The scenario the check runs: the user's, or one made from the FMU's description.
fn scenario(args: &Args) -> anyhow::Result<Scenario> {
    if let Some(s) = &args.scenario {
        let mut sc = Scenario::from_file(s)?;
        let Some(f) = sc.plant.fmu.as_mut() else {
            bail!(
                "{}: field `plant.kind` = {:?}: --scenario needs a scenario with kind = \"fmu\" and a [plant.fmu] table",
                s.display(),
                sc.plant.kind.as_str()
            );
        };
        f.file = std::path::absolute(&args.file)?;
        return Ok(sc);
    }
    let fmu = unpack(&args.file)?;
    let d = &fmu.description;
    let reals = |c: Causality| {
        d.variables
            .iter()
            .filter(move |v| v.causality == c && v.var_type == VarType::Real)
    };
    let inputs: Vec<_> = reals(Causality::Input).collect();
    let Some(output) = reals(Causality::Output).next() else {
        bail!(
            "{}: the FMU has no Real output to read as y",
            args.file.display()
        );
    };
    let input = match inputs.as_slice() {
        [one] => *one,
        [] => bail!(
            "{}: the FMU has no Real input to drive as u",
            args.file.display()
        ),
        many => bail!(
            "{}: the FMU has {} Real inputs ({}): name u and y in a scenario's [plant.fmu] table and pass --scenario",
            args.file.display(),
            many.len(),
            many.iter()
                .map(|v| v.name.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        ),
    };
    let ts = d
        .default_experiment
        .step_size
        .unwrap_or(hil_common::scenario::PAPER_TS);
    let u0 = input
        .start
        .as_deref()
        .and_then(|s| s.parse::<f64>().ok())
        .unwrap_or(0.0);
    let file = std::path::absolute(&args.file)?;
    let text = format!(
        "ts = {ts:?}\n[controller]\nlaw = \"uhpc\"\nny = 15\nlambda = 15\n[plant]\nkind = \"fmu\"\nu0 = {u0:?}\n[plant.fmu]\nfile = {}\ninput = {}\noutput = {}\n",
        toml::Value::String(file.display().to_string()),
        toml::Value::String(input.name.clone()),
        toml::Value::String(output.name.clone()),
    );
    Ok(Scenario::from_toml_str(
        &text,
        &args.file.display().to_string(),
    )?)
}

/// Entry point of `hil fmu check`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    if !(args.time_scale.is_finite() && args.time_scale > 0.0) {
        bail!(
            "--time-scale {}: must be a positive number",
            args.time_scale
        );
    }
    let sc = scenario(&args)?;
    let period_ns = TimeMode::Scaled(args.time_scale)
        .period_ns(sc.ts)
        .expect("a scaled mode has a period");
    let mut plant = FmuPlant::from_scenario(&sc, None, period_ns, Box::new(MonotonicClock))
        .with_context(|| "the FMU cannot be the plant")?;
    let i = plant.info().clone();
    println!(
        "{}: FMI {}, model {:?}: u -> `{}`, y <- `{}`, {} DoStep of {} s per period of {} s",
        args.file.display(),
        i.fmi_version,
        i.model_name,
        i.input,
        i.output,
        i.steps_per_period,
        i.step_size_s,
        sc.ts
    );
    let u = args.u.unwrap_or(sc.plant.u0);
    let mut first = Vec::new();
    let mut last = None;
    for k in 0..=args.periods {
        match plant.tick(k, u) {
            Ok(m) => {
                if first.len() < 5 {
                    first.push(m.y);
                }
                last = Some(m.y);
            }
            Err(e) => {
                println!("{}: the FMU failed at tick {k}: {e}", args.file.display());
                return Ok(ExitCode::from(1));
            }
        }
    }
    let r = plant.report();
    let s = r.plant_step_us;
    let period_us = period_ns as f64 / 1e3;
    let fits = s.p99 <= period_us;
    println!(
        "{} at ×{}: plant step p99 {:.1} µs of {} (p50 {:.1} µs, max {:.1} µs over {} periods; {} slower than the period); largest time scale at which p99 fits: ×{:.0}",
        if fits { "fits" } else { "does NOT fit" },
        args.time_scale,
        s.p99,
        human_us(period_us),
        s.p50,
        s.max,
        s.count,
        r.steps_slower_than_period,
        sc.ts * 1e6 / s.p99.max(1e-3)
    );
    println!(
        "y with u = {u} held: {}{}",
        first
            .iter()
            .map(|y| format!("{y}"))
            .collect::<Vec<_>>()
            .join(", "),
        last.map(|y| format!(" … y({}) = {y}", args.periods))
            .unwrap_or_default()
    );
    Ok(if fits {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

fn human_us(us: f64) -> String {
    if us >= 1e6 {
        format!("{} s", us / 1e6)
    } else if us >= 1e3 {
        format!("{} ms", us / 1e3)
    } else {
        format!("{us} µs")
    }
}
