//! Shared vocabulary of the HIL stack.
//!
//! - [`scenario`]: scenario files (model, law, tuning, plant, reference, events);
//! - [`error`]: configuration errors naming file, field and value;
//! - [`trajectory`]: the `trajectory.csv` record shared by simulator and monitor;
//! - [`samples`]: the zero-copy sample types exchanged between processes.

pub mod error;
pub mod samples;
pub mod scenario;
pub mod trajectory;

pub use error::ConfigError;
pub use scenario::{ReferenceSchedule, Scenario};
