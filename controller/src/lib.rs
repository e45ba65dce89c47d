//! Control design and analysis for the HIL stack (pure math, no I/O).

pub mod indices;
pub mod runtime;

pub use runtime::{ControlOutput, Controller, DesignError, phi_params};
