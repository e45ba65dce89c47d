//! `hil simulate`: run a scenario offline and write its trajectory and indices.
//!
//! Exit code 0 when the run completed, 1 when the plant diverged (the files then hold the
//! run up to the divergence), 2 for bad input.

use anyhow::{Context, Result};
use hil_common::scenario::LawKind;
use hil_common::{Scenario, trajectory};
use hil_launch::offline_sim::simulate;
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;

/// Arguments of `hil simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Override the scenario's law.
    #[arg(long, value_parser = super::design::parse_law)]
    pub law: Option<LawKind>,
    /// Override Ny, samples.
    #[arg(long)]
    pub ny: Option<usize>,
    /// Override Nu, samples.
    #[arg(long)]
    pub nu: Option<usize>,
    /// Override λ.
    #[arg(long, allow_negative_numbers = true)]
    pub lambda: Option<f64>,
    /// Output directory (created): trajectory.csv, indices.json, trajectory.svg.
    #[arg(long)]
    pub out: PathBuf,
}

/// Entry point of `hil simulate`.
pub fn main(args: Args) -> Result<ExitCode> {
    let mut sc = Scenario::from_file(&args.scenario)?;
    for w in sc.setpoint_warnings() {
        eprintln!("hil simulate: warning: {}: {w}", args.scenario.display());
    }
    if let Some(l) = args.law {
        sc.controller.law = l;
    }
    if args.ny.is_some() {
        sc.controller.ny = args.ny;
    }
    if args.nu.is_some() {
        sc.controller.nu = args.nu;
    }
    if let Some(l) = args.lambda {
        sc.controller.lambda = l;
    }
    sc.validate("command line")?;
    let res = simulate(&sc).map_err(|e| anyhow::anyhow!("{}: {e}", args.scenario.display()))?;
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create", args.out.display()))?;
    let path = args.out.join("trajectory.csv");
    let mut w = std::io::BufWriter::new(
        std::fs::File::create(&path).with_context(|| format!("{}", path.display()))?,
    );
    trajectory::write_csv(&mut w, &res.rows)?;
    w.flush()?;
    let title = format!("{} — {}", sc.name, sc.controller.law.as_str());
    hil_monitor::plot::plot_trajectory(&res.rows, &args.out.join("trajectory.svg"), &title)?;
    let ipath = args.out.join("indices.json");
    std::fs::write(
        &ipath,
        serde_json::to_string_pretty(&res.indices_file())? + "\n",
    )?;
    let c = &sc.controller;
    let tuning = match c.law {
        LawKind::Uhpc | LawKind::Gpc => format!("Ny={} λ={}", c.ny.unwrap_or(0), c.lambda),
        LawKind::Gmv => format!("λ={}", c.lambda),
        LawKind::Mv => String::new(),
        LawKind::Pid => {
            let model = hil_controller::Carma::from_spec(&sc.model)
                .map_err(|e| anyhow::anyhow!("{}: model: {e}", args.scenario.display()))?;
            let law = hil_controller::design::design(&model, c, sc.ts)
                .map_err(|e| anyhow::anyhow!("{}: {e}", args.scenario.display()))?;
            let g = law.pid.expect("a PID design carries its gains");
            format!("Kp={:.4} Ki={:.4} Kd={:.4}", g.kp, g.ki, g.kd)
        }
    };
    let i = &res.indices;
    let (status, code) = match (&res.diverged_at_s, &res.diverged_reason) {
        (Some(t), Some(why)) => (
            format!("diverged at t = {t:.1} s ({why})"),
            ExitCode::from(1),
        ),
        _ => ("completed".into(), ExitCode::SUCCESS),
    };
    println!(
        "{}: {} {} — {} samples, {status}; ISE={:.4} IAE={:.4} ISU={:.4} TVC={:.4} → {}",
        sc.name,
        c.law.as_str(),
        tuning,
        res.rows.len(),
        i.ise,
        i.iae,
        i.isu,
        i.tvc,
        args.out.display()
    );
    // A diverged run wrote its files (up to the divergence) but did not do what was asked.
    Ok(code)
}
