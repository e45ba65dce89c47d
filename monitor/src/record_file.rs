//! A run's record on disk, whatever its container: a run directory (its `samples.bin`), a
//! `samples.bin` file, or an MCAP file (`.mcap`: `hil export`'s or the monitor's live
//! `samples.mcap`, read back by [`crate::mcap_import`]). [`RecordFile::records`] may be
//! called more than once: each call reads the record from its start.
//!
//! ```
//! use hil_monitor::record::{Record, RecordWriter, Sample};
//! use hil_monitor::record_file::RecordFile;
//! let dir = tempfile::tempdir().unwrap();
//! let mut w = RecordWriter::create(&dir.path().join("samples.bin")).unwrap();
//! w.write(&Record { t_recv_ns: 1, sample: Sample::Setpoint(Default::default()) }).unwrap();
//! w.flush().unwrap();
//! let f = RecordFile::open(dir.path()).unwrap();
//! assert_eq!(f.records().unwrap().count(), 1);
//! assert_eq!(f.records().unwrap().count(), 1, "read again from the start");
//! ```

use std::path::{Path, PathBuf};

use crate::mcap_import::{self, ImportError};
use crate::record::{Record, RecordError, RecordReader};

/// What is wrong with a record file (the path is the caller's to add).
#[derive(Debug, thiserror::Error)]
pub enum RecordFileError {
    /// A `samples.bin` that cannot be read or breaks.
    #[error(transparent)]
    Bin(#[from] RecordError),
    /// An MCAP file that cannot be read or breaks.
    #[error(transparent)]
    Mcap(#[from] ImportError),
    /// The file cannot be read at all.
    #[error("cannot read: {0}")]
    Io(#[from] std::io::Error),
    /// There is no such file.
    #[error("{} does not exist (a record is a run directory with its samples.bin, a samples.bin or an .mcap file)", path.display())]
    Missing {
        /// The file looked for.
        path: PathBuf,
    },
}

/// A record to read: `samples.bin` or MCAP.
#[derive(Debug)]
pub enum RecordFile {
    /// A `samples.bin` file.
    Bin(PathBuf),
    /// An MCAP file, read whole (its chunks are compressed and decoded one at a time).
    Mcap {
        /// The file.
        path: PathBuf,
        /// Its bytes.
        bytes: Vec<u8>,
    },
}

impl RecordFile {
    /// `path` as a record: a directory means its `samples.bin`, a name ending in `.mcap` an
    /// MCAP file, anything else a `samples.bin`. An MCAP file's magic is checked here.
    pub fn open(path: &Path) -> Result<Self, RecordFileError> {
        let path = if path.is_dir() {
            path.join(crate::session::files::SAMPLES_BIN)
        } else {
            path.to_path_buf()
        };
        if !path.is_file() {
            return Err(RecordFileError::Missing { path });
        }
        if path.extension().is_some_and(|e| e == "mcap") {
            let bytes = std::fs::read(&path)?;
            // The magic, checked now (the messages are read by `records`).
            let _ = mcap_import::records(&bytes)?;
            return Ok(Self::Mcap { path, bytes });
        }
        // Opened here once so that a missing or foreign file is refused at once.
        RecordReader::open(&path)?;
        Ok(Self::Bin(path))
    }

    /// The file read.
    pub fn path(&self) -> &Path {
        match self {
            Self::Bin(p) => p,
            Self::Mcap { path, .. } => path,
        }
    }

    /// The records from the start, in file order; a break ends them with its error.
    pub fn records(
        &self,
    ) -> Result<Box<dyn Iterator<Item = Result<Record, RecordFileError>> + '_>, RecordFileError>
    {
        Ok(match self {
            Self::Bin(p) => Box::new(RecordReader::open(p)?.map(|r| r.map_err(Into::into))),
            Self::Mcap { bytes, .. } => {
                Box::new(mcap_import::records(bytes)?.map(|r| r.map_err(Into::into)))
            }
        })
    }
}
