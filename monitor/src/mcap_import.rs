//! An MCAP file of the layout of [`crate::mcap_export`] (from `hil export` or written live
//! by the monitor) read back into [`Record`]s, e.g. for `hil replay FILE.mcap`.
//!
//! ```
//! use hil_common::samples::SensorSample;
//! use hil_monitor::mcap_export::McapSink;
//! use hil_monitor::mcap_import::records;
//! use hil_monitor::record::{Record, Sample};
//! let rec = Record {
//!     t_recv_ns: 7,
//!     sample: Sample::Sensor(SensorSample { y: f64::NAN, ..Default::default() }),
//! };
//! let mut buf = std::io::Cursor::new(Vec::new());
//! let mut sink = McapSink::new(&mut buf).unwrap();
//! sink.write(&rec).unwrap();
//! sink.finish(std::path::Path::new("."), Default::default()).unwrap();
//! let bytes = buf.into_inner();
//! let back: Vec<Record> = records(&bytes).unwrap().collect::<Result<_, _>>().unwrap();
//! let Sample::Sensor(s) = back[0].sample else { unreachable!() };
//! assert!(s.y.is_nan(), "null came back as NaN");
//! assert_eq!(back[0].t_recv_ns, 7);
//! ```
//!
//! Each message becomes the record it was written from: the receive time is the message's
//! log time, the sample is decoded from the JSON by topic (`/sensor`, `/command`,
//! `/setpoint`, `/stats/plant`, `/stats/controller`) with the sample type's own field names.
//!
//! **`null` floats.** JSON has no NaN or infinity, so the export writes every non-finite
//! float as `null`; on the way back a `null` float field is **NaN** (an infinity comes back
//! as NaN too: the only non-finite floats the stack produces are NaN markers such as
//! `Stats::safe_u` before any trip). A `null` in a field that is not a float is an error.
//!
//! Messages are decoded lazily, one chunk in memory at a time, in the file's order (the order
//! they were written: the monitor's order of reception).

use std::collections::HashMap;

use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use mcap::sans_io::linear_reader::{LinearReadEvent, LinearReader, LinearReaderOptions};
use serde::de::DeserializeOwned;

use crate::mcap_export::TOPICS;
use crate::record::{Record, Sample};

/// What is wrong with an MCAP file or one of its messages.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The file does not start with the MCAP magic.
    #[error("not a readable MCAP file: it does not start with the MCAP magic bytes")]
    NotMcap,
    /// The file's start cannot be read (the MCAP reader's words).
    #[error("not a readable MCAP file: {0}")]
    Mcap(mcap::McapError),
    /// The file breaks after `index` whole messages: cut short, or corrupt (the MCAP
    /// reader's words; it does not say at which byte).
    #[error("the MCAP file breaks at message {index} (the {index} before it are whole): {why}")]
    Broken {
        /// Index of the message that could not be read (0 first).
        index: u64,
        /// What the MCAP reader said.
        why: mcap::McapError,
    },
    /// A message on a topic this layout does not have.
    #[error("message {index}: topic `{topic}` is not one of {TOPICS:?}")]
    Topic {
        /// Index of the message in the file (0 first).
        index: u64,
        /// Its topic.
        topic: String,
    },
    /// A message whose JSON is not the topic's sample type.
    #[error("message {index} on `{topic}`: {why}")]
    Message {
        /// Index of the message in the file (0 first).
        index: u64,
        /// Its topic.
        topic: String,
        /// What does not decode.
        why: String,
    },
}

/// The float field `field` of `s`, if it has one by that name.
fn float_field<'a>(s: &'a mut Sample, field: &str) -> Option<&'a mut f64> {
    match (s, field) {
        (Sample::Sensor(x), "y") => Some(&mut x.y),
        (Sample::Sensor(x), "u_applied") => Some(&mut x.u_applied),
        (Sample::Command(x), "u") => Some(&mut x.u),
        (Sample::Command(x), "du") => Some(&mut x.du),
        (Sample::Command(x), "y_r") => Some(&mut x.y_r),
        (Sample::Setpoint(x), "value") => Some(&mut x.value),
        (Sample::Stats(x), "safe_u") => Some(&mut x.safe_u),
        _ => None,
    }
}

fn decode<T: DeserializeOwned>(v: serde_json::Value) -> Result<T, String> {
    serde_json::from_value(v).map_err(|e| e.to_string())
}

/// A default sample of the type carried on `topic`.
fn prototype(topic: &str) -> Result<Sample, String> {
    Ok(match topic {
        "/sensor" => Sample::Sensor(Default::default()),
        "/command" => Sample::Command(Default::default()),
        "/setpoint" => Sample::Setpoint(Default::default()),
        "/stats/plant" | "/stats/controller" => Sample::Stats(Default::default()),
        other => return Err(format!("no sample type for topic `{other}`")),
    })
}

/// The sample of a message on `topic` with JSON `data`, `null` floats as NaN.
pub fn sample_of(topic: &str, data: &[u8]) -> Result<Sample, String> {
    let mut proto = prototype(topic)?;
    let mut v: serde_json::Value = serde_json::from_slice(data).map_err(|e| e.to_string())?;
    let obj = v.as_object_mut().ok_or("not a JSON object")?;
    let nulls: Vec<String> = obj
        .iter()
        .filter(|(_, x)| x.is_null())
        .map(|(k, _)| k.clone())
        .collect();
    for k in &nulls {
        if float_field(&mut proto, k).is_none() {
            return Err(format!("field `{k}` is null but not a float"));
        }
        obj.insert(k.clone(), serde_json::json!(0.0));
    }
    let mut s = match proto {
        Sample::Sensor(_) => Sample::Sensor(decode::<SensorSample>(v)?),
        Sample::Command(_) => Sample::Command(decode::<ActuatorCommand>(v)?),
        Sample::Setpoint(_) => Sample::Setpoint(decode::<Setpoint>(v)?),
        Sample::Stats(_) => Sample::Stats(decode::<Stats>(v)?),
    };
    for k in &nulls {
        if let Some(f) = float_field(&mut s, k) {
            *f = f64::NAN;
        }
    }
    Ok(s)
}

/// The longest record inside an MCAP file this reader takes, bytes: far beyond any record
/// of a run (a message is a few hundred bytes of JSON, a schema or the run's scenario a few
/// KiB), far below what a corrupt length field can claim. The `mcap` crate's own
/// `MessageStream` sets no limit and reserves whatever a record inside a chunk claims: a
/// byte changed in a compressed chunk made it reserve 2.5 EB and abort the process (found
/// by the `mcap` fuzz target, input kept in `fuzz/regressions/mcap/`).
pub const MAX_MCAP_RECORD_LEN: usize = 16 << 20;

/// The messages of an MCAP file's bytes, each with its channel's topic, read with the `mcap`
/// crate's sans-I/O reader under [`MAX_MCAP_RECORD_LEN`] and with chunk CRCs checked.
struct Messages<'a> {
    buf: &'a [u8],
    reader: LinearReader,
    topics: HashMap<u16, String>,
    /// After the end or an error: the reader repeats its error at the end of a cut file.
    done: bool,
}

impl<'a> Messages<'a> {
    fn new(buf: &'a [u8]) -> Self {
        Self {
            buf,
            reader: LinearReader::new_with_options(
                LinearReaderOptions::default()
                    .with_validate_chunk_crcs(true)
                    .with_record_length_limit(MAX_MCAP_RECORD_LEN),
            ),
            topics: HashMap::new(),
            done: false,
        }
    }
}

/// One message: its topic, log time (ns) and payload.
type Message = (String, u64, Vec<u8>);

impl Iterator for Messages<'_> {
    type Item = Result<Message, mcap::McapError>;

    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        let next = self.read();
        if !matches!(next, Some(Ok(_))) {
            self.done = true;
        }
        next
    }
}

impl Messages<'_> {
    fn read(&mut self) -> Option<Result<Message, mcap::McapError>> {
        while let Some(event) = self.reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let len = need.min(self.buf.len());
                    self.reader.insert(len).copy_from_slice(&self.buf[..len]);
                    self.reader.notify_read(len);
                    self.buf = &self.buf[len..];
                }
                Ok(LinearReadEvent::Record { data, opcode }) => match opcode {
                    mcap::records::op::CHANNEL => match channel(data) {
                        Ok((id, topic)) => {
                            self.topics.insert(id, topic);
                        }
                        Err(e) => return Some(Err(e)),
                    },
                    mcap::records::op::MESSAGE => {
                        let Some((channel_id, sequence, log_time, payload)) = message(data) else {
                            return Some(Err(invalid(format!(
                                "a message record of {} bytes (a message has 22 at least)",
                                data.len()
                            ))));
                        };
                        let Some(topic) = self.topics.get(&channel_id) else {
                            return Some(Err(mcap::McapError::UnknownChannel(
                                sequence, channel_id,
                            )));
                        };
                        return Some(Ok((topic.clone(), log_time, payload.to_vec())));
                    }
                    // Header, schemas, statistics, indexes, metadata, attachments: not needed,
                    // so not parsed (the crate's parser reserves whatever a string's length
                    // prefix claims: 4 GiB for a header record of 6 KiB, found by the fuzz
                    // target).
                    _ => {}
                },
                Err(e) => return Some(Err(e)),
            }
        }
        None
    }
}

fn invalid(why: String) -> mcap::McapError {
    mcap::McapError::Io(std::io::Error::new(std::io::ErrorKind::InvalidData, why))
}

/// A channel record's id and topic (MCAP spec: id u16, schema id u16, topic as a u32 length
/// and UTF-8 bytes, then fields not needed here), each length checked against the record.
fn channel(body: &[u8]) -> Result<(u16, String), mcap::McapError> {
    let short = || {
        invalid(format!(
            "a channel record of {} bytes is too short",
            body.len()
        ))
    };
    let id = u16::from_le_bytes(
        body.get(0..2)
            .ok_or_else(short)?
            .try_into()
            .expect("2 bytes"),
    );
    let len = u32::from_le_bytes(
        body.get(4..8)
            .ok_or_else(short)?
            .try_into()
            .expect("4 bytes"),
    );
    let topic = usize::try_from(len)
        .ok()
        .and_then(|n| body.get(8..8usize.checked_add(n)?))
        .ok_or_else(|| {
            invalid(format!(
                "a channel topic of {len} bytes in a record of {} bytes",
                body.len()
            ))
        })?;
    let topic = std::str::from_utf8(topic)
        .map_err(|e| invalid(format!("a channel topic that is not UTF-8: {e}")))?;
    Ok((id, topic.to_string()))
}

/// A message record's channel id, sequence, log time (ns) and payload (MCAP spec: u16, u32,
/// u64 log time, u64 publish time, then the payload to the end of the record).
fn message(body: &[u8]) -> Option<(u16, u32, u64, &[u8])> {
    let channel_id = u16::from_le_bytes(body.get(0..2)?.try_into().ok()?);
    let sequence = u32::from_le_bytes(body.get(2..6)?.try_into().ok()?);
    let log_time = u64::from_le_bytes(body.get(6..14)?.try_into().ok()?);
    Some((channel_id, sequence, log_time, body.get(22..)?))
}

/// The records of an MCAP file's bytes, in file order; the magic is checked here, each
/// message when the iterator reaches it (a file cut short yields the messages before the
/// cut, then the error).
pub fn records(
    bytes: &[u8],
) -> Result<impl Iterator<Item = Result<Record, ImportError>> + '_, ImportError> {
    if !bytes.starts_with(mcap::MAGIC) {
        return Err(ImportError::NotMcap);
    }
    Ok(Messages::new(bytes).enumerate().map(|(i, m)| {
        let index = i as u64;
        let (topic, log_time, data) = m.map_err(|why| ImportError::Broken { index, why })?;
        if !TOPICS.contains(&topic.as_str()) {
            return Err(ImportError::Topic { index, topic });
        }
        let sample = sample_of(&topic, &data).map_err(|why| ImportError::Message {
            index,
            topic: topic.clone(),
            why,
        })?;
        Ok(Record {
            t_recv_ns: log_time,
            sample,
        })
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mcap_export::{McapSink, json_schema, message_of};
    use hil_common::samples::stats_source;

    /// Every number of every schema has its entry in `float_field`: a float added to a
    /// sample type without it would make its `null` unreadable.
    #[test]
    fn every_float_of_the_schemas_comes_back_from_null() {
        let types: [(Sample, serde_json::Value); 4] = [
            (
                Sample::Sensor(Default::default()),
                json_schema::<SensorSample>(),
            ),
            (
                Sample::Command(Default::default()),
                json_schema::<ActuatorCommand>(),
            ),
            (
                Sample::Setpoint(Default::default()),
                json_schema::<Setpoint>(),
            ),
            (Sample::Stats(Default::default()), json_schema::<Stats>()),
        ];
        let mut seen = 0;
        for (mut s, schema) in types {
            for (name, p) in schema["properties"].as_object().unwrap() {
                if p["type"] == serde_json::json!(["number", "null"]) {
                    assert!(float_field(&mut s, name).is_some(), "{s:?}: {name}");
                    seen += 1;
                }
            }
        }
        assert_eq!(seen, 7, "y, u_applied, u, du, y_r, value, safe_u");
    }

    /// Every finite float comes back bit for bit (serde_json's default parser is off by an
    /// ulp now and then, e.g. for −0.9869259949947059 of a recorded u_applied: the crate
    /// needs its `float_roundtrip` feature, or a replay from MCAP is not the record).
    #[test]
    fn floats_come_back_bit_for_bit() {
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut values = vec![
            -0.9869259949947059,
            0.1 + 0.2,
            1e-300,
            f64::MIN_POSITIVE,
            -0.0,
        ];
        for _ in 0..10_000 {
            // xorshift64: any bit pattern that is a finite float.
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let v = f64::from_bits(x);
            if v.is_finite() {
                values.push(v);
            }
            values.push((x >> 11) as f64 / (1u64 << 53) as f64 * 4.0 - 2.0);
        }
        for v in values {
            let s = Sample::Sensor(SensorSample {
                y: v,
                u_applied: -v,
                ..Default::default()
            });
            let Sample::Sensor(b) = sample_of("/sensor", &message_of(&s).unwrap()).unwrap() else {
                unreachable!()
            };
            assert_eq!(
                (b.y.to_bits(), b.u_applied.to_bits()),
                (v.to_bits(), (-v).to_bits()),
                "{v:e}"
            );
        }
    }

    #[test]
    fn records_round_trip_through_mcap_with_nan_as_null() {
        let recs: Vec<Record> = (0..20u64)
            .flat_map(|k| {
                [
                    Record {
                        t_recv_ns: 100 + 10 * k,
                        sample: Sample::Sensor(SensorSample {
                            seq: k,
                            k,
                            y: if k == 3 { f64::NAN } else { 0.5 * k as f64 },
                            ..Default::default()
                        }),
                    },
                    Record {
                        t_recv_ns: 105 + 10 * k,
                        sample: Sample::Stats(Stats {
                            source: if k % 2 == 0 {
                                stats_source::CONTROLLER
                            } else {
                                stats_source::PLANT
                            },
                            safe_u: f64::INFINITY,
                            ..Default::default()
                        }),
                    },
                ]
            })
            .collect();
        let mut buf = std::io::Cursor::new(Vec::new());
        let mut sink = McapSink::new(&mut buf).unwrap();
        for r in &recs {
            sink.write(r).unwrap();
        }
        sink.finish(std::path::Path::new("/nonexistent"), Default::default())
            .unwrap();
        let bytes = buf.into_inner();
        let back: Vec<Record> = records(&bytes).unwrap().map(Result::unwrap).collect();
        assert_eq!(back.len(), recs.len());
        for (a, b) in recs.iter().zip(&back) {
            assert_eq!(a.t_recv_ns, b.t_recv_ns);
            // Equal as JSON (NaN and ∞ both null), and every null float is NaN.
            assert_eq!(
                message_of(&a.sample).unwrap(),
                message_of(&b.sample).unwrap()
            );
        }
        let Sample::Sensor(s) = back[6].sample else {
            panic!("{:?}", back[6])
        };
        assert!(s.y.is_nan());
        let Sample::Stats(s) = back[1].sample else {
            panic!()
        };
        assert!(s.safe_u.is_nan(), "∞ comes back as NaN");
        assert!(matches!(records(b"not mcap"), Err(ImportError::NotMcap)));
        // Cut short (here in the attachments after the one chunk): the messages before the
        // cut, then an error that counts them.
        let cut = &bytes[..bytes.len() / 2];
        let got: Vec<_> = records(cut).unwrap().collect();
        let whole = got.len() - 1;
        assert!(whole <= recs.len() && got[..whole].iter().all(Result::is_ok));
        let e = got[whole].as_ref().unwrap_err().to_string();
        assert!(
            e.starts_with(&format!(
                "the MCAP file breaks at message {whole} (the {whole} before it are whole): "
            )),
            "{e}"
        );
        let e = sample_of("/sensor", br#"{"k": null}"#).unwrap_err();
        assert!(e.contains("field `k` is null but not a float"), "{e}");
        let e = sample_of("/sensor", br#"{"y": 1.0}"#).unwrap_err();
        assert!(e.contains("missing field"), "{e}");
        assert!(sample_of("/nope", b"{}").unwrap_err().contains("/nope"));
    }
}
