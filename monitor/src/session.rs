//! One monitored run on disk: the recorder plus every output file of the run directory.
//!
//! While the run goes: `samples.bin` gets every record and `trajectory.csv` every completed
//! row, flushed after each batch ([`Session::flush`]). At the end ([`Session::finish`]):
//! `report.json`, `report.md`, `trajectory.svg` and `latency.svg`, in that order.
//!
//! No failed write stops the recording (see [`crate::output`]): the file is given up, the
//! failure (path, OS error, items written and not) goes to stderr once and into the report's
//! `output_errors`, and the recorder keeps counting in memory. The report is written into the
//! room a [`Reserve`] kept free for it.

use crate::csv::TrajectoryCsv;
use crate::error::MonitorError;
use crate::output::{OutputFailure, Reserve};
use crate::plot::{LatencySeries, plot_latency, plot_trajectory};
use crate::record::{Record, RecordWriter, Sample};
use crate::recorder::{Recorder, RecorderConfig};
use crate::report::{EndReason, Report, RunMeta};
use hil_common::histogram::Unit;
use std::fs::File;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};
use std::time::SystemTime;

/// File names inside the run directory.
pub mod files {
    /// The trajectory, one row per complete tick.
    pub const TRAJECTORY_CSV: &str = "trajectory.csv";
    /// Every sample received, length-delimited bincode records.
    pub const SAMPLES_BIN: &str = "samples.bin";
    /// The report as JSON.
    pub const REPORT_JSON: &str = "report.json";
    /// The report as Markdown.
    pub const REPORT_MD: &str = "report.md";
    /// y, y_r and u against t.
    pub const TRAJECTORY_SVG: &str = "trajectory.svg";
    /// Latency distributions.
    pub const LATENCY_SVG: &str = "latency.svg";
}

/// Bins of the latency histograms in `latency.svg`.
const LATENCY_BINS: usize = 60;

/// One streamed output file: written until its first failure, then given up.
#[derive(Debug)]
struct Stream<W> {
    file: &'static str,
    path: PathBuf,
    w: Option<W>,
    items: u64,
    failure: Option<OutputFailure>,
}

impl<W> Stream<W> {
    /// Open `file` in `dir` with `open`; a failure gives the stream up from the start.
    fn open(dir: &Path, file: &'static str, open: impl FnOnce(&Path) -> io::Result<W>) -> Self {
        let path = dir.join(file);
        let (w, failure) = match open(&path) {
            Ok(w) => (Some(w), None),
            Err(e) => (None, Some(OutputFailure::new(file, &path, &e, 0))),
        };
        let s = Self {
            file,
            path,
            w,
            items: 0,
            failure,
        };
        s.say_failure();
        s
    }

    /// Hand one item to the file (`op`), or count it as not written once the file failed.
    fn put(&mut self, op: impl FnOnce(&mut W) -> io::Result<()>) {
        self.items += 1;
        match &mut self.w {
            Some(w) => {
                if let Err(e) = op(w) {
                    self.fail(&e);
                }
            }
            None => {
                if let Some(f) = &mut self.failure {
                    f.items_not_written += 1;
                }
            }
        }
    }

    /// Push the buffered bytes (`op`); a failure gives the file up.
    fn flush(&mut self, op: impl FnOnce(&mut W) -> io::Result<()>) {
        if let Some(w) = &mut self.w
            && let Err(e) = op(w)
        {
            self.fail(&e);
        }
    }

    fn fail(&mut self, e: &io::Error) {
        // Dropping the writer closes the file; its buffer's last attempt may fail silently.
        self.w = None;
        self.failure = Some(OutputFailure::new(self.file, &self.path, e, self.items));
        self.say_failure();
    }

    fn say_failure(&self) {
        if let Some(f) = &self.failure {
            crate::say::err(&format!(
                "hil-monitor: {}; no more is written to it, recording goes on in memory",
                f.message()
            ));
        }
    }
}

fn record_io(e: crate::record::RecordError) -> io::Error {
    match e {
        crate::record::RecordError::Io(e) => e,
        other => io::Error::other(other.to_string()),
    }
}

/// A run being recorded into a directory.
#[derive(Debug)]
pub struct Session {
    dir: PathBuf,
    meta: RunMeta,
    rec: Recorder,
    csv: Stream<TrajectoryCsv<BufWriter<File>>>,
    bin: Stream<RecordWriter<BufWriter<File>>>,
    reserve: Option<Reserve>,
    /// Failures that are not a stream's (the reserve, the report, the plots).
    other_failures: Vec<OutputFailure>,
    started: SystemTime,
}

impl Session {
    /// Create `dir` (and parents), keep room for the report, and start `trajectory.csv` and
    /// `samples.bin` in it. Only a directory that cannot be created is an error; a file that
    /// cannot be created is given up like one that fails later.
    pub fn create(dir: &Path, meta: RunMeta, cfg: RecorderConfig) -> Result<Self, MonitorError> {
        std::fs::create_dir_all(dir).map_err(|source| MonitorError::Create {
            path: dir.to_path_buf(),
            source,
        })?;
        let mut other_failures = Vec::new();
        let reserve = match Reserve::hold(dir) {
            Ok(r) => Some(r),
            Err(f) => {
                crate::say::err(&format!(
                    "hil-monitor: {}; no room is kept for the report",
                    f.message()
                ));
                other_failures.push(f);
                None
            }
        };
        let csv = Stream::open(dir, files::TRAJECTORY_CSV, TrajectoryCsv::create);
        let bin = Stream::open(dir, files::SAMPLES_BIN, |p| {
            RecordWriter::create(p).map_err(record_io)
        });
        Ok(Self {
            dir: dir.to_path_buf(),
            meta,
            rec: Recorder::new(cfg),
            csv,
            bin,
            reserve,
            other_failures,
            started: SystemTime::now(),
        })
    }

    /// Record one received sample: append it to `samples.bin`, feed the recorder, append the
    /// rows it completed to `trajectory.csv` (buffered until [`Self::flush`]). A file that
    /// fails is given up; the recorder takes the sample in any case.
    pub fn record(&mut self, r: &Record) {
        self.bin.put(|w| w.write(r).map_err(record_io));
        match &r.sample {
            Sample::Sensor(s) => self.rec.on_sensor(s),
            Sample::Command(c) => self.rec.on_command(c),
            Sample::Setpoint(s) => self.rec.on_setpoint(s),
            Sample::Stats(s) => self.rec.on_stats(s),
        }
        for row in self.rec.take_rows() {
            self.csv.put(|w| w.push(&row));
        }
    }

    /// Push buffered rows and records to their files.
    pub fn flush(&mut self) {
        self.csv.flush(|w| w.flush());
        self.bin.flush(|w| w.flush().map_err(record_io));
    }

    /// What was recorded so far.
    pub fn recorder(&self) -> &Recorder {
        &self.rec
    }

    /// The run directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Every output failure so far: the reserve's, `trajectory.csv`'s, `samples.bin`'s.
    pub fn output_failures(&self) -> Vec<OutputFailure> {
        let mut v = self.other_failures.clone();
        v.extend(self.csv.failure.clone());
        v.extend(self.bin.failure.clone());
        v
    }

    /// Flush and close the streams, then write the report (`report.json`, `report.md`,
    /// into the reserved room) and the plots. Every file is attempted whatever failed
    /// before; the report lists the failures (`output_errors`) and is rewritten at the end
    /// if a plot failed after it.
    pub fn finish(mut self, end: EndReason, error: Option<String>) -> Report {
        self.flush();
        self.csv.w = None;
        self.bin.w = None;
        if let Some(r) = &mut self.reserve {
            r.release();
        }
        let mut report = Report::new(
            &self.meta,
            &self.rec,
            end,
            error,
            self.started,
            SystemTime::now(),
        );
        report.output_errors = self.output_failures();
        self.write_report(&mut report);
        let written = report.output_errors.len();
        self.write_plots(&mut report);
        if report.output_errors.len() > written {
            // The report on disk misses the plots' failures: replace it (the failed plots
            // were removed, so there is room for it again).
            let mut again = report.clone();
            self.write_report(&mut again);
            report = again;
        }
        report
    }

    /// `report.json` then `report.md`; a failure is added to `report.output_errors`.
    fn write_report(&self, report: &mut Report) {
        let json = report.to_json().map(|j| j + "\n").map_err(io::Error::other);
        let r = json.and_then(|j| self.write(files::REPORT_JSON, j));
        self.note(report, files::REPORT_JSON, r);
        let md = report.to_markdown();
        let r = self.write(files::REPORT_MD, md);
        self.note(report, files::REPORT_MD, r);
    }

    fn write_plots(&self, report: &mut Report) {
        let title = format!(
            "{}: {}, {}",
            self.meta.scenario,
            self.meta.law,
            self.meta.time_mode.label(self.meta.ts_s)
        );
        let r = plot_trajectory(
            self.rec.plot_rows(),
            &self.dir.join(files::TRAJECTORY_SVG),
            &title,
        );
        self.note(
            report,
            files::TRAJECTORY_SVG,
            r.map_err(|e| self.plot_io(e)),
        );
        let l = self.rec.latencies();
        let series = [
            LatencySeries::from_histogram(
                "sensor to command",
                &l.sensor_to_command,
                Unit::Us,
                LATENCY_BINS,
            ),
            LatencySeries::from_histogram(
                "tick lateness",
                &l.tick_lateness,
                Unit::Us,
                LATENCY_BINS,
            ),
            LatencySeries::from_histogram(
                "command latency at plant",
                &l.command_latency,
                Unit::Us,
                LATENCY_BINS,
            ),
        ];
        let r = plot_latency(
            &series,
            &self.dir.join(files::LATENCY_SVG),
            &format!("{title}: latency"),
        );
        self.note(report, files::LATENCY_SVG, r.map_err(|e| self.plot_io(e)));
    }

    /// The OS error of a failed plot (its partial file removed), or plotters' message.
    fn plot_io(&self, e: crate::plot::PlotError) -> io::Error {
        match e.os_error {
            Some(os) => {
                let _ = std::fs::remove_file(&e.path);
                os
            }
            None => io::Error::other(e.message),
        }
    }

    fn note(&self, report: &mut Report, file: &str, r: io::Result<()>) {
        if let Err(e) = r {
            let f = OutputFailure::new(file, &self.dir.join(file), &e, 0);
            crate::say::err(&format!("hil-monitor: {}", f.message()));
            report.output_errors.push(f);
        }
    }

    /// Write a whole file; one that cannot be written whole is removed (a cut report or
    /// SVG would mislead, and its bytes are better used by the next file).
    fn write(&self, name: &str, text: String) -> io::Result<()> {
        let path = self.dir.join(name);
        std::fs::write(&path, text).inspect_err(|_| {
            let _ = std::fs::remove_file(&path);
        })
    }
}
