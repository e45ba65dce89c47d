//! The monitor of the HIL stack: it subscribes to every service of a stack, records every
//! sample, and writes the run's files. Everything but the subscription is plain code,
//! testable without iceoryx2.
//!
//! - [`seq`]: lost samples from publisher sequence numbers (restarts are not gaps);
//! - [`recorder`]: pairs sensor k with command k into trajectory rows, latency histograms,
//!   flag counts, per-process stats, live performance indices;
//! - [`record`]: `samples.bin`, length-delimited bincode records, writer and reader;
//! - [`csv`]: `trajectory.csv`, row by row;
//! - [`report`]: `report.json` / `report.md`;
//! - [`good_samples`]: the ticks with a good sensor sample, checked against the scenario's
//!   `[monitor] min_good_fraction`;
//! - [`plot`]: `trajectory.svg` and `latency.svg` (also for the offline simulator);
//! - [`chart`]: the figures of the project (panels, curves, ranges, legends under the axes,
//!   colours), for the run's plots, `hil soak`, `hil identify` and `hil paper`;
//! - [`session`]: a run directory with all of the above;
//! - [`resume`]: a restarted monitor continuing its run's `samples.bin`;
//! - [`already_recorded`]: the samples a restarted monitor receives again, dropped;
//! - [`output`]: failed writes as data (path, OS error, how much was lost) and the room
//!   kept for the report;
//! - [`say`]: stdout/stderr lines that never panic;
//! - [`metrics`]: live counters, gauges and histograms served to Prometheus over HTTP;
//! - [`pump`]: the wait / drain / record / stop loop over any [`pump::SampleSource`];
//! - [`source`]: the iceoryx2 subscriptions through `hil_common::transport`;
//! - [`cli`]: the command line of `hil-monitor`;
//! - [`replay`]: a record published again at its recorded pace (`hil replay`);
//! - [`mcap_export`]: `samples.bin` as an MCAP file (JSON messages with JSON Schemas), and
//!   the writer the monitor also uses live;
//! - [`mcap_import`]: an MCAP file of that layout read back into records (`null` floats NaN);
//! - [`record_file`]: a record on disk, `samples.bin` or MCAP, read from its start;
//! - [`error`]: the error type of the crate, [`MonitorError`].

pub mod already_recorded;
pub mod chart;
pub mod cli;
pub mod csv;
pub mod error;
pub mod good_samples;
pub mod mcap_export;
pub mod mcap_import;
pub mod metrics;
pub mod output;
pub mod plot;
pub mod pump;
pub mod record;
pub mod record_file;
pub mod recorder;
pub mod replay;
pub mod report;
pub mod resume;
pub mod say;
pub use hil_common::seq;
pub mod session;
pub mod source;

pub use error::MonitorError;
pub use plot::{PlotError, plot_latency, plot_trajectory};
pub use record::{Record, RecordReader, RecordWriter, Sample};
pub use recorder::{Recorder, RecorderConfig};
pub use report::{EndReason, Report, RunMeta, TimeMode};
pub use session::Session;
