//! Design errors, naming the field and the value that cannot be designed for.

use thiserror::Error;

/// A design that cannot be made.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum DesignError {
    /// A parameter is out of its range.
    #[error("field `{field}` = {value}: {reason}")]
    Invalid {
        /// Dotted field name (`controller.ny`, `model.c`, ...).
        field: String,
        /// The rejected value.
        value: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A size beyond what the design computes in bounded time and memory
    /// (see [`crate::limits`]).
    #[error("field `{field}`{} = {value}: at most {limit} ({reason})", flag_suffix(*.flag))]
    TooLarge {
        /// Dotted field name (`controller.ny`, `model.a`, ...).
        field: String,
        /// The command-line flag that sets it, where there is one (`--ny`).
        flag: Option<&'static str>,
        /// The rejected value.
        value: String,
        /// The largest accepted value.
        limit: String,
        /// Which limit (its constant's name) and why it exists.
        reason: String,
    },
    /// A configuration error from the scenario file.
    #[error("{0}")]
    Config(String),
}

impl DesignError {
    /// An out-of-range field.
    pub fn field(field: &str, value: impl ToString, reason: impl Into<String>) -> Self {
        DesignError::Invalid {
            field: field.into(),
            value: value.to_string(),
            reason: reason.into(),
        }
    }

    /// Wrap a configuration error text.
    pub fn new(msg: impl Into<String>) -> Self {
        DesignError::Config(msg.into())
    }
}

fn flag_suffix(flag: Option<&'static str>) -> String {
    flag.map(|f| format!(" ({f})")).unwrap_or_default()
}
