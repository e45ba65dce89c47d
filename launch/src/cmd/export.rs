//! `hil export`: a run's record in a standard container, for the viewers people already use.
//!
//! ```text
//! hil export RUN_DIR|samples.bin --mcap FILE [--salvage]
//! ```
//!
//! Writes every sample of `RUN_DIR/samples.bin` (or of the `samples.bin` given) to FILE as
//! MCAP (one channel per service, JSON messages with JSON Schemas, log time = receive time,
//! publish time = the sample's own stamp; `scenario.toml`, `report.json` and `report.md` of
//! the record's directory attached), so that Foxglove or any MCAP reader plots y, u, y_r and
//! the latencies without a plugin. The layout is documented in `hil_monitor::mcap_export`.
//! A `samples.bin` cut short or corrupted is refused with the byte offset where it breaks
//! (exit 2); `--salvage` exports the records before it and says where it stopped.

use std::error::Error;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{anyhow, bail};
use hil_monitor::mcap_export::export_record;

/// Arguments of `hil export`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A run directory (its samples.bin) or a samples.bin file.
    pub record: PathBuf,
    /// Write an MCAP file here.
    #[arg(long, value_name = "FILE")]
    pub mcap: PathBuf,
    /// Export the good records before a break in samples.bin instead of refusing the file.
    #[arg(long)]
    pub salvage: bool,
}

/// The `samples.bin` to export and the directory of its attachments: a run directory's
/// own, or the file given and the directory it is in.
fn record_of(path: &Path) -> anyhow::Result<(PathBuf, PathBuf)> {
    if path.is_dir() {
        return Ok((path.join("samples.bin"), path.to_path_buf()));
    }
    if path.is_file() {
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        return Ok((path.to_path_buf(), dir.to_path_buf()));
    }
    bail!(
        "{}: no such file or directory (give a run directory, which holds samples.bin, or a samples.bin file)",
        path.display()
    )
}

/// `e` and each of its causes whose text it does not already carry, joined by `: ` (an
/// error that prints its source would otherwise say it twice under `{:#}`).
fn message(e: &(dyn Error + 'static)) -> String {
    let mut text = e.to_string();
    let mut cause = e.source();
    while let Some(c) = cause {
        let more = c.to_string();
        if !text.contains(&more) {
            text = format!("{text}: {more}");
        }
        cause = c.source();
    }
    text
}

/// Entry point of `hil export`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    let (bin, dir) = record_of(&args.record)?;
    let s =
        export_record(&bin, &dir, &args.mcap, args.salvage).map_err(|e| anyhow!(message(&e)))?;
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
            "hil export: warning: {} breaks at byte {at} ({why}); exported the records before it",
            bin.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, thiserror::Error)]
    #[error("outer: {source}")]
    struct Outer {
        source: Inner,
    }

    #[derive(Debug, thiserror::Error)]
    #[error("inner")]
    struct Inner {
        source: std::io::Error,
    }

    #[test]
    fn each_cause_is_said_once() {
        let e = Outer {
            source: Inner {
                source: std::io::Error::other("disk gone"),
            },
        };
        assert_eq!(message(&e), "outer: inner: disk gone");
    }

    #[test]
    fn a_run_directory_or_a_samples_bin_file_is_a_record() {
        let dir = std::env::temp_dir().join(format!("hil-export-of-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bin = dir.join("samples.bin");
        std::fs::write(&bin, b"").unwrap();
        assert_eq!(record_of(&dir).unwrap(), (bin.clone(), dir.clone()));
        assert_eq!(record_of(&bin).unwrap(), (bin.clone(), dir.clone()));
        let e = record_of(&dir.join("none")).unwrap_err().to_string();
        assert!(e.contains("none: no such file or directory"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
