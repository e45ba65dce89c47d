//! Shared vocabulary of the HIL stack.
//!
//! - [`scenario`]: scenario files (model, law, tuning, plant, reference, events);
//! - [`error`]: configuration errors naming file, field and value;
//! - [`trajectory`]: the `trajectory.csv` record shared by simulator and monitor;
//! - [`samples`]: the zero-copy sample types exchanged between processes;
//! - [`histogram`]: saturating HDR latency histograms (ns) and their percentile summaries;
//! - [`clock`]: CLOCK_MONOTONIC time stamps, absolute sleeps and tick deadlines;
//! - [`services`]: service names and the iceoryx2 domain of one stack;
//! - [`transport`]: the only module that touches iceoryx2 (nodes, ports, waits, cleanup);
//! - [`transport_variant`]: beside it, the opt-in semaphore event variant and the bare
//!   iceoryx2 ping-pong port of the loop benchmark;
//! - [`launchfile`]: launch files of `hil run`;
//! - [`modbus_map`]: the register map of a Modbus TCP plant;
//! - [`rt`]: real-time settings of a process (policy, priority, CPUs, memory lock, timer
//!   slack): validation, application, flags, what was obtained.

pub mod clock;
pub mod error;
pub mod histogram;
pub mod launchfile;
pub mod modbus_map;
pub mod rt;
pub mod samples;
pub mod scenario;
pub mod services;
pub mod trajectory;
pub mod transport;
pub mod transport_variant;

pub use error::ConfigError;
pub use scenario::{ReferenceSchedule, Scenario};
