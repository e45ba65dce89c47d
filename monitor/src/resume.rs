//! A monitor restarted on its own run directory (`hil-monitor --resume`): which run
//! `samples.bin` records, the checks before it is continued, and what each restart found.
//!
//! A monitor that creates `samples.bin` writes `samples.json` beside it ([`RecordOrigin`]):
//! the stack, the scenario file's text and the start time. A monitor started with
//! `--resume` on the same directory continues the record only if both match its own (else
//! [`ResumeError::OtherRun`], exit 2, nothing touched). It reads every whole record back
//! through a fresh recorder, so counts, lost ranges, histograms, indices and
//! `trajectory.csv` are rebuilt from the file and the final report covers the whole run; a
//! record cut by the SIGKILL in mid-write is cut off at its offset (said on stderr and in
//! [`Resume`]), and new records are appended after the last whole one. The services'
//! history (`hil_common::services::monitor_history`, 2 s and a batch at the run's period)
//! hands the new subscriber what was published while no monitor ran, and before it what
//! the killed monitor had recorded already, which is dropped and counted
//! ([`Resume::duplicates`], [`crate::already_recorded`]). Only an outage longer than the
//! history shows as a sequence gap (`lost_ranges`).

use crate::record::RecordError;
use serde::{Deserialize, Serialize};
use std::io;
use std::path::{Path, PathBuf};

/// File name of the record's origin, beside `samples.bin`.
pub const SAMPLES_JSON: &str = "samples.json";

/// Which run `samples.bin` records (`samples.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RecordOrigin {
    /// The stack name.
    pub stack: String,
    /// The text of the scenario file the monitor read.
    pub scenario: String,
    /// When the first monitor of the run started, ns since the Unix epoch.
    pub started_unix_ns: u64,
    /// Every restart that continued the record, in order.
    #[serde(default)]
    pub resumes: Vec<Resume>,
}

/// One restart of the monitor on the record (`report.json` `resumes[]`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Resume {
    /// When the restarted monitor opened the record, CLOCK_MONOTONIC ns.
    pub t_ns: u64,
    /// Whole records found in `samples.bin` and kept.
    pub records: u64,
    /// Offset of a record cut short at the end of the file (a writer killed in mid-write),
    /// bytes; none when the file ended on a whole record.
    pub truncated_at: Option<u64>,
    /// Bytes of that partial record, removed.
    pub truncated_bytes: u64,
    /// Samples (sensor, command, stats) received again after the restart (the services'
    /// history) and dropped, since the record already held them.
    pub duplicates: u64,
}

/// Why a record could not be resumed. The monitor exits 2 and leaves the files as they are.
#[derive(Debug, thiserror::Error)]
pub enum ResumeError {
    /// `samples.json` is missing or unreadable: nothing says which run the record is.
    #[error(
        "{path}: cannot read ({source}): nothing says which run samples.bin records; not resumed"
    )]
    Origin {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: io::Error,
    },
    /// `samples.json` is not a record origin.
    #[error("{path}: not a record origin ({reason}); not resumed")]
    BadOrigin {
        /// The file.
        path: PathBuf,
        /// What serde said.
        reason: String,
    },
    /// The record is another run's: a field differs from this monitor's.
    #[error(
        "{path}: field `{field}` = {found:?}, this monitor's is {expected:?}: samples.bin records another run; not resumed (start without --resume to record anew)"
    )]
    OtherRun {
        /// `samples.json`.
        path: PathBuf,
        /// `stack` or `scenario`.
        field: &'static str,
        /// The value in the file (the scenario's first line for `scenario`).
        found: String,
        /// This monitor's.
        expected: String,
    },
    /// `samples.bin` is not a record, or holds a corrupt record before its end (only a
    /// partial last record, what a kill leaves, is cut off and resumed after).
    #[error("{path}: {source}; not resumed, the file is left as it is")]
    Unreadable {
        /// `samples.bin`.
        path: PathBuf,
        /// What the reader found.
        source: RecordError,
    },
}

impl RecordOrigin {
    /// The origin of a record of `stack` running the scenario text `scenario`, started now.
    pub fn new(stack: &str, scenario: &str) -> Self {
        let started_unix_ns = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map_or(0, |d| d.as_nanos() as u64);
        Self {
            stack: stack.into(),
            scenario: scenario.into(),
            started_unix_ns,
            resumes: Vec::new(),
        }
    }

    /// The start as a `SystemTime`.
    pub fn started(&self) -> std::time::SystemTime {
        std::time::UNIX_EPOCH + std::time::Duration::from_nanos(self.started_unix_ns)
    }

    /// Read `dir/samples.json`.
    pub fn read(dir: &Path) -> Result<Self, ResumeError> {
        let path = dir.join(SAMPLES_JSON);
        let text = std::fs::read_to_string(&path).map_err(|source| ResumeError::Origin {
            path: path.clone(),
            source,
        })?;
        serde_json::from_str(&text).map_err(|e| ResumeError::BadOrigin {
            path,
            reason: e.to_string(),
        })
    }

    /// Write `dir/samples.json` (a temporary file renamed over it: never half written).
    pub fn write(&self, dir: &Path) -> io::Result<()> {
        let tmp = dir.join(format!(".{SAMPLES_JSON}.tmp"));
        let json = serde_json::to_string_pretty(self).map_err(io::Error::other)? + "\n";
        std::fs::write(&tmp, json)?;
        std::fs::rename(&tmp, dir.join(SAMPLES_JSON))
    }

    /// Refuse a record of another run than `mine` (stack, then scenario text).
    pub fn check_same_run(&self, mine: &RecordOrigin, dir: &Path) -> Result<(), ResumeError> {
        let other = |field, found: &str, expected: &str| ResumeError::OtherRun {
            path: dir.join(SAMPLES_JSON),
            field,
            found: found.into(),
            expected: expected.into(),
        };
        if self.stack != mine.stack {
            return Err(other("stack", &self.stack, &mine.stack));
        }
        if self.scenario != mine.scenario {
            let first_difference = |a: &str, b: &str| -> (String, String) {
                for (x, y) in a.lines().zip(b.lines()) {
                    if x != y {
                        return (x.into(), y.into());
                    }
                }
                (
                    format!("{} lines", a.lines().count()),
                    format!("{} lines", b.lines().count()),
                )
            };
            let (found, expected) = first_difference(&self.scenario, &mine.scenario);
            return Err(other("scenario", &found, &expected));
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn another_stack_or_scenario_is_refused_with_the_field_and_values() {
        let dir = std::env::temp_dir().join(format!("hil-resume-origin-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mine = RecordOrigin::new("demo", "name = \"a\"\nsamples = 10\n");
        mine.write(&dir).unwrap();
        let back = RecordOrigin::read(&dir).unwrap();
        assert_eq!(back, mine);
        back.check_same_run(&mine, &dir).unwrap();
        let e = back
            .check_same_run(&RecordOrigin::new("other", &mine.scenario), &dir)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("field `stack` = \"demo\", this monitor's is \"other\""),
            "{e}"
        );
        let e = back
            .check_same_run(
                &RecordOrigin::new("demo", "name = \"a\"\nsamples = 20\n"),
                &dir,
            )
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`scenario` = \"samples = 10\", this monitor's is \"samples = 20\""),
            "{e}"
        );
        std::fs::write(dir.join(SAMPLES_JSON), "{}").unwrap();
        assert!(matches!(
            RecordOrigin::read(&dir),
            Err(ResumeError::BadOrigin { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
        assert!(matches!(
            RecordOrigin::read(&dir),
            Err(ResumeError::Origin { .. })
        ));
    }
}
