//! One monitored run on disk: the recorder plus every output file of the run directory.
//!
//! While the run goes: `samples.bin` gets every record and `trajectory.csv` every completed
//! row, flushed after each batch ([`Session::flush`]). At the end ([`Session::finish`]):
//! `report.json`, `report.md`, `trajectory.svg` and `latency.svg`.

use crate::csv::TrajectoryCsv;
use crate::error::MonitorError;
use crate::plot::{LatencySeries, plot_latency, plot_trajectory};
use crate::record::{Record, RecordWriter, Sample};
use crate::recorder::{Recorder, RecorderConfig};
use crate::report::{EndReason, Report, RunMeta};
use hil_common::histogram::Unit;
use std::fs::File;
use std::io::BufWriter;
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

/// A run being recorded into a directory.
#[derive(Debug)]
pub struct Session {
    dir: PathBuf,
    meta: RunMeta,
    rec: Recorder,
    csv: TrajectoryCsv<BufWriter<File>>,
    bin: RecordWriter<BufWriter<File>>,
    started: SystemTime,
}

impl Session {
    /// Create `dir` (and parents) and start `trajectory.csv` and `samples.bin` in it.
    pub fn create(dir: &Path, meta: RunMeta, cfg: RecorderConfig) -> Result<Self, MonitorError> {
        std::fs::create_dir_all(dir).map_err(|source| MonitorError::Create {
            path: dir.to_path_buf(),
            source,
        })?;
        let csv_path = dir.join(files::TRAJECTORY_CSV);
        let csv = TrajectoryCsv::create(&csv_path).map_err(|source| MonitorError::Create {
            path: csv_path,
            source,
        })?;
        let bin = RecordWriter::create(&dir.join(files::SAMPLES_BIN))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            meta,
            rec: Recorder::new(cfg),
            csv,
            bin,
            started: SystemTime::now(),
        })
    }

    /// Record one received sample: append it to `samples.bin`, feed the recorder, append the
    /// rows it completed to `trajectory.csv` (buffered until [`Self::flush`]).
    pub fn record(&mut self, r: &Record) -> Result<(), MonitorError> {
        self.bin.write(r)?;
        match &r.sample {
            Sample::Sensor(s) => self.rec.on_sensor(s),
            Sample::Command(c) => self.rec.on_command(c),
            Sample::Setpoint(s) => self.rec.on_setpoint(s),
            Sample::Stats(s) => self.rec.on_stats(s),
        }
        for row in self.rec.take_rows() {
            self.csv.push(&row).map_err(|source| MonitorError::Write {
                path: self.dir.join(files::TRAJECTORY_CSV),
                source,
            })?;
        }
        Ok(())
    }

    /// Push buffered rows and records to their files.
    pub fn flush(&mut self) -> Result<(), MonitorError> {
        self.csv.flush().map_err(|source| MonitorError::Write {
            path: self.dir.join(files::TRAJECTORY_CSV),
            source,
        })?;
        self.bin.flush()?;
        Ok(())
    }

    /// What was recorded so far.
    pub fn recorder(&self) -> &Recorder {
        &self.rec
    }

    /// The run directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Flush the streams and write the report and the plots. Every file is attempted even if
    /// an earlier one fails; the first error is returned after all were tried.
    pub fn finish(mut self, end: EndReason, error: Option<String>) -> Result<Report, MonitorError> {
        let mut first_err: Option<MonitorError> = self.flush().err();
        let report = Report::new(
            &self.meta,
            &self.rec,
            end,
            error,
            self.started,
            SystemTime::now(),
        );
        let mut keep = |r: Result<(), MonitorError>| {
            if let Err(e) = r {
                first_err.get_or_insert(e);
            }
        };
        keep(
            report
                .to_json()
                .map_err(MonitorError::from)
                .and_then(|j| self.write(files::REPORT_JSON, j + "\n")),
        );
        keep(self.write(files::REPORT_MD, report.to_markdown()));
        let title = format!(
            "{}: {}, {}",
            self.meta.scenario,
            self.meta.law,
            self.meta.time_mode.label(self.meta.ts_s)
        );
        keep(
            plot_trajectory(
                self.rec.plot_rows(),
                &self.dir.join(files::TRAJECTORY_SVG),
                &title,
            )
            .map_err(MonitorError::from),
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
        keep(
            plot_latency(
                &series,
                &self.dir.join(files::LATENCY_SVG),
                &format!("{title}: latency"),
            )
            .map_err(MonitorError::from),
        );
        match first_err {
            Some(e) => Err(e),
            None => Ok(report),
        }
    }

    fn write(&self, name: &str, text: String) -> Result<(), MonitorError> {
        let path = self.dir.join(name);
        std::fs::write(&path, text).map_err(|source| MonitorError::Write { path, source })
    }
}
