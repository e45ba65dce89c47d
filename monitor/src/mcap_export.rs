//! A run's `samples.bin` as an [MCAP](https://mcap.dev) file that Foxglove, the `mcap` CLI
//! and any MCAP reader open without a plugin.
//!
//! ```no_run
//! use std::path::Path;
//! let summary = hil_monitor::mcap_export::export_run(
//!     Path::new("runs/demo"),
//!     Path::new("runs/demo/samples.mcap"),
//!     false,
//! )?;
//! println!("{} messages", summary.messages());
//! # Ok::<(), hil_monitor::mcap_export::ExportError>(())
//! ```
//!
//! Layout of the file:
//!
//! | channel (topic) | schema | one message per |
//! |---|---|---|
//! | `/sensor` | `hil.SensorSample` | y(k) of the plant |
//! | `/command` | `hil.ActuatorCommand` | u(k) of the controller |
//! | `/setpoint` | `hil.Setpoint` | setpoint change |
//! | `/stats/plant`, `/stats/controller` | `hil.Stats` | stats sample of that process |
//!
//! Messages are JSON (`message_encoding = "json"`), one object per sample with the sample
//! type's own field names and units (ns for times, units of y and u for values); each
//! schema is the JSON Schema of the type (`schema_encoding = "jsonschema"`), generated from
//! the type itself, with its doc comments as descriptions. A non-finite float (NaN, ±∞;
//! e.g. `Stats::safe_u` before any trip) has no JSON form and is written as `null`, so
//! every `number` of a schema also admits `null`. Each message's **log time** is the
//! monitor's receive time (`Record::t_recv_ns`), its **publish time** the sample's own
//! stamp (`t_pub_ns`, `t_send_ns`, `t_ns`), both CLOCK_MONOTONIC ns of the recording host,
//! and its sequence the low 32 bits of the publisher's sequence number.
//!
//! The run's `scenario.toml`, `report.json` and `report.md` (those that exist) are
//! attachments; metadata record `hil.run` names the source directory and the counts.
//!
//! A `samples.bin` cut short or corrupted is refused with the byte offset where it breaks
//! ([`ExportError::Record`]); with `salvage` the good prefix is exported and the offset is
//! reported in [`ExportSummary::broken_at`].

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::path::{Path, PathBuf};

use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats, stats_source};
use hil_common::schemars;
use mcap::records::{MessageHeader, Metadata};

use crate::record::{Record, RecordError, RecordReader, Sample};

/// Topics in the order their channels are written.
pub const TOPICS: [&str; 5] = [
    "/sensor",
    "/command",
    "/setpoint",
    "/stats/plant",
    "/stats/controller",
];

/// What went wrong in an export.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The run directory has no `samples.bin`, or it cannot be opened.
    #[error("{path}: cannot read: {source}")]
    Open {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// `samples.bin` is not one, or breaks at a byte offset (without `--salvage`).
    #[error("{path}: {source}; `--salvage` exports the records before it")]
    Record {
        /// The file.
        path: PathBuf,
        /// Where and how it breaks.
        source: RecordError,
    },
    /// The MCAP file could not be written.
    #[error("{path}: cannot write: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// What the MCAP writer said.
        source: mcap::McapError,
    },
}

/// What an export wrote.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ExportSummary {
    /// Messages per topic.
    pub per_topic: BTreeMap<String, u64>,
    /// Offset of the record where `samples.bin` breaks, bytes, when salvaged.
    pub broken_at: Option<u64>,
    /// Why it breaks, when salvaged.
    pub broken_why: Option<String>,
    /// Attachments written (file names).
    pub attachments: Vec<String>,
}

impl ExportSummary {
    /// Messages over all topics.
    pub fn messages(&self) -> u64 {
        self.per_topic.values().sum()
    }
}

/// The JSON Schema of `T`, with `null` admitted wherever a number is (non-finite floats).
pub fn json_schema<T: schemars::JsonSchema>() -> serde_json::Value {
    let mut v = serde_json::to_value(schemars::schema_for!(T)).unwrap_or_default();
    admit_null_numbers(&mut v);
    v
}

fn admit_null_numbers(v: &mut serde_json::Value) {
    match v {
        serde_json::Value::Object(m) => {
            if m.get("type").and_then(|t| t.as_str()) == Some("number") {
                m.insert("type".into(), serde_json::json!(["number", "null"]));
            }
            m.values_mut().for_each(admit_null_numbers);
        }
        serde_json::Value::Array(a) => a.iter_mut().for_each(admit_null_numbers),
        _ => {}
    }
}

/// The topic, publish time and sequence number of a sample.
pub fn topic_of(s: &Sample) -> (&'static str, u64, u64) {
    match s {
        Sample::Sensor(x) => (TOPICS[0], x.t_pub_ns, x.seq),
        Sample::Command(x) => (TOPICS[1], x.t_send_ns, x.seq),
        Sample::Setpoint(x) => (TOPICS[2], x.t_ns, x.seq),
        Sample::Stats(x) if x.source == stats_source::CONTROLLER => (TOPICS[4], x.t_ns, x.seq),
        Sample::Stats(x) => (TOPICS[3], x.t_ns, x.seq),
    }
}

/// The JSON message of a sample (the sample type's own fields; non-finite floats `null`).
pub fn message_of(s: &Sample) -> Result<Vec<u8>, serde_json::Error> {
    match s {
        Sample::Sensor(x) => serde_json::to_vec(x),
        Sample::Command(x) => serde_json::to_vec(x),
        Sample::Setpoint(x) => serde_json::to_vec(x),
        Sample::Stats(x) => serde_json::to_vec(x),
    }
}

/// The attachments of a run, in the order they are written: (file name, media type).
pub const ATTACHMENTS: [(&str, &str); 3] = [
    ("scenario.toml", "application/toml"),
    ("report.json", "application/json"),
    ("report.md", "text/markdown"),
];

/// An MCAP file being written record by record in the layout of this module: the schemas
/// and channels first, then one message per [`Record`] (in chunks of about 1 MiB, zstd),
/// then, at [`McapSink::finish`], the attachments and the `hil.run` metadata. Memory is one
/// chunk, whatever the length of the run. `hil export` and the monitor's live
/// `samples.mcap` (`[monitor] record`) both write through it, so the two files have the
/// same layout.
pub struct McapSink<W: Write + Seek> {
    w: mcap::Writer<W>,
    channels: BTreeMap<&'static str, u16>,
    per_topic: BTreeMap<String, u64>,
}

impl<W: Write + Seek> std::fmt::Debug for McapSink<W> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapSink")
            .field("per_topic", &self.per_topic)
            .finish_non_exhaustive()
    }
}

impl McapSink<BufWriter<File>> {
    /// Create (or truncate) `path` and write the schemas and channels.
    pub fn create(path: &Path) -> Result<Self, mcap::McapError> {
        let file = File::create(path).map_err(mcap::McapError::Io)?;
        Self::new(BufWriter::new(file))
    }
}

fn json_error(e: serde_json::Error) -> mcap::McapError {
    mcap::McapError::Io(std::io::Error::other(e))
}

impl<W: Write + Seek> McapSink<W> {
    /// Start an MCAP stream on `out`: header, schemas and channels.
    pub fn new(out: W) -> Result<Self, mcap::McapError> {
        let mut w = mcap::Writer::new(out)?;
        let mut channels = BTreeMap::new();
        for (topic, name, schema) in [
            (TOPICS[0], "hil.SensorSample", json_schema::<SensorSample>()),
            (
                TOPICS[1],
                "hil.ActuatorCommand",
                json_schema::<ActuatorCommand>(),
            ),
            (TOPICS[2], "hil.Setpoint", json_schema::<Setpoint>()),
            (TOPICS[3], "hil.Stats", json_schema::<Stats>()),
            (TOPICS[4], "hil.Stats", json_schema::<Stats>()),
        ] {
            let bytes = serde_json::to_vec(&schema).map_err(json_error)?;
            let schema_id = w.add_schema(name, "jsonschema", &bytes)?;
            let id = w.add_channel(schema_id, topic, "json", &BTreeMap::new())?;
            channels.insert(topic, id);
        }
        let per_topic = TOPICS.iter().map(|t| (t.to_string(), 0)).collect();
        Ok(Self {
            w,
            channels,
            per_topic,
        })
    }

    /// Append one record as a message on its topic (log time: receive time; publish time
    /// and sequence: the sample's).
    pub fn write(&mut self, rec: &Record) -> Result<(), mcap::McapError> {
        let (topic, publish_time, seq) = topic_of(&rec.sample);
        self.w.write_to_known_channel(
            &MessageHeader {
                channel_id: self.channels[topic],
                sequence: seq as u32,
                log_time: rec.t_recv_ns,
                publish_time,
            },
            &message_of(&rec.sample).map_err(json_error)?,
        )?;
        *self.per_topic.entry(topic.to_string()).or_default() += 1;
        Ok(())
    }

    /// Close the current chunk and push it to the file: a reader sees every message up to
    /// here even if the writer dies before [`Self::finish`].
    pub fn close_chunk(&mut self) -> Result<(), mcap::McapError> {
        self.w.flush()
    }

    /// Messages written per topic.
    pub fn per_topic(&self) -> &BTreeMap<String, u64> {
        &self.per_topic
    }

    /// Attach the files of [`ATTACHMENTS`] that exist in `run_dir`, write the `hil.run`
    /// metadata (`source`, `messages` and `extra`) and the summary; returns the attached
    /// file names.
    pub fn finish(
        mut self,
        run_dir: &Path,
        extra: BTreeMap<String, String>,
    ) -> Result<Vec<String>, mcap::McapError> {
        let mut attached = Vec::new();
        for (name, media_type) in ATTACHMENTS {
            let Ok(data) = std::fs::read(run_dir.join(name)) else {
                continue;
            };
            self.w.attach(&mcap::Attachment {
                log_time: 0,
                create_time: 0,
                name: name.to_string(),
                media_type: media_type.to_string(),
                data: std::borrow::Cow::Owned(data),
            })?;
            attached.push(name.to_string());
        }
        let mut meta = extra;
        meta.insert("source".to_string(), run_dir.display().to_string());
        let messages: u64 = self.per_topic.values().sum();
        meta.insert("messages".to_string(), messages.to_string());
        self.w.write_metadata(&Metadata {
            name: "hil.run".to_string(),
            metadata: meta,
        })?;
        self.w.finish()?;
        Ok(attached)
    }
}

/// Export `run_dir/samples.bin` (and its attachments) to `out`.
pub fn export_run(run_dir: &Path, out: &Path, salvage: bool) -> Result<ExportSummary, ExportError> {
    export_record(&run_dir.join("samples.bin"), run_dir, out, salvage)
}

/// Export the record `bin` (a `samples.bin`, whatever its file name) to `out`, with the
/// attachments found in `run_dir` (the record's directory).
pub fn export_record(
    bin: &Path,
    run_dir: &Path,
    out: &Path,
    salvage: bool,
) -> Result<ExportSummary, ExportError> {
    let bin = bin.to_path_buf();
    let reader = RecordReader::open(&bin).map_err(|e| match e {
        RecordError::Io(source) => ExportError::Open {
            path: bin.clone(),
            source,
        },
        source => ExportError::Record {
            path: bin.clone(),
            source,
        },
    })?;
    let wr = |source| ExportError::Write {
        path: out.to_path_buf(),
        source,
    };
    let mut sink = McapSink::create(out).map_err(wr)?;
    let mut summary = ExportSummary::default();
    for rec in reader {
        let rec: Record = match rec {
            Ok(r) => r,
            Err(e) if salvage => {
                summary.broken_at = e.offset();
                summary.broken_why = Some(e.to_string());
                break;
            }
            Err(source) => {
                drop(sink);
                let _ = std::fs::remove_file(out);
                return Err(ExportError::Record { path: bin, source });
            }
        };
        sink.write(&rec).map_err(wr)?;
    }
    summary.per_topic = sink.per_topic().clone();
    let mut extra = BTreeMap::new();
    if let Some(at) = summary.broken_at {
        extra.insert("salvaged_before_byte".to_string(), at.to_string());
    }
    summary.attachments = sink.finish(run_dir, extra).map_err(wr)?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::RecordWriter;

    fn records() -> Vec<Record> {
        let mut v = Vec::new();
        for k in 0..50u64 {
            v.push(Record {
                t_recv_ns: 1_000 + k * 10,
                sample: Sample::Sensor(SensorSample {
                    seq: k,
                    k,
                    t_pub_ns: 999 + k * 10,
                    y: 0.1 * k as f64,
                    ..Default::default()
                }),
            });
            v.push(Record {
                t_recv_ns: 1_005 + k * 10,
                sample: Sample::Command(ActuatorCommand {
                    seq: k,
                    k,
                    t_send_ns: 1_004 + k * 10,
                    u: -0.5 * k as f64,
                    ..Default::default()
                }),
            });
        }
        v.push(Record {
            t_recv_ns: 2_000,
            sample: Sample::Stats(Stats {
                source: stats_source::CONTROLLER,
                safe_u: f64::NAN,
                ..Default::default()
            }),
        });
        v
    }

    fn write_run(dir: &Path, recs: &[Record]) {
        let mut w = RecordWriter::create(&dir.join("samples.bin")).unwrap();
        for r in recs {
            w.write(r).unwrap();
        }
        w.flush().unwrap();
        std::fs::write(dir.join("scenario.toml"), "name = \"t\"\n").unwrap();
    }

    fn read_back(path: &Path) -> Vec<(String, MessageHeader, serde_json::Value)> {
        let data = std::fs::read(path).unwrap();
        mcap::MessageStream::new(&data)
            .unwrap()
            .map(|m| {
                let m = m.unwrap();
                (
                    m.channel.topic.clone(),
                    MessageHeader {
                        channel_id: m.channel.id,
                        sequence: m.sequence,
                        log_time: m.log_time,
                        publish_time: m.publish_time,
                    },
                    serde_json::from_slice(&m.data).unwrap(),
                )
            })
            .collect()
    }

    #[test]
    fn every_record_comes_back_on_its_topic_with_its_fields_and_times() {
        let dir = tempfile::tempdir().unwrap();
        let recs = records();
        write_run(dir.path(), &recs);
        let out = dir.path().join("run.mcap");
        let s = export_run(dir.path(), &out, false).unwrap();
        assert_eq!(s.messages(), recs.len() as u64);
        assert_eq!(s.per_topic["/sensor"], 50);
        assert_eq!(s.per_topic["/stats/controller"], 1);
        assert_eq!(s.attachments, vec!["scenario.toml".to_string()]);
        let back = read_back(&out);
        assert_eq!(back.len(), recs.len());
        for (r, (topic, h, json)) in recs.iter().zip(&back) {
            let (t, publish, seq) = topic_of(&r.sample);
            assert_eq!(topic, t);
            assert_eq!(h.log_time, r.t_recv_ns);
            assert_eq!(h.publish_time, publish);
            assert_eq!(u64::from(h.sequence), seq);
            let want: serde_json::Value =
                serde_json::from_slice(&message_of(&r.sample).unwrap()).unwrap();
            assert_eq!(json, &want);
        }
        // A sensor sample decodes back into the type, field by field.
        let y: SensorSample = serde_json::from_value(back[2].2.clone()).unwrap();
        assert_eq!(Sample::Sensor(y), recs[2].sample);
        // NaN is null.
        assert!(back.last().unwrap().2["safe_u"].is_null());
    }

    #[test]
    fn a_cut_file_is_refused_with_its_offset_and_salvaged_on_request() {
        let dir = tempfile::tempdir().unwrap();
        let recs = records();
        write_run(dir.path(), &recs);
        let bin = dir.path().join("samples.bin");
        let len = std::fs::metadata(&bin).unwrap().len();
        let f = std::fs::OpenOptions::new().write(true).open(&bin).unwrap();
        f.set_len(len - 3).unwrap();
        let out = dir.path().join("run.mcap");
        let e = export_run(dir.path(), &out, false).unwrap_err();
        assert!(
            e.to_string()
                .contains("file ends inside the record at byte"),
            "{e}"
        );
        assert!(!out.exists(), "no partial MCAP is left behind");
        let s = export_run(dir.path(), &out, true).unwrap();
        assert_eq!(s.messages(), recs.len() as u64 - 1);
        assert!(s.broken_at.is_some_and(|at| at < len));
        assert_eq!(read_back(&out).len(), recs.len() - 1);
    }

    /// The monitor's live `samples.mcap` and the export of its `samples.bin` hold the same
    /// channels, schemas and messages (only the `hil.run` metadata says which is which).
    #[test]
    fn a_live_mcap_equals_the_export_of_the_same_runs_samples_bin() {
        use crate::report::{EndReason, PhiParams, RunMeta, TimeMode};
        use crate::{RecorderConfig, Session};
        let dir = tempfile::tempdir().unwrap();
        let meta = RunMeta {
            scenario: "synthetic".into(),
            stack: "test".into(),
            plant_kind: "cstr".into(),
            min_good_fraction: 0.5,
            law: "uhpc".into(),
            time_mode: TimeMode::Lockstep,
            ts_s: 0.3,
            expected_samples: 50,
            phi: PhiParams {
                lambda: 1.0,
                ny: 3,
                d: 1,
            },
            monitor_rt: None,
        };
        let phi = meta.phi;
        let mut session = Session::create(dir.path(), meta, RecorderConfig::new(0.3, phi))
            .unwrap()
            .with_mcap();
        let recs = records();
        for (i, r) in recs.iter().enumerate() {
            session.record(r);
            if i % 7 == 0 {
                session.flush();
            }
        }
        let report = session.finish(EndReason::EndOfRun, None);
        assert!(
            report.output_errors.is_empty(),
            "{:?}",
            report.output_errors
        );
        let live = dir.path().join("samples.mcap");
        let exported = dir.path().join("exported.mcap");
        export_run(dir.path(), &exported, false).unwrap();
        let (a, b) = (read_back(&live), read_back(&exported));
        assert_eq!(a.len(), recs.len());
        assert_eq!(a, b, "same topics, headers and JSON, in the same order");
        let summary = |p: &Path| {
            let data = std::fs::read(p).unwrap();
            let s = mcap::Summary::read(&data).unwrap().unwrap();
            let mut ch: Vec<(String, String, String)> = s
                .channels
                .values()
                .map(|c| {
                    let sc = c.schema.as_ref().unwrap();
                    (
                        c.topic.clone(),
                        sc.name.clone(),
                        String::from_utf8_lossy(&sc.data).into(),
                    )
                })
                .collect();
            ch.sort();
            let att: Vec<String> = s
                .attachment_indexes
                .iter()
                .map(|a| a.name.clone())
                .collect();
            (ch, att)
        };
        let (ca, aa) = summary(&live);
        let (cb, ab) = summary(&exported);
        assert_eq!(ca, cb, "same channels and schemas");
        assert_eq!(ca.len(), 5);
        assert_eq!(aa, ab, "the same attachments");
        assert!(aa.contains(&"report.json".to_string()), "{aa:?}");
    }

    #[test]
    fn schemas_admit_null_numbers_and_describe_the_fields() {
        let s = json_schema::<SensorSample>();
        assert_eq!(
            s["properties"]["y"]["type"],
            serde_json::json!(["number", "null"])
        );
        assert_eq!(s["properties"]["k"]["type"], "integer");
        assert!(s["properties"]["k"]["description"].is_string(), "{s}");
    }
}
