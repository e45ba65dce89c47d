//! Configuration errors that name the file, the field and the offending value, and
//! [`from_toml`], the one way the configuration files are deserialized.

use std::fmt::Display;

use serde::de::DeserializeOwned;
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
    /// The file is larger than its limit (see [`crate::config::read`]).
    #[error("{file}: {size} bytes: at most {limit} bytes ({what})")]
    TooLarge {
        /// Path of the file.
        file: String,
        /// Its size, bytes.
        size: u64,
        /// The limit, bytes.
        limit: u64,
        /// The limit's constant.
        what: &'static str,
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

    /// A TOML parse or schema failure, in toml's own multi-line rendering (line, column,
    /// the line itself and a caret under the offending part).
    pub fn parse(file: &str, e: &toml::de::Error) -> Self {
        ConfigError::Parse {
            file: file.into(),
            reason: e.to_string().trim_end().to_string(),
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

/// Deserialize TOML `text` (from the file `origin`) into `T`.
///
/// A refusal keeps toml's multi-line rendering (line, column, the line and a caret) and adds
/// the dotted path of the field it is about (`field `controller.lamda``), and, for an
/// unknown key with one close known key, `did you mean `lambda`?`.
pub fn from_toml<T: DeserializeOwned>(text: &str, origin: &str) -> Result<T, ConfigError> {
    let de = toml::Deserializer::parse(text).map_err(|e| ConfigError::parse(origin, &e))?;
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        let inner = e.into_inner();
        let mut reason = inner.to_string().trim_end().to_string();
        if let Some(hint) = did_you_mean(inner.message()) {
            reason.push_str(&format!("\n{hint}"));
        }
        let file = if path.is_empty() || path == "." {
            origin.to_string()
        } else {
            format!("{origin}: field `{path}`")
        };
        ConfigError::Parse { file, reason }
    })
}

/// Shortest normalized Damerau-Levenshtein similarity of a suggested key (0..=1).
const MIN_SIMILARITY: f64 = 0.6;

/// `did you mean `x`?` for serde's `unknown field `k`, expected one of `a`, `b`` (or
/// `unknown variant ...`) when exactly one expected name is the closest and close enough.
fn did_you_mean(message: &str) -> Option<String> {
    let (head, expected) = message.split_once(", expected ")?;
    let unknown = head
        .strip_prefix("unknown field `")
        .or_else(|| head.strip_prefix("unknown variant `"))?
        .strip_suffix('`')?;
    let mut scored: Vec<(f64, &str)> = expected
        .split('`')
        .skip(1)
        .step_by(2)
        .map(|k| (strsim::normalized_damerau_levenshtein(unknown, k), k))
        .collect();
    scored.sort_by(|a, b| b.0.total_cmp(&a.0));
    match scored.as_slice() {
        [(best, k), rest @ ..]
            if *best >= MIN_SIMILARITY && rest.first().is_none_or(|(s, _)| s < best) =>
        {
            Some(format!("did you mean `{k}`?"))
        }
        _ => None,
    }
}

/// Where a map is: its file and the dotted path of its table (empty at the top level).
pub(crate) struct Table<'a> {
    /// The file, for messages.
    pub(crate) origin: &'a str,
    /// The dotted path of the table (`plant.modbus`), empty at the top level.
    pub(crate) at: &'a str,
}

impl Table<'_> {
    /// The dotted name of key `name` of this table.
    pub(crate) fn field(&self, name: &str) -> String {
        if self.at.is_empty() {
            name.to_string()
        } else {
            format!("{}.{name}", self.at)
        }
    }

    /// Refuse key `name` = `value` of this table: `reason` says what was expected.
    pub(crate) fn invalid<T>(
        &self,
        name: &str,
        value: impl Display,
        reason: &str,
    ) -> Result<T, ConfigError> {
        Err(ConfigError::invalid(
            self.origin,
            &self.field(name),
            value.to_string(),
            reason,
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Inner {
        law: String,
        lambda: Option<f64>,
        ny: Option<u32>,
    }

    #[derive(Debug, serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    #[allow(dead_code)]
    struct Outer {
        name: Option<String>,
        controller: Inner,
    }

    #[test]
    fn an_unknown_key_names_its_path_keeps_the_caret_and_suggests_the_close_key() {
        let text = "name = \"x\"\n[controller]\nlaw = \"uhpc\"\nlamda = 10.0\n";
        let e = from_toml::<Outer>(text, "typo.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.starts_with("typo.toml: field `controller.lamda`: "),
            "{e}"
        );
        assert!(e.contains("line 4, column 1"), "{e}");
        assert!(e.contains("\n4 | lamda = 10.0\n"), "{e}");
        assert!(e.contains("^^^^^"), "{e}");
        assert!(e.ends_with("did you mean `lambda`?"), "{e}");
    }

    #[test]
    fn no_suggestion_when_nothing_is_close_and_a_wrong_type_names_the_field() {
        let text = "[controller]\nlaw = \"uhpc\"\nzzzzzz = 1\n";
        let e = from_toml::<Outer>(text, "t.toml").unwrap_err().to_string();
        assert!(e.contains("`zzzzzz`") && !e.contains("did you mean"), "{e}");
        let text = "[controller]\nlaw = \"uhpc\"\nny = \"eighteen\"\n";
        let e = from_toml::<Outer>(text, "t.toml").unwrap_err().to_string();
        assert!(e.starts_with("t.toml: field `controller.ny`: "), "{e}");
        let e = from_toml::<Outer>("name = [\n", "s.toml")
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("s.toml: TOML parse error"), "{e}");
    }
}
