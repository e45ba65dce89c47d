//! Errors of the monitor.

use crate::plot::PlotError;
use crate::record::RecordError;
use std::io;
use std::path::PathBuf;

/// Everything that can stop the monitor from recording or reporting.
#[derive(Debug, thiserror::Error)]
pub enum MonitorError {
    /// The output directory or a file in it could not be created.
    #[error("cannot create {path}: {source}")]
    Create {
        /// The directory or file.
        path: PathBuf,
        /// The OS error.
        source: io::Error,
    },
    /// A file could not be written.
    #[error("cannot write {path}: {source}")]
    Write {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: io::Error,
    },
    /// `samples.bin` failed.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// A plot failed.
    #[error(transparent)]
    Plot(#[from] PlotError),
    /// The report could not be serialized.
    #[error("cannot serialize the report: {0}")]
    Json(#[from] serde_json::Error),
    /// The scenario file is unreadable or invalid.
    #[error(transparent)]
    Scenario(#[from] hil_common::ConfigError),
    /// The stack could not be reached over iceoryx2 (or its name is invalid).
    #[error("transport: {0}")]
    Transport(#[from] hil_common::transport::TransportError),
    /// A time scale that cannot work.
    #[error(transparent)]
    TimeMode(#[from] hil_common::time_mode::TimeScaleError),
    /// The metrics endpoint cannot be served (bad address, port in use).
    #[error("metrics: {0}")]
    Metrics(String),
    /// `--resume` found another run's record, or a corrupt one (see [`crate::resume`]).
    #[error("--resume: {0}")]
    Resume(#[from] crate::resume::ResumeError),
    /// A real-time setting was refused, or could not be obtained with `--rt-required`.
    #[error("real-time settings: {0}")]
    Rt(#[from] hil_common::rt::RtError),
}
