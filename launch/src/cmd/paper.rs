//! `hil paper`: regenerate the paper's reproducible tables and figures.
//!
//! ```text
//! hil paper --out DIR [--seeds 5]
//! ```
//!
//! Writes `DIR/paper.md`, the SVGs (trajectories of Figs 3-5 for UHPC and GPC, the
//! sensitivity functions of Fig 6 per tuning, Figs 7-11 overlaid, the static curve, the
//! identification's validation) and a self-contained `DIR/paper.html` (figures inlined):
//! Table 3 (printed, with the paper's convention, true), Table 4 (printed counts and times,
//! ours as written and effective, one iteration measured on this machine), Table 2 over
//! `--seeds` noise seeds, the identification next to the paper's A, B, C and R², and the
//! list of the project's departures from the paper. Everything but the measured times is
//! deterministic. The work is in `hil_launch::paper`.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, bail};
use hil_launch::paper::{render, tables};

/// Most noise seeds for Table 2.
pub const MAX_SEEDS: u64 = 100;

/// Arguments of `hil paper`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Output directory (created if missing).
    #[arg(long)]
    pub out: PathBuf,
    /// Noise seeds of Table 2 (1..=N).
    #[arg(long, default_value_t = 5)]
    pub seeds: u64,
}

/// Entry point of `hil paper`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    if !(1..=MAX_SEEDS).contains(&args.seeds) {
        bail!(
            "--seeds {}: must be a whole number in 1..={MAX_SEEDS}",
            args.seeds
        );
    }
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("{}: cannot create", args.out.display()))?;
    let t3 = tables::table_3();
    let t4 = tables::table_4();
    let measured = tables::measure_iterations(20_000);
    let seeds: Vec<u64> = (1..=args.seeds).collect();
    let t2 = tables::table_2(
        &render::scenario("fig5-gpc.toml")?,
        &render::scenario("fig5.toml")?,
        &seeds,
    )?;
    render::figures(&args.out)?;
    let extras = render::extra_figures(&args.out)?;
    let md = render::markdown(&t3, &t4, &measured, &t2, &extras);
    std::fs::write(args.out.join("paper.md"), &md)?;
    std::fs::write(args.out.join("paper.html"), render::html(&md, &args.out)?)?;
    println!(
        "hil paper: {} (Tables 2-4, the identification, {} figures, paper.html)",
        args.out.join("paper.md").display(),
        render::all_figure_files().len()
    );
    Ok(ExitCode::SUCCESS)
}
