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
