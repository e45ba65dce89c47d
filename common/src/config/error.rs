//! Configuration errors that name the file, the field and the offending value.

use thiserror::Error;

/// A file or argument that could not be accepted.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: cannot read: {reason}")]
    Io {
        /// Path of the file.
        file: String,
        /// OS error text.
        reason: String,
    },
    /// The file is not valid TOML or does not match the schema.
    #[error("{file}: {reason}")]
    Parse {
        /// Path of the file.
        file: String,
        /// Parser message (names the key and the line).
        reason: String,
    },
    /// A field holds a value that is out of its range.
    #[error("{file}: field `{field}` = {value}: {reason}")]
    Invalid {
        /// Path of the file, or `command line`.
        file: String,
        /// Dotted field name, e.g. `controller.ny`.
        field: String,
        /// The rejected value as written.
        value: String,
        /// What was expected.
        reason: String,
    },
}

impl ConfigError {
    /// An I/O failure reading `file`.
    pub fn io(file: &str, e: &std::io::Error) -> Self {
        ConfigError::Io {
            file: file.into(),
            reason: e.to_string(),
        }
    }

    /// A TOML parse or schema failure.
    pub fn parse(file: &str, e: &toml::de::Error) -> Self {
        ConfigError::Parse {
            file: file.into(),
            reason: e.to_string().trim_end().replace('\n', " | "),
        }
    }

    /// A value outside its range.
    pub fn invalid(file: &str, field: &str, value: String, reason: &str) -> Self {
        ConfigError::Invalid {
            file: file.into(),
            field: field.into(),
            value,
            reason: reason.into(),
        }
    }
}
