//! `hil export`: a run's record in a standard container, for the viewers people already use.
//!
//! ```text
//! hil export RUN_DIR --mcap FILE [--salvage]
//! ```
//!
//! Writes every sample of `RUN_DIR/samples.bin` to FILE as MCAP (one channel per service,
//! JSON messages with JSON Schemas, log time = receive time, publish time = the sample's
//! own stamp; `scenario.toml`, `report.json` and `report.md` attached), so that Foxglove
//! or any MCAP reader plots y, u, y_r and the latencies without a plugin. The layout is
//! documented in `hil_monitor::mcap_export`. A `samples.bin` cut short or corrupted is
//! refused with the byte offset where it breaks (exit 2); `--salvage` exports the records
//! before it and says where it stopped.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::bail;
use hil_monitor::mcap_export::export_run;

/// Arguments of `hil export`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Run directory (holds samples.bin).
    pub run_dir: PathBuf,
    /// Write an MCAP file here.
    #[arg(long, value_name = "FILE")]
    pub mcap: PathBuf,
    /// Export the good records before a break in samples.bin instead of refusing the file.
    #[arg(long)]
    pub salvage: bool,
}

/// Entry point of `hil export`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    if !args.run_dir.is_dir() {
        bail!(
            "run directory `{}`: not a directory (give the directory a `hil run` wrote, which holds samples.bin)",
            args.run_dir.display()
        );
    }
    let s = export_run(&args.run_dir, &args.mcap, args.salvage)?;
    let topics: Vec<String> = s
        .per_topic
        .iter()
        .map(|(t, n)| format!("{t} {n}"))
        .collect();
    println!(
        "hil export: {} messages → {} ({}); attached {}",
        s.messages(),
        args.mcap.display(),
        topics.join(", "),
        if s.attachments.is_empty() {
            "nothing".to_string()
        } else {
            s.attachments.join(", ")
        }
    );
    if let (Some(at), Some(why)) = (s.broken_at, &s.broken_why) {
        eprintln!(
            "hil export: warning: samples.bin breaks at byte {at} ({why}); exported the records before it"
        );
    }
    Ok(ExitCode::SUCCESS)
}
