//! Failed writes of the run directory, as data: which file, its path, the OS error, how much
//! of it was written; and the room kept free for the report.
//!
//! A write that fails (a full disk, a read-only or removed run directory) does not stop the
//! monitor. The file is given up (nothing more is written to it, so a half-written record is
//! the last thing in it), the failure is noted here, and recording goes on in memory: the
//! counts, the histograms and the indices are complete whatever the disk did. At the end the
//! report is written first, into the room [`Reserve`] kept for it, then the plots.

use hil_common::exit_code;
use serde::{Deserialize, Serialize};
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// Bytes kept free for `report.json` and `report.md` during the run (a report of a run with
/// a few dozen setpoint changes is ~15 KiB; the rest is margin).
pub const REPORT_RESERVE_BYTES: usize = 48 * 1024;

/// File name of the reserve in the run directory (removed before the report is written).
pub const RESERVE_FILE: &str = ".report-reserve";

/// One output file that could not be written (`report.json` `output_errors[]`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct OutputFailure {
    /// The file's name in the run directory (`samples.bin`, `report.json`, ...).
    pub file: String,
    /// Its full path.
    pub path: PathBuf,
    /// The OS error, as the OS words it (`No space left on device (os error 28)`).
    pub error: String,
    /// The failure is a full file system (exit code [`exit_code::OUT_OF_SPACE`]).
    pub out_of_space: bool,
    /// Items (records, rows) handed to the file before it failed, the failed one included.
    pub items_before: u64,
    /// Items not written after the failure (the file was given up).
    pub items_not_written: u64,
}

impl OutputFailure {
    /// `file` (at `path`) failed with `e` after `items_before` items.
    pub fn new(file: &str, path: &Path, e: &io::Error, items_before: u64) -> Self {
        Self {
            file: file.into(),
            path: path.to_path_buf(),
            error: e.to_string(),
            out_of_space: exit_code::is_out_of_space(e),
            items_before,
            items_not_written: 0,
        }
    }

    /// `cannot write PATH: ERROR`, for stderr.
    pub fn message(&self) -> String {
        format!("cannot write {}: {}", self.path.display(), self.error)
    }
}

/// The exit code for these failures: [`exit_code::OUT_OF_SPACE`] if any was a full file
/// system, else [`exit_code::OUTPUT_UNWRITABLE`]; `None` without failures.
pub fn exit_code_of(failures: &[OutputFailure]) -> Option<u8> {
    if failures.is_empty() {
        None
    } else if failures.iter().any(|f| f.out_of_space) {
        Some(exit_code::OUT_OF_SPACE)
    } else {
        Some(exit_code::OUTPUT_UNWRITABLE)
    }
}

/// Room kept on the run directory's file system for the report: a file of
/// [`REPORT_RESERVE_BYTES`] written at the start, removed right before the report is
/// written, so that a disk the bulk records filled still takes the report.
#[derive(Debug)]
pub struct Reserve {
    path: PathBuf,
    held: bool,
}

impl Reserve {
    /// Write the reserve file into `dir`; `Err` if it does not fit (the run goes on without).
    pub fn hold(dir: &Path) -> Result<Self, OutputFailure> {
        let path = dir.join(RESERVE_FILE);
        let write = || -> io::Result<()> {
            let mut f = std::fs::File::create(&path)?;
            f.write_all(&vec![0u8; REPORT_RESERVE_BYTES])?;
            f.sync_all()
        };
        match write() {
            Ok(()) => Ok(Self { path, held: true }),
            Err(e) => {
                let _ = std::fs::remove_file(&path);
                Err(OutputFailure::new(RESERVE_FILE, &path, &e, 0))
            }
        }
    }

    /// Give the room back (remove the file); idempotent.
    pub fn release(&mut self) {
        if self.held {
            let _ = std::fs::remove_file(&self.path);
            self.held = false;
        }
    }
}

impl Drop for Reserve {
    fn drop(&mut self) {
        self.release();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_exit_code_says_out_of_space_first() {
        let p = Path::new("/x/samples.bin");
        let full = OutputFailure::new("samples.bin", p, &io::Error::from_raw_os_error(28), 7);
        let gone = OutputFailure::new("report.md", p, &io::Error::from_raw_os_error(2), 0);
        assert!(full.out_of_space && !gone.out_of_space);
        assert!(
            full.message().contains("/x/samples.bin") && full.message().contains("os error 28")
        );
        assert_eq!(exit_code_of(&[]), None);
        assert_eq!(
            exit_code_of(std::slice::from_ref(&gone)),
            Some(exit_code::OUTPUT_UNWRITABLE)
        );
        assert_eq!(exit_code_of(&[gone, full]), Some(exit_code::OUT_OF_SPACE));
    }

    #[test]
    fn the_reserve_is_removed_when_released() {
        let d = std::env::temp_dir().join(format!("hil-reserve-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let mut r = Reserve::hold(&d).unwrap();
        let len = std::fs::metadata(d.join(RESERVE_FILE)).unwrap().len();
        assert_eq!(len, REPORT_RESERVE_BYTES as u64);
        r.release();
        assert!(!d.join(RESERVE_FILE).exists());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
