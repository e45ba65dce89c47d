//! `hil bench plant-step`: the plant's tick cost with the built-in CSTR against the same
//! CSTR packed as an FMU (`hil fmu pack-cstr`), side by side in one process, rounds
//! alternated so that a change of the machine's load touches both alike.
//!
//! Each round ticks a fresh plant `--ticks` times with the same input sequence
//! (u(k) = 0.5 + 0.3 sin(k/50), inside the CSTR's stable region) and records the mean
//! cost per tick; the FMU path includes everything its tick does (SetReal, DoStep, GetReal,
//! the step-cost clock reads and the hang guard's two stores).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use anyhow::{Context, bail};
use hil_common::Scenario;
use hil_common::clock::MonotonicClock;
use hil_plant::fmu::FmuPlant;
use hil_plant::{Emulator, PlantBackend};

/// Arguments of `hil bench plant-step`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The CSTR FMU (`hil fmu pack-cstr --out FILE`).
    #[arg(long)]
    pub fmu: PathBuf,
    /// Ticks per round.
    #[arg(long, default_value_t = 200_000, value_parser = clap::value_parser!(u64).range(1..=100_000_000))]
    pub ticks: u64,
    /// Rounds of each plant, alternated.
    #[arg(long, default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub rounds: u32,
}

fn input(k: u64) -> f64 {
    0.5 + 0.3 * (k as f64 / 50.0).sin()
}

fn round<P: PlantBackend>(mut p: P, ticks: u64) -> anyhow::Result<f64> {
    let t0 = Instant::now();
    let mut y = 0.0;
    for k in 0..ticks {
        y += p.tick(k, input(k)).context("the plant diverged")?.y;
    }
    let ns = t0.elapsed().as_nanos() as f64 / ticks as f64;
    std::hint::black_box(y);
    Ok(ns)
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Entry point of `hil bench plant-step`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    let text = |kind: &str| {
        format!(
            "samples = {}\n[controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10\n[plant]\n{kind}",
            args.ticks
        )
    };
    let builtin = Scenario::from_toml_str(&text("kind = \"cstr\"\n"), "built-in")?;
    let file = std::path::absolute(&args.fmu)?;
    let fmu_sc = Scenario::from_toml_str(
        &text(&format!(
            "kind = \"fmu\"\n[plant.fmu]\nfile = {}\ninput = \"u\"\noutput = \"y\"\n",
            toml::Value::String(file.display().to_string())
        )),
        &args.fmu.display().to_string(),
    )?;
    let (mut e, mut f) = (Vec::new(), Vec::new());
    for _ in 0..args.rounds {
        e.push(round(Emulator::from_scenario(&builtin), args.ticks)?);
        let plant = FmuPlant::from_scenario(&fmu_sc, None, 0, Box::new(MonotonicClock))?;
        if plant.info().model_identifier != "hil_cstr" {
            bail!(
                "{}: not the CSTR FMU of hil fmu pack-cstr",
                args.fmu.display()
            );
        }
        f.push(round(plant, args.ticks)?);
    }
    let (emin, fmin) = (
        e.iter().copied().fold(f64::INFINITY, f64::min),
        f.iter().copied().fold(f64::INFINITY, f64::min),
    );
    let (emed, fmed) = (median(&mut e), median(&mut f));
    println!(
        "plant tick, ns ({} rounds of {} ticks, alternated):\n  built-in CSTR  min {emin:.1}  median {emed:.1}\n  CSTR FMU       min {fmin:.1}  median {fmed:.1}\n  FMU / built-in: {:.2}× (median), {:.2}× (min); the FMU adds {:.1} ns per tick (median)",
        args.rounds,
        args.ticks,
        fmed / emed,
        fmin / emin,
        fmed - emed
    );
    Ok(ExitCode::SUCCESS)
}
