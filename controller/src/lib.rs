//! Control design and analysis for the HIL stack (pure math, no I/O).

pub mod indices;
