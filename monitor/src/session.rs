//! One monitored run on disk: the recorder plus every output file of the run directory.
//!
//! While the run goes: `samples.bin` gets every record and `trajectory.csv` every completed
//! row, flushed after each batch ([`Session::flush`]); `samples.json` says which run the
//! record is ([`Session::start`]), so that a restarted monitor can continue it
//! ([`Session::resume`], see [`crate::resume`]). With [`Session::with_mcap`]
//! (`[monitor] record = ["bin", "mcap"]`) `samples.mcap` gets every record too, in the layout
//! of `hil export` ([`crate::mcap_export::McapSink`]), its chunk closed and pushed to the file
//! at the first flush after [`MCAP_CHUNK_INTERVAL`] (so a killed monitor loses at most that
//! much of it; `samples.bin` has everything; a resumed monitor writes `samples.mcap` anew
//! from `samples.bin` and goes on live). At the end ([`Session::finish`]):
//! `report.json`, `report.md`, then the MCAP's attachments (the report among them) and
//! summary, then `trajectory.svg` and `latency.svg`.
//!
//! No failed write stops the recording (see [`crate::output`]): the file is given up, the
//! failure (path, OS error, items written and not) goes to stderr once and into the report's
//! `output_errors`, and the recorder keeps counting in memory. The report is written into the
//! room a [`Reserve`] kept free for it.

use crate::already_recorded::AlreadyRecorded;
use crate::csv::TrajectoryCsv;
use crate::error::MonitorError;
use crate::mcap_export::McapSink;
use crate::output::{OutputFailure, Reserve};
use crate::plot::{LatencySeries, plot_latency, plot_trajectory};
use crate::record::{Record, RecordError, RecordReader, RecordWriter, Sample};
use crate::recorder::{Recorder, RecorderConfig};
use crate::report::{EndReason, Report, RunMeta};
use crate::resume::{RecordOrigin, Resume, ResumeError};
use hil_common::histogram::Unit;
use std::fs::File;
use std::io::{self, BufWriter};
use std::path::{Path, PathBuf};
use std::time::{Instant, SystemTime};

/// File names inside the run directory.
pub mod files {
    /// The trajectory, one row per complete tick.
    pub const TRAJECTORY_CSV: &str = "trajectory.csv";
    /// Every sample received, length-delimited bincode records.
    pub const SAMPLES_BIN: &str = "samples.bin";
    /// Every sample received as MCAP (`[monitor] record = ["bin", "mcap"]`).
    pub const SAMPLES_MCAP: &str = "samples.mcap";
    /// The report as JSON.
    pub const REPORT_JSON: &str = "report.json";
    /// The report as Markdown.
    pub const REPORT_MD: &str = "report.md";
    /// Which run `samples.bin` records (see [`crate::resume`]).
    pub const SAMPLES_JSON: &str = crate::resume::SAMPLES_JSON;
    /// y, y_r and u against t.
    pub const TRAJECTORY_SVG: &str = "trajectory.svg";
    /// Latency distributions.
    pub const LATENCY_SVG: &str = "latency.svg";
}

/// Bins of the latency histograms in `latency.svg`.
const LATENCY_BINS: usize = 60;

/// Wall-clock time after which a flush also closes the MCAP chunk (a chunk is otherwise
/// closed when it reaches 1 MiB).
pub const MCAP_CHUNK_INTERVAL: std::time::Duration = std::time::Duration::from_secs(1);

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

fn mcap_io(e: mcap::McapError) -> io::Error {
    match e {
        mcap::McapError::Io(e) => e,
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
    mcap: Option<Stream<McapSink<BufWriter<File>>>>,
    mcap_chunk_started: Instant,
    reserve: Option<Reserve>,
    /// Failures that are not a stream's (the reserve, the report, the plots).
    other_failures: Vec<OutputFailure>,
    started: SystemTime,
    /// Which run the record is (`samples.json`); none for a session without one.
    origin: Option<RecordOrigin>,
    /// After a resume: the samples already recorded, which the services' history delivers
    /// again and which are dropped.
    already: AlreadyRecorded,
    /// After a resume: `samples.json` is written again once the first new sample came.
    origin_pending: bool,
}

impl Session {
    /// Create `dir` (and parents), keep room for the report, and start `trajectory.csv` and
    /// `samples.bin` in it. Only a directory that cannot be created is an error; a file that
    /// cannot be created is given up like one that fails later.
    pub fn create(dir: &Path, meta: RunMeta, cfg: RecorderConfig) -> Result<Self, MonitorError> {
        let (reserve, other_failures) = Self::prepare(dir)?;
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
            mcap: None,
            mcap_chunk_started: Instant::now(),
            reserve,
            other_failures,
            started: SystemTime::now(),
            origin: None,
            already: AlreadyRecorded::default(),
            origin_pending: false,
        })
    }

    /// [`Self::create`], and `samples.json` saying which run the record is, so that a
    /// restarted monitor can continue it ([`Self::resume`]).
    pub fn start(
        dir: &Path,
        meta: RunMeta,
        cfg: RecorderConfig,
        origin: RecordOrigin,
    ) -> Result<Self, MonitorError> {
        let mut s = Self::create(dir, meta, cfg)?;
        s.started = origin.started();
        s.save_origin(origin);
        Ok(s)
    }

    /// Continue the record of a monitor that died (see [`crate::resume`]): check that
    /// `dir/samples.json` is `mine`'s run, read `samples.bin` back through the recorder
    /// (which rebuilds `trajectory.csv`), cut off a partial last record, append after it.
    /// Without a `samples.bin` there is nothing to continue: a new record is started
    /// ([`Self::start`]). Another run's record, or a corrupt one, is refused untouched.
    pub fn resume(
        dir: &Path,
        meta: RunMeta,
        cfg: RecorderConfig,
        mine: RecordOrigin,
    ) -> Result<Self, MonitorError> {
        let bin_path = dir.join(files::SAMPLES_BIN);
        if !bin_path.is_file() {
            crate::say::err(&format!(
                "hil-monitor: --resume: {} does not exist; recording anew",
                bin_path.display()
            ));
            return Self::start(dir, meta, cfg, mine);
        }
        let mut origin = RecordOrigin::read(dir)?;
        origin.check_same_run(&mine, dir)?;
        let unreadable = |source| ResumeError::Unreadable {
            path: bin_path.clone(),
            source,
        };
        let file_len = std::fs::metadata(&bin_path)
            .map_err(|e| unreadable(RecordError::Io(e)))?
            .len();
        let mut reader = RecordReader::open(&bin_path).map_err(unreadable)?;
        let (reserve, other_failures) = Self::prepare(dir)?;
        let mut s = Self {
            dir: dir.to_path_buf(),
            meta,
            rec: Recorder::new(cfg),
            csv: Stream::open(dir, files::TRAJECTORY_CSV, TrajectoryCsv::create),
            bin: Stream {
                file: files::SAMPLES_BIN,
                path: bin_path.clone(),
                w: None,
                items: 0,
                failure: None,
            },
            mcap: None,
            mcap_chunk_started: Instant::now(),
            reserve,
            other_failures,
            started: origin.started(),
            origin: None,
            already: AlreadyRecorded::default(),
            origin_pending: false,
        };
        let mut resume = Resume::default();
        for r in reader.by_ref() {
            match r {
                Ok(r) => {
                    resume.records += 1;
                    s.already.note(&r);
                    s.feed(&r);
                }
                Err(RecordError::Truncated { offset }) => resume.truncated_at = Some(offset),
                Err(e) => return Err(unreadable(e).into()),
            }
        }
        let whole = reader.offset();
        drop(reader);
        resume.truncated_bytes = file_len - whole;
        resume.t_ns = hil_common::clock::now_ns();
        s.bin = Stream::open(dir, files::SAMPLES_BIN, |p| {
            RecordWriter::append(p, whole).map_err(record_io)
        });
        s.bin.items = resume.records;
        s.csv.flush(|w| w.flush());
        crate::say::err(&format!(
            "hil-monitor: resumed {}: {} whole records kept{}, recording on after byte {whole}",
            bin_path.display(),
            resume.records,
            match resume.truncated_at {
                Some(at) => format!(
                    ", a record cut at byte {at} removed ({} bytes)",
                    resume.truncated_bytes
                ),
                None => String::new(),
            }
        ));
        origin.resumes.push(resume);
        s.save_origin(origin);
        s.origin_pending = true;
        Ok(s)
    }

    /// The run directory made, and the room for the report held.
    fn prepare(dir: &Path) -> Result<(Option<Reserve>, Vec<OutputFailure>), MonitorError> {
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
        Ok((reserve, other_failures))
    }

    /// Write `samples.json`; a failure is an output failure like any other.
    fn save_origin(&mut self, origin: RecordOrigin) {
        if let Err(e) = origin.write(&self.dir) {
            let f = OutputFailure::new(
                files::SAMPLES_JSON,
                &self.dir.join(files::SAMPLES_JSON),
                &e,
                0,
            );
            crate::say::err(&format!("hil-monitor: {}", f.message()));
            self.other_failures.push(f);
        }
        self.origin = Some(origin);
    }

    /// The restarts of the monitor this record went through.
    pub fn resumes(&self) -> &[Resume] {
        self.origin.as_ref().map_or(&[], |o| &o.resumes)
    }

    /// Also write `samples.mcap`, live, from the next record on (a file that cannot be
    /// created is given up like one that fails later). A resumed session first writes the
    /// records `samples.bin` already has into it: the MCAP of a monitor that was killed has
    /// no summary and misses its last chunk, so it is written anew rather than continued.
    pub fn with_mcap(mut self) -> Self {
        let mut m = Stream::open(&self.dir, files::SAMPLES_MCAP, |p| {
            McapSink::create(p).map_err(mcap_io)
        });
        if self.bin.items > 0 {
            self.bin.flush(|w| w.flush().map_err(record_io));
            match RecordReader::open(&self.bin.path) {
                Ok(reader) => {
                    // Only the records written before (`bin.items`): the file ends there.
                    for r in reader.take(self.bin.items as usize) {
                        match r {
                            Ok(r) => m.put(|w| w.write(&r).map_err(mcap_io)),
                            Err(e) => {
                                m.fail(&record_io(e));
                                break;
                            }
                        }
                    }
                }
                Err(e) => m.fail(&record_io(e)),
            }
            m.flush(|w| w.close_chunk().map_err(mcap_io));
        }
        self.mcap = Some(m);
        self.mcap_chunk_started = Instant::now();
        self
    }

    /// Record one received sample: append it to `samples.bin` (and `samples.mcap`), feed
    /// the recorder, append the rows it completed to `trajectory.csv` (buffered until
    /// [`Self::flush`]). A file that fails is given up; the recorder takes the sample in any
    /// case.
    pub fn record(&mut self, r: &Record) {
        if self.already.take(r) {
            if let Some(last) = self.origin.as_mut().and_then(|o| o.resumes.last_mut()) {
                last.duplicates += 1;
            }
            return;
        }
        if self.origin_pending && matches!(r.sample, Sample::Sensor(_)) {
            // The sensor history is over: the first sensor sample not yet recorded.
            self.origin_pending = false;
            if let Some(o) = self.origin.clone() {
                self.save_origin(o);
            }
        }
        self.bin.put(|w| w.write(r).map_err(record_io));
        if let Some(m) = &mut self.mcap {
            m.put(|w| w.write(r).map_err(mcap_io));
        }
        self.feed(r);
    }

    /// The recorder takes `r`; the rows it completed go to `trajectory.csv`.
    fn feed(&mut self, r: &Record) {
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

    /// Push buffered rows and records to their files (the MCAP chunk once
    /// [`MCAP_CHUNK_INTERVAL`] has passed since the last one).
    pub fn flush(&mut self) {
        self.csv.flush(|w| w.flush());
        self.bin.flush(|w| w.flush().map_err(record_io));
        if let Some(m) = &mut self.mcap
            && self.mcap_chunk_started.elapsed() >= MCAP_CHUNK_INTERVAL
        {
            m.flush(|w| w.close_chunk().map_err(mcap_io));
            self.mcap_chunk_started = Instant::now();
        }
    }

    /// What was recorded so far.
    pub fn recorder(&self) -> &Recorder {
        &self.rec
    }

    /// The run directory.
    pub fn dir(&self) -> &Path {
        &self.dir
    }

    /// Every output failure so far: the reserve's, `trajectory.csv`'s, `samples.bin`'s,
    /// `samples.mcap`'s.
    pub fn output_failures(&self) -> Vec<OutputFailure> {
        let mut v = self.other_failures.clone();
        v.extend(self.csv.failure.clone());
        v.extend(self.bin.failure.clone());
        v.extend(self.mcap.iter().flat_map(|m| m.failure.clone()));
        v
    }

    /// Attach the run's files to `samples.mcap` and write its summary; a failure is added
    /// to `report.output_errors` (the chunks already written stay readable).
    fn finish_mcap(&mut self, report: &mut Report) {
        let Some(m) = &mut self.mcap else {
            return;
        };
        let Some(w) = m.w.take() else {
            return;
        };
        let mut extra = std::collections::BTreeMap::new();
        extra.insert("written".to_string(), "live, by hil-monitor".to_string());
        if let Err(e) = w.finish(&self.dir, extra) {
            let f = OutputFailure::new(m.file, &m.path, &mcap_io(e), m.items);
            crate::say::err(&format!("hil-monitor: {}", f.message()));
            m.failure = Some(f.clone());
            report.output_errors.push(f);
        }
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
        report.resumes = self.resumes().to_vec();
        self.write_report(&mut report);
        let written = report.output_errors.len();
        self.finish_mcap(&mut report);
        self.write_plots(&mut report);
        if report.output_errors.len() > written {
            // The report on disk misses the MCAP's or the plots' failures: replace it (the
            // failed plots were removed, so there is room for it again).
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::read_file;
    use crate::recorder::tests::{command, sensor};
    use crate::report::{PhiParams, TimeMode};
    use hil_common::samples::sensor_flags;

    fn meta() -> (RunMeta, RecorderConfig) {
        let meta = RunMeta {
            scenario: "synthetic".into(),
            stack: "test".into(),
            plant_kind: "cstr".into(),
            min_good_fraction: 0.5,
            law: "gpc".into(),
            time_mode: TimeMode::Scaled(100.0),
            ts_s: 0.3,
            expected_samples: 20,
            phi: PhiParams {
                lambda: 1.0,
                ny: 3,
                d: 1,
            },
            monitor_rt: None,
        };
        let cfg = RecorderConfig::new(0.3, meta.phi);
        (meta, cfg)
    }

    /// Sensor k (seq k) then command k, for k in `ks`; the last of 20 ticks is END_OF_RUN.
    fn ticks(s: &mut Session, ks: std::ops::Range<u64>) {
        for k in ks {
            let mut x = sensor(k, k, 20_000, 0);
            if k == 19 {
                x.flags |= sensor_flags::END_OF_RUN;
            }
            s.record(&Record {
                t_recv_ns: x.t_pub_ns,
                sample: Sample::Sensor(x),
            });
            s.record(&Record {
                t_recv_ns: x.t_pub_ns + 1,
                sample: Sample::Command(command(&x, k, 40_000)),
            });
        }
        s.flush();
    }

    #[test]
    fn a_resumed_monitor_writes_samples_mcap_anew_from_samples_bin_and_goes_on_live() {
        let d = std::env::temp_dir().join(format!("hil-monitor-mcap-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let origin = RecordOrigin::new("demo", "name = \"synthetic\"\n");
        let (m, cfg) = meta();
        let mut s = Session::start(&d, m, cfg, origin.clone())
            .unwrap()
            .with_mcap();
        ticks(&mut s, 0..10);
        drop(s); // killed: samples.mcap has no summary
        let (m, cfg) = meta();
        let mut s = Session::resume(&d, m, cfg, origin).unwrap().with_mcap();
        ticks(&mut s, 10..20);
        let report = s.finish(EndReason::EndOfRun, None);
        assert!(
            report.output_errors.is_empty(),
            "{:?}",
            report.output_errors
        );
        let bin = read_file(&d.join(files::SAMPLES_BIN)).unwrap();
        assert_eq!(bin.len(), 40);
        let bytes = std::fs::read(d.join(files::SAMPLES_MCAP)).unwrap();
        let back: Vec<Record> = crate::mcap_import::records(&bytes)
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(
            back, bin,
            "the MCAP holds the whole record, history and live"
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_resumed_record_cuts_a_partial_record_drops_the_history_and_reports_the_whole_run() {
        let d = std::env::temp_dir().join(format!("hil-monitor-resume-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let origin = RecordOrigin::new("demo", "name = \"synthetic\"\n");
        let (m, cfg) = meta();
        let mut s = Session::start(&d, m, cfg, origin.clone()).unwrap();
        ticks(&mut s, 0..10);
        drop(s); // killed: no report
        let bin = d.join(files::SAMPLES_BIN);
        let whole = std::fs::metadata(&bin).unwrap().len();
        // The start of a record that the kill cut: its length prefix and one byte.
        let mut f = std::fs::OpenOptions::new().append(true).open(&bin).unwrap();
        std::io::Write::write_all(&mut f, &[40, 0, 0, 0, 7]).unwrap();
        drop(f);

        // Another stack's monitor may not continue it, and leaves it alone.
        let (m, cfg) = meta();
        let e = Session::resume(&d, m, cfg, RecordOrigin::new("other", &origin.scenario))
            .unwrap_err()
            .to_string();
        assert!(e.contains("field `stack` = \"demo\""), "{e}");
        assert_eq!(std::fs::metadata(&bin).unwrap().len(), whole + 5);

        let (m, cfg) = meta();
        let mut s = Session::resume(&d, m, cfg, origin.clone()).unwrap();
        assert_eq!(s.resumes().len(), 1);
        let r = s.resumes()[0];
        assert_eq!(
            (r.records, r.truncated_at, r.truncated_bytes),
            (20, Some(whole), 5)
        );
        assert_eq!(s.recorder().completed_rows(), 10);
        // The services' history hands seq 6..=9 again, sensor samples and commands (the
        // commands after the sensor samples, as they come from another service); 10..=14
        // were published while no monitor ran; 15..=19 are new.
        for k in 6..10 {
            let x = sensor(k, k, 20_000, 0);
            s.record(&Record {
                t_recv_ns: x.t_pub_ns,
                sample: Sample::Sensor(x),
            });
        }
        for k in 6..10 {
            let x = sensor(k, k, 20_000, 0);
            s.record(&Record {
                t_recv_ns: x.t_pub_ns + 1,
                sample: Sample::Command(command(&x, k, 40_000)),
            });
        }
        ticks(&mut s, 15..20);
        let report = s.finish(EndReason::EndOfRun, None);
        assert_eq!(report.resumes.len(), 1);
        assert_eq!(report.resumes[0].duplicates, 8);
        assert_eq!(report.services["command"].lost, 5, "10..=14 only");
        assert_eq!(report.samples, 15);
        let sensor = &report.services["sensor"];
        assert_eq!((sensor.received, sensor.lost), (15, 5));
        assert_eq!(report.lost_ranges["sensor"].ranges, vec![[10, 14]]);
        let recs = read_file(&bin).unwrap();
        assert_eq!(recs.len(), 20 + 10);
        let seqs: Vec<u64> = recs
            .iter()
            .filter_map(|r| match r.sample {
                Sample::Sensor(x) => Some(x.seq),
                _ => None,
            })
            .collect();
        assert_eq!(seqs, (0..10).chain(15..20).collect::<Vec<_>>());
        let csv = std::fs::read_to_string(d.join(files::TRAJECTORY_CSV)).unwrap();
        assert_eq!(csv.lines().count(), 1 + 15, "{csv}");
        let md = std::fs::read_to_string(d.join(files::REPORT_MD)).unwrap();
        assert!(md.contains("## Monitor restarts"), "{md}");
        let back = RecordOrigin::read(&d).unwrap();
        assert_eq!(back.resumes[0].records, 20);
        assert_eq!(back.started_unix_ns, origin.started_unix_ns);

        // A record corrupt before its end is refused untouched.
        let mut bytes = std::fs::read(&bin).unwrap();
        bytes[8..12].copy_from_slice(&u32::MAX.to_le_bytes());
        std::fs::write(&bin, &bytes).unwrap();
        let (m, cfg) = meta();
        let e = Session::resume(&d, m, cfg, origin).unwrap_err().to_string();
        assert!(e.contains("not resumed, the file is left as it is"), "{e}");
        assert_eq!(std::fs::read(&bin).unwrap(), bytes);
        std::fs::remove_dir_all(&d).unwrap();
    }
}
