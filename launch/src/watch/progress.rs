//! The one live progress line of `hil run` (and so of `hil soak` and `hil identify --live`)
//! and of `hil bench watch` on a terminal ([`hil_common::progress::Line`]): ticks
//! done/expected, elapsed and left, misses and watchdog trips so far, the last y against
//! y_r. Nothing is drawn when stdout is not a terminal. At the end of a run the line is left
//! showing the figures of the run's summary line (`Progress::finish_at`).
//!
//! Its sources cost the loop nothing it would notice: the counters come from the stack's
//! `stats` service (one subscriber, about a sample per second per process), y and y_r from
//! the last row of the monitor's `trajectory.csv`, which the monitor flushes after every
//! batch.

use std::io::{Read, Seek, SeekFrom};
use std::path::{Path, PathBuf};

use hil_common::clock::now_ns;
use hil_common::progress::{Line, Status, stack_message};
use hil_common::services::{ServiceId, StackNames};
use hil_common::transport::missing_services;

use super::live::{LiveSource, WatchSource};
use super::state::{Batch, StackMeta, StackView};

/// The last `t,y_r,y,u,du` row of a trajectory CSV text: (t, y_r, y), `None` before the
/// first complete row.
pub fn last_row(text: &str) -> Option<(f64, f64, f64)> {
    let line = text
        .lines()
        .rev()
        .find(|l| !l.is_empty() && !l.starts_with('t'))?;
    let mut f = line.split(',').map(|v| v.parse::<f64>().ok());
    Some((f.next()??, f.next()??, f.next()??))
}

/// The message part of the line: misses, watchdog trips, y against y_r.
pub fn message(misses: u64, trips: u64, last: Option<(f64, f64, f64)>) -> String {
    stack_message(misses, trips, last.map(|(_, y_r, y)| (y_r, y)))
}

/// The tail (last 4 KiB) of `path`, empty if it cannot be read.
fn tail(path: &Path) -> String {
    let Ok(mut f) = std::fs::File::open(path) else {
        return String::new();
    };
    let len = f.seek(SeekFrom::End(0)).unwrap_or(0);
    let _ = f.seek(SeekFrom::Start(len.saturating_sub(4096)));
    let mut s = String::new();
    let _ = f.read_to_string(&mut s);
    // A tail that starts mid-line loses only that partial line, which is never the last.
    s
}

/// A running progress line of one stack; [`Progress::finish`] (or drop) clears it.
pub struct Progress {
    line: Line,
}

impl Progress {
    /// Start the line `label` (may be empty; `hil identify` names its experiment, `hil
    /// bench watch` its run) for stack `names` running `expected` ticks of `ts_s` seconds,
    /// the monitor writing into `run_dir`; `None` when stdout is not a terminal.
    pub fn start(
        names: &StackNames,
        run_dir: &Path,
        expected: u64,
        ts_s: f64,
        label: &str,
    ) -> Option<Self> {
        let (names, csv) = (names.clone(), run_dir.join("trajectory.csv"));
        let make = move || {
            let mut follow = Follow {
                view: StackView::new(
                    StackMeta {
                        stack: names.stack().into(),
                        ..Default::default()
                    },
                    1,
                ),
                names,
                csv,
                ts_s,
                source: None,
                batch: Batch::default(),
                started: false,
            };
            move || follow.poll()
        };
        let line = Line::start(label, expected, "ticks", make)?;
        Some(Self { line })
    }

    /// Clear the line and stop drawing.
    pub fn finish(self) {
        self.line.finish();
    }

    /// Stop drawing and leave the line showing the run's final figures: `done` ticks (the
    /// report's complete rows) and `message` (what the run's summary line says of them).
    pub fn finish_at(self, done: u64, message: String) {
        self.line.finish_at(Status { done, message });
    }
}

/// What the line of one stack reads, on the line's own thread.
struct Follow {
    names: StackNames,
    csv: PathBuf,
    ts_s: f64,
    source: Option<LiveSource>,
    view: StackView,
    batch: Batch,
    started: bool,
}

impl Follow {
    fn poll(&mut self) -> Option<Status> {
        if !self.started {
            // The line starts once the plant runs, below the start-up messages.
            let plant = [ServiceId::Ready("plant".into())];
            if !missing_services(&self.names, &plant).is_ok_and(|m| m.is_empty()) {
                return None;
            }
            self.started = true;
            self.source =
                LiveSource::open_stats(&self.names, &format!("progress-{}", std::process::id()))
                    .ok();
        }
        if let Some(src) = &mut self.source {
            self.batch.clear();
            if src.drain(&mut self.batch).is_ok() {
                self.view.ingest(&self.batch, now_ns());
            }
        }
        let snap = self.view.snapshot(now_ns());
        let last = last_row(&tail(&self.csv));
        if snap.ended {
            // Let go of the stats service at the end of the run, so the stack can close.
            self.source = None;
        }
        // The trajectory moves every batch, the stats about once a second.
        let k_row = last.map_or(0, |(t, _, _)| (t / self.ts_s).round() as u64 + 1);
        Some(Status {
            done: snap.ticks_done.max(k_row),
            message: message(
                snap.counters.deadline_misses,
                snap.counters.watchdog_trips,
                last,
            ),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_last_row_and_the_message() {
        assert_eq!(last_row("t,y_r,y,u,du\n"), None);
        let text = "t,y_r,y,u,du\n0,1,0,0.1,0.1\n0.3,1,0.18,-1.1,-1.2\n";
        assert_eq!(last_row(text), Some((0.3, 1.0, 0.18)));
        // A row cut by the tail's start or a write in progress is skipped or refused.
        assert_eq!(last_row("3,0.5\n"), None);
        assert_eq!(
            message(4, 1, Some((0.3, 1.0, 0.18))),
            "misses 4 · watchdog trips 1 · y 0.180 vs y_r 1.000"
        );
        assert_eq!(message(0, 0, None), "misses 0 · watchdog trips 0");
    }
}
