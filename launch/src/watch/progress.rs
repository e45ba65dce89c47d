//! The one live progress line of `hil run` (and so of `hil soak`) on a terminal: ticks
//! done/expected, elapsed and left, misses and watchdog trips so far, the last y against
//! y_r. Nothing is drawn when stdout is not a terminal.
//!
//! Its sources cost the loop nothing it would notice: the counters come from the stack's
//! `stats` service (one subscriber, about a sample per second per process), y and y_r from
//! the last row of the monitor's `trajectory.csv`, which the monitor flushes after every
//! batch.

use std::io::{IsTerminal, Read, Seek, SeekFrom};
use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use hil_common::clock::now_ns;
use hil_common::services::{ServiceId, StackNames};
use hil_common::transport::missing_services;
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

use super::live::{LiveSource, WatchSource};
use super::state::{Batch, StackMeta, StackView};

/// Redraw interval of the line.
const TICK: Duration = Duration::from_millis(250);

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
    let y = last
        .map(|(_, y_r, y)| format!(" · y {y:.3} vs y_r {y_r:.3}"))
        .unwrap_or_default();
    format!("misses {misses} · watchdog trips {trips}{y}")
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

/// A running progress line; [`Progress::finish`] (or drop) clears it.
pub struct Progress {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Progress {
    /// Start the line for stack `names` running `expected` ticks of `ts_s` seconds, the
    /// monitor writing into `run_dir`; `None` when stdout is not a terminal.
    pub fn start(names: &StackNames, run_dir: &Path, expected: u64, ts_s: f64) -> Option<Self> {
        if !std::io::stdout().is_terminal() {
            return None;
        }
        let stop = Arc::new(AtomicBool::new(false));
        let (names, csv, flag) = (names.clone(), run_dir.join("trajectory.csv"), stop.clone());
        let thread = std::thread::Builder::new()
            .name("progress".into())
            .spawn(move || draw(&names, &csv, expected, ts_s, &flag))
            .ok()?;
        Some(Self {
            stop,
            thread: Some(thread),
        })
    }

    /// Clear the line and stop drawing.
    pub fn finish(mut self) {
        self.halt();
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Progress {
    fn drop(&mut self) {
        self.halt();
    }
}

fn draw(names: &StackNames, csv: &Path, expected: u64, ts_s: f64, stop: &AtomicBool) {
    // The line starts once the plant runs, below the start-up messages.
    let plant = [ServiceId::Ready("plant".into())];
    while !missing_services(names, &plant).map_or(true, |m| m.is_empty()) {
        if stop.load(Ordering::Relaxed) {
            return;
        }
        std::thread::sleep(TICK);
    }
    let bar = ProgressBar::with_draw_target(Some(expected), ProgressDrawTarget::stdout());
    bar.set_style(
        ProgressStyle::with_template(
            "{bar:24} {pos}/{len} ticks · {elapsed} elapsed, {eta} left · {msg}",
        )
        .expect("a valid template")
        .progress_chars("█▌ "),
    );
    let mut source =
        LiveSource::open_stats(names, &format!("progress-{}", std::process::id())).ok();
    let mut view = StackView::new(
        StackMeta {
            stack: names.stack().into(),
            ..Default::default()
        },
        1,
    );
    let mut batch = Batch::default();
    while !stop.load(Ordering::Relaxed) {
        if let Some(src) = &mut source {
            batch.clear();
            if src.drain(&mut batch).is_ok() {
                view.ingest(&batch, now_ns());
            }
        }
        let snap = view.snapshot(now_ns());
        let last = last_row(&tail(csv));
        // The trajectory moves every batch, the stats about once a second.
        let k_row = last.map_or(0, |(t, _, _)| (t / ts_s).round() as u64 + 1);
        bar.set_position(snap.ticks_done.max(k_row).min(expected));
        bar.set_message(message(
            snap.counters.deadline_misses,
            snap.counters.watchdog_trips,
            last,
        ));
        if snap.ended {
            // Let go of the stats service at the end of the run, so the stack can close.
            source = None;
        }
        std::thread::sleep(TICK);
    }
    bar.finish_and_clear();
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
