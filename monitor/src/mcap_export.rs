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
use std::io::BufWriter;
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
    /// A sample could not be encoded as JSON (not expected for plain-data samples).
    #[error("cannot encode a sample as JSON: {0}")]
    Json(#[from] serde_json::Error),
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

/// Export `run_dir/samples.bin` (and its attachments) to `out`.
pub fn export_run(run_dir: &Path, out: &Path, salvage: bool) -> Result<ExportSummary, ExportError> {
    let bin = run_dir.join("samples.bin");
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
    let file = File::create(out).map_err(|e| wr(mcap::McapError::Io(e)))?;
    let mut w = mcap::Writer::new(BufWriter::new(file)).map_err(wr)?;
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
        let schema_id = w
            .add_schema(name, "jsonschema", &serde_json::to_vec(&schema)?)
            .map_err(wr)?;
        let id = w
            .add_channel(schema_id, topic, "json", &BTreeMap::new())
            .map_err(wr)?;
        channels.insert(topic, id);
    }
    let mut summary = ExportSummary::default();
    for t in TOPICS {
        summary.per_topic.insert(t.to_string(), 0);
    }
    for rec in reader {
        let rec: Record = match rec {
            Ok(r) => r,
            Err(e) if salvage => {
                summary.broken_at = offset_of(&e);
                summary.broken_why = Some(e.to_string());
                break;
            }
            Err(source) => {
                drop(w);
                let _ = std::fs::remove_file(out);
                return Err(ExportError::Record { path: bin, source });
            }
        };
        let (topic, publish_time, seq) = topic_of(&rec.sample);
        w.write_to_known_channel(
            &MessageHeader {
                channel_id: channels[topic],
                sequence: seq as u32,
                log_time: rec.t_recv_ns,
                publish_time,
            },
            &message_of(&rec.sample)?,
        )
        .map_err(wr)?;
        *summary.per_topic.entry(topic.to_string()).or_default() += 1;
    }
    for (name, media_type) in [
        ("scenario.toml", "application/toml"),
        ("report.json", "application/json"),
        ("report.md", "text/markdown"),
    ] {
        let Ok(data) = std::fs::read(run_dir.join(name)) else {
            continue;
        };
        w.attach(&mcap::Attachment {
            log_time: 0,
            create_time: 0,
            name: name.to_string(),
            media_type: media_type.to_string(),
            data: std::borrow::Cow::Owned(data),
        })
        .map_err(wr)?;
        summary.attachments.push(name.to_string());
    }
    let mut meta = BTreeMap::new();
    meta.insert("source".to_string(), run_dir.display().to_string());
    meta.insert("messages".to_string(), summary.messages().to_string());
    if let Some(at) = summary.broken_at {
        meta.insert("salvaged_before_byte".to_string(), at.to_string());
    }
    w.write_metadata(&Metadata {
        name: "hil.run".to_string(),
        metadata: meta,
    })
    .map_err(wr)?;
    w.finish().map_err(wr)?;
    Ok(summary)
}

fn offset_of(e: &RecordError) -> Option<u64> {
    match e {
        RecordError::Decode { offset, .. }
        | RecordError::Corrupt { offset, .. }
        | RecordError::Truncated { offset } => Some(*offset),
        _ => None,
    }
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
