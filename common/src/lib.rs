//! Shared vocabulary of the HIL stack.
//!
//! - [`config`]: the configuration files, re-exported at the root:
//!   - [`scenario`]: scenario files (model, law, tuning, plant, reference, events);
//!   - [`launchfile`]: launch files of `hil run`;
//!   - [`modbus_map`]: the register map of a Modbus TCP plant;
//!   - [`opcua_map`]: the node map of an OPC UA plant;
//!   - [`error`]: configuration errors naming file, field and value;
//! - [`trajectory`]: the `trajectory.csv` record shared by simulator and monitor;
//! - [`samples`]: the zero-copy sample types exchanged between processes;
//! - [`histogram`]: saturating HDR latency histograms (ns) and their percentile summaries;
//! - [`clock`]: CLOCK_MONOTONIC time stamps, absolute sleeps, tick deadlines, the [`clock::Clock`]
//!   trait the loops take (with a manual clock for tests) and a throttle;
//! - [`seq`]: lost samples from publisher sequence numbers (restarts are not gaps);
//! - [`exit_code`]: the exit codes of the processes and `hil run` (out of space, ...);
//! - [`duration`]: durations written on a command line (`500ms`, `90s`, `30m`, `2h`);
//! - [`progress`]: the one live progress line of long commands on a terminal;
//! - [`services`]: service names and the iceoryx2 domain of one stack;
//! - [`transport`]: the only module that touches iceoryx2 (nodes, ports, waits, cleanup);
//! - [`rt`]: real-time settings of a process (policy, priority, CPUs, memory lock, timer
//!   slack): validation, application, flags, what was obtained.

/// `schemars`, for the JSON Schemas of the sample types (feature `schema`).
#[cfg(feature = "schema")]
pub use schemars;
pub mod clock;
pub mod config;
pub mod duration;
pub mod exit_code;
pub mod histogram;
pub mod progress;
pub mod rt;
pub mod samples;
pub mod seq;
pub mod services;
pub mod time_mode;
pub mod trajectory;
pub mod transport;
pub mod utc;

pub use config::{error, launchfile, modbus_map, opcua_map, scenario};
pub use error::ConfigError;
pub use scenario::{ReferenceSchedule, Scenario};
