//! `samples.bin`: every sample the monitor received, in order of reception.
//!
//! Layout: the 8-byte magic [`MAGIC`], then records, each a little-endian `u32` length in
//! bytes followed by that many bytes of a bincode 2 (serde, `config::standard()`) encoded
//! [`Record`]. Records are self-contained, so a file cut short by a killed run reads up to
//! its last whole record ([`RecordError::Truncated`] names the offset of the partial one).

use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{self, BufReader, BufWriter, Read, Write};
use std::path::Path;

/// First bytes of every `samples.bin` (format version 1).
pub const MAGIC: &[u8; 8] = b"HILSMP1\n";

/// Largest record accepted by the reader, bytes (a length above it means a corrupt file).
pub const MAX_RECORD_LEN: u32 = 64 * 1024;

/// One sample of any of the stack's services.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Sample {
    /// From the plant's sensor service.
    Sensor(SensorSample),
    /// From the controller's command service.
    Command(ActuatorCommand),
    /// From the setpoint service.
    Setpoint(Setpoint),
    /// From the stats service (plant or controller).
    Stats(Stats),
}

impl Sample {
    /// Whether the loop's processes published it (sensor samples, commands, stats), as
    /// opposed to a setpoint that any tool may send.
    pub fn is_from_loop(&self) -> bool {
        !matches!(self, Sample::Setpoint(_))
    }
}

/// A sample with the time the monitor took it from its subscriber.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// Receive time, CLOCK_MONOTONIC ns.
    pub t_recv_ns: u64,
    /// The sample.
    pub sample: Sample,
}

/// Errors reading or writing `samples.bin`.
#[derive(Debug, thiserror::Error)]
pub enum RecordError {
    /// The underlying file failed.
    #[error("samples.bin I/O: {0}")]
    Io(#[from] io::Error),
    /// The file does not start with [`MAGIC`].
    #[error("not a samples.bin file (bad magic {found:?})")]
    BadMagic {
        /// The first bytes found.
        found: Vec<u8>,
    },
    /// A record could not be encoded.
    #[error("cannot encode record: {0}")]
    Encode(#[from] bincode::error::EncodeError),
    /// A record could not be decoded.
    #[error("corrupt record at byte {offset}: {source}")]
    Decode {
        /// Offset of the record's length prefix, bytes.
        offset: u64,
        /// What bincode said.
        source: bincode::error::DecodeError,
    },
    /// A length prefix beyond [`MAX_RECORD_LEN`], or a record with trailing bytes.
    #[error("corrupt record at byte {offset}: {why}")]
    Corrupt {
        /// Offset of the record's length prefix, bytes.
        offset: u64,
        /// What was wrong.
        why: String,
    },
    /// The file ends inside a record (a killed run).
    #[error("file ends inside the record at byte {offset}")]
    Truncated {
        /// Offset of the partial record's length prefix, bytes.
        offset: u64,
    },
}

impl RecordError {
    /// Where the file breaks: the offset of the record that could not be read, bytes
    /// (`None` for an error that is not about one record).
    pub fn offset(&self) -> Option<u64> {
        match self {
            RecordError::Decode { offset, .. }
            | RecordError::Corrupt { offset, .. }
            | RecordError::Truncated { offset } => Some(*offset),
            _ => None,
        }
    }
}

fn config() -> bincode::config::Configuration {
    bincode::config::standard()
}

/// Appends [`Record`]s to a stream.
#[derive(Debug)]
pub struct RecordWriter<W: Write> {
    w: W,
    records: u64,
}

impl RecordWriter<BufWriter<File>> {
    /// Create (truncate) `path` and write the magic.
    pub fn create(path: &Path) -> Result<Self, RecordError> {
        Self::new(BufWriter::new(File::create(path)?))
    }

    /// Continue the record at `path` after its first `len` bytes (the magic and whole
    /// records, as [`RecordReader::offset`] counted them): whatever follows, a record cut by
    /// a killed writer, is cut off; new records go after it.
    pub fn append(path: &Path, len: u64) -> Result<Self, RecordError> {
        let f = std::fs::OpenOptions::new().write(true).open(path)?;
        f.set_len(len)?;
        let mut w = BufWriter::new(f);
        io::Seek::seek(&mut w, io::SeekFrom::End(0))?;
        Ok(Self { w, records: 0 })
    }
}

impl<W: Write> RecordWriter<W> {
    /// Start a stream on `w` (writes the magic).
    pub fn new(mut w: W) -> Result<Self, RecordError> {
        w.write_all(MAGIC)?;
        Ok(Self { w, records: 0 })
    }

    /// Append one record.
    pub fn write(&mut self, rec: &Record) -> Result<(), RecordError> {
        let bytes = bincode::serde::encode_to_vec(rec, config())?;
        let len = u32::try_from(bytes.len())
            .ok()
            .filter(|&l| l <= MAX_RECORD_LEN)
            .ok_or_else(|| RecordError::Corrupt {
                offset: 0,
                why: format!("record of {} bytes is too large", bytes.len()),
            })?;
        self.w.write_all(&len.to_le_bytes())?;
        self.w.write_all(&bytes)?;
        self.records += 1;
        Ok(())
    }

    /// Records written so far.
    pub fn records(&self) -> u64 {
        self.records
    }

    /// Push buffered bytes to the file.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        self.w.flush()?;
        Ok(())
    }

    /// Flush and give back the stream.
    pub fn into_inner(mut self) -> Result<W, RecordError> {
        self.w.flush()?;
        Ok(self.w)
    }
}

/// Reads [`Record`]s back; an iterator of `Result<Record, RecordError>` that ends after the
/// first error.
#[derive(Debug)]
pub struct RecordReader<R: Read> {
    r: R,
    offset: u64,
    done: bool,
}

impl RecordReader<BufReader<File>> {
    /// Open `path` and check the magic.
    pub fn open(path: &Path) -> Result<Self, RecordError> {
        Self::new(BufReader::new(File::open(path)?))
    }
}

impl<R: Read> RecordReader<R> {
    /// Check the magic at the start of `r`.
    pub fn new(mut r: R) -> Result<Self, RecordError> {
        let mut magic = [0u8; 8];
        let n = read_full(&mut r, &mut magic)?;
        if n != magic.len() || &magic != MAGIC {
            return Err(RecordError::BadMagic {
                found: magic[..n].to_vec(),
            });
        }
        Ok(Self {
            r,
            offset: MAGIC.len() as u64,
            done: false,
        })
    }

    /// Bytes read so far as the magic and whole records: where the next record starts (or
    /// where a partial or corrupt one did).
    pub fn offset(&self) -> u64 {
        self.offset
    }

    fn next_record(&mut self) -> Result<Option<Record>, RecordError> {
        let at = self.offset;
        let mut len = [0u8; 4];
        match read_full(&mut self.r, &mut len)? {
            0 => return Ok(None),
            4 => {}
            _ => return Err(RecordError::Truncated { offset: at }),
        }
        let len = u32::from_le_bytes(len);
        if len > MAX_RECORD_LEN {
            return Err(RecordError::Corrupt {
                offset: at,
                why: format!("length {len} exceeds {MAX_RECORD_LEN}"),
            });
        }
        let mut body = vec![0u8; len as usize];
        if read_full(&mut self.r, &mut body)? != body.len() {
            return Err(RecordError::Truncated { offset: at });
        }
        let (rec, used) = bincode::serde::decode_from_slice::<Record, _>(&body, config())
            .map_err(|source| RecordError::Decode { offset: at, source })?;
        if used != body.len() {
            return Err(RecordError::Corrupt {
                offset: at,
                why: format!("{} trailing bytes", body.len() - used),
            });
        }
        self.offset += 4 + u64::from(len);
        Ok(Some(rec))
    }
}

impl<R: Read> Iterator for RecordReader<R> {
    type Item = Result<Record, RecordError>;
    fn next(&mut self) -> Option<Self::Item> {
        if self.done {
            return None;
        }
        match self.next_record() {
            Ok(Some(r)) => Some(Ok(r)),
            Ok(None) => {
                self.done = true;
                None
            }
            Err(e) => {
                self.done = true;
                Some(Err(e))
            }
        }
    }
}

/// Read a whole `samples.bin`; any partial or corrupt record is an error.
pub fn read_file(path: &Path) -> Result<Vec<Record>, RecordError> {
    RecordReader::open(path)?.collect()
}

/// Read as many bytes as `buf` holds unless the stream ends first; returns the count.
fn read_full<R: Read>(r: &mut R, buf: &mut [u8]) -> io::Result<usize> {
    let mut n = 0;
    while n < buf.len() {
        match r.read(&mut buf[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn some_records() -> Vec<Record> {
        vec![
            Record {
                t_recv_ns: 10,
                sample: Sample::Sensor(SensorSample {
                    seq: 0,
                    k: 0,
                    t_sched_ns: 1_000,
                    t_pub_ns: 1_050,
                    y: 0.1 + 0.2,
                    u_applied: -1e-300,
                    flags: 3,
                    ..Default::default()
                }),
            },
            Record {
                t_recv_ns: 20,
                sample: Sample::Command(ActuatorCommand {
                    k: 0,
                    u: f64::MAX,
                    du: 1.0 / 3.0,
                    y_r: 1.0,
                    compute_ns: 777,
                    ..Default::default()
                }),
            },
            Record {
                t_recv_ns: 30,
                sample: Sample::Setpoint(Setpoint {
                    seq: 4,
                    t_ns: u64::MAX,
                    value: 3.0,
                    hold: hil_common::samples::setpoint_hold::FOR_GOOD,
                }),
            },
            Record {
                t_recv_ns: u64::MAX,
                sample: Sample::Stats(Stats {
                    source: 2,
                    final_sample: 1,
                    compute_ns_max: 99,
                    ..Default::default()
                }),
            },
        ]
    }

    fn encode(recs: &[Record]) -> Vec<u8> {
        let mut w = RecordWriter::new(Vec::new()).unwrap();
        for r in recs {
            w.write(r).unwrap();
        }
        assert_eq!(w.records(), recs.len() as u64);
        w.into_inner().unwrap()
    }

    #[test]
    fn round_trip_is_exact() {
        let recs = some_records();
        let bytes = encode(&recs);
        let back: Vec<Record> = RecordReader::new(&bytes[..])
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        assert_eq!(back, recs);
        match back[0].sample {
            Sample::Sensor(s) => assert_eq!(s.y.to_bits(), (0.1f64 + 0.2).to_bits()),
            _ => panic!("first record is the sensor sample"),
        }
    }

    #[test]
    fn round_trip_through_a_file() {
        let dir = std::env::temp_dir().join(format!("hil-monitor-rec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("samples.bin");
        let mut w = RecordWriter::create(&path).unwrap();
        for r in some_records() {
            w.write(&r).unwrap();
        }
        w.flush().unwrap();
        assert_eq!(read_file(&path).unwrap(), some_records());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_cut_file_reads_up_to_its_last_whole_record() {
        let recs = some_records();
        let bytes = encode(&recs);
        let cut = &bytes[..bytes.len() - 3];
        let mut it = RecordReader::new(cut).unwrap();
        for r in &recs[..3] {
            assert_eq!(&it.next().unwrap().unwrap(), r);
        }
        match it.next() {
            Some(Err(RecordError::Truncated { offset })) => assert!(offset > 8),
            other => panic!("expected a truncation, got {other:?}"),
        }
        assert!(it.next().is_none());
    }

    #[test]
    fn a_record_continues_after_its_last_whole_record() {
        let dir = std::env::temp_dir().join(format!("hil-monitor-app-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("samples.bin");
        let recs = some_records();
        let bytes = encode(&recs[..2]);
        // A third record cut after 3 of its bytes, as a SIGKILL mid-write leaves it.
        let third = encode(&recs[2..3]);
        let mut cut = bytes.clone();
        cut.extend_from_slice(&third[MAGIC.len()..MAGIC.len() + 3]);
        std::fs::write(&path, &cut).unwrap();
        let mut it = RecordReader::open(&path).unwrap();
        assert!(it.next().unwrap().is_ok() && it.next().unwrap().is_ok());
        let whole = it.offset();
        assert_eq!(whole, bytes.len() as u64);
        assert!(matches!(
            it.next(),
            Some(Err(RecordError::Truncated { offset })) if offset == whole
        ));
        let mut w = RecordWriter::append(&path, whole).unwrap();
        w.write(&recs[2]).unwrap();
        w.write(&recs[3]).unwrap();
        w.flush().unwrap();
        assert_eq!(read_file(&path).unwrap(), recs);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_magic_is_refused() {
        assert!(matches!(
            RecordReader::new(&b"t,y_r,y,u,du\n"[..]),
            Err(RecordError::BadMagic { .. })
        ));
        assert!(matches!(
            RecordReader::new(&b"HIL"[..]),
            Err(RecordError::BadMagic { .. })
        ));
    }

    #[test]
    fn an_absurd_length_is_corrupt() {
        let mut bytes = MAGIC.to_vec();
        bytes.extend_from_slice(&u32::MAX.to_le_bytes());
        let mut it = RecordReader::new(&bytes[..]).unwrap();
        assert!(matches!(it.next(), Some(Err(RecordError::Corrupt { .. }))));
    }
}
