//! Shared vocabulary of the HIL stack.
//!
//! - [`scenario`]: scenario files (model, law, tuning, plant, reference, events);
//! - [`error`]: configuration errors naming file, field and value.

pub mod error;
pub mod scenario;

pub use error::ConfigError;
pub use scenario::{ReferenceSchedule, Scenario};
