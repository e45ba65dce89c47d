//! The `[plant.fmu]` table: a co-simulation FMU (FMI 2.0 or 3.0) as the plant, with the
//! mapping of the loop's u and y onto its variables.
//!
//! ```toml
//! [plant]
//! kind = "fmu"
//! u_range = [-2.0, 8.0]
//!
//! [plant.fmu]
//! file = "models/tank.fmu"          # relative to the scenario file
//! input = "u"                       # the actuator u (a Real/Float64 input)
//! output = "y"                      # the measurement y (a Real/Float64 output)
//! parameters = { K = 2.0, tau = 3.0 }
//! start = { y0 = 0.5 }
//! steps_per_period = 1              # DoStep calls per sampling period
//! record = ["x1"]                   # further outputs, written to fmu_outputs.csv
//! ```
//!
//! What the names mean is checked against the FMU's `modelDescription.xml` when the plant
//! is built (`hil_plant::fmu`); this table checks what it can without the file.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::error::ConfigError;

/// Most DoStep calls per sampling period (`plant.fmu.steps_per_period`): every tick makes
/// all of them, so the limit bounds the plant's work per tick.
pub const MAX_FMU_STEPS_PER_PERIOD: u32 = 1_000;

/// Most further outputs an FMU plant records (`plant.fmu.record`).
pub const MAX_FMU_RECORD: usize = 16;

/// Most entries of `plant.fmu.parameters` plus `plant.fmu.start`.
pub const MAX_FMU_SETTINGS: usize = 1_024;

/// A value set on an FMU variable before initialisation: a number, a boolean or a string.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum FmuValue {
    /// `true` / `false`, for Boolean variables.
    Bool(bool),
    /// An integer, for Integer (FMI 3: Int32) variables, or a Real one.
    Int(i64),
    /// A floating-point number, for Real (FMI 3: Float64) variables.
    Real(f64),
    /// A string, for String variables.
    Str(String),
}

impl std::fmt::Display for FmuValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FmuValue::Bool(b) => write!(f, "{b}"),
            FmuValue::Int(i) => write!(f, "{i}"),
            FmuValue::Real(x) => write!(f, "{x}"),
            FmuValue::Str(s) => write!(f, "{s:?}"),
        }
    }
}

/// `[plant.fmu]`: which FMU, and how the loop's u and y map onto its variables.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FmuSpec {
    /// The `.fmu` archive; a relative path is taken relative to the scenario file
    /// ([`crate::Scenario::from_file`] makes it absolute).
    pub file: PathBuf,
    /// Name of the FMU's input variable that receives the actuator command u.
    pub input: String,
    /// Name of the FMU's output variable read as the measurement y.
    pub output: String,
    /// Values of parameters (causality `parameter`), set before initialisation.
    #[serde(default)]
    pub parameters: BTreeMap<String, FmuValue>,
    /// Start values of other variables (inputs, states with an exact or approximate
    /// initial value), set before initialisation.
    #[serde(default)]
    pub start: BTreeMap<String, FmuValue>,
    /// DoStep calls per sampling period, each of Ts / N seconds (default 1).
    #[serde(default = "default_steps_per_period")]
    pub steps_per_period: u32,
    /// Further outputs (at most [`MAX_FMU_RECORD`]) written with their tick to
    /// `fmu_outputs.csv` in the run directory.
    #[serde(default)]
    pub record: Vec<String>,
    /// Instantiate with logging on and debug logging for every category (the FMU's
    /// messages go to `plant.log`); off by default, when FMUs still report errors.
    #[serde(default)]
    pub logging: bool,
    /// Shared libraries loaded (globally, `RTLD_GLOBAL`) before the FMU's own, for FMUs
    /// that use a library without linking it: a `pythonfmu` FMU needs the shared
    /// `libpython3.X.so.1.0` of the Python it was built with. Each is an absolute path, or
    /// a bare file name that the dynamic loader looks up (`LD_LIBRARY_PATH`, the system's
    /// directories).
    #[serde(default)]
    pub preload: Vec<PathBuf>,
    /// Longest time one tick's DoStep calls may take before the plant ends itself as hung,
    /// seconds of wall clock (default [`default_step_timeout_s`]).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub step_timeout_s: Option<f64>,
}

/// Fewest seconds of the default DoStep timeout.
pub const MIN_DEFAULT_STEP_TIMEOUT_S: f64 = 5.0;

/// The default of `plant.fmu.step_timeout_s`: 20 sampling periods of plant time (a DoStep
/// that takes that long has missed 20 deadlines even in real time), and at least
/// [`MIN_DEFAULT_STEP_TIMEOUT_S`] (a lockstep or scaled run of a fast FMU on a loaded host).
pub fn default_step_timeout_s(ts: f64) -> f64 {
    (20.0 * ts).max(MIN_DEFAULT_STEP_TIMEOUT_S)
}

fn default_steps_per_period() -> u32 {
    1
}

/// The keys of a scenario that name a file relative to the scenario's directory, as paths
/// of table names and the key: what [`rebase_text`] rebases.
pub const REBASED_PATH_KEYS: &[&[&str]] = &[
    &["plant", "fmu", "file"],
    &["plant", "carma", "file"],
    &["plant", "opcua", "security", "certificate"],
    &["plant", "opcua", "security", "private_key"],
    &["plant", "opcua", "security", "trusted_server_certs"],
    &["plant", "opcua", "user", "password_file"],
];

/// The text of a scenario file with every relative file of [`REBASED_PATH_KEYS`]
/// (`plant.fmu.file`, `plant.carma.file`) made relative to `base` (the original file's
/// directory), for a copy of the scenario written elsewhere (the run directory's
/// `scenario.toml`); `None` when there is nothing to change. Only the strings' spans are
/// replaced: the rest of the text, comments included, stays as written.
pub fn rebase_text(text: &str, base: &Path) -> Option<String> {
    let root = toml::de::DeTable::parse(text).ok()?;
    let mut edits = Vec::new();
    for keys in REBASED_PATH_KEYS {
        let Some((first, rest)) = keys.split_first() else {
            continue;
        };
        let mut value = root.get_ref().get(*first);
        for k in rest {
            value = value.and_then(|v| v.get_ref().get(*k));
        }
        let Some(value) = value else { continue };
        let Some(file) = value.get_ref().as_str() else {
            continue;
        };
        if Path::new(file).is_absolute() {
            continue;
        }
        let absolute = std::path::absolute(base.join(file)).ok()?;
        let quoted = toml::Value::String(absolute.display().to_string()).to_string();
        edits.push((value.span(), quoted));
    }
    if edits.is_empty() {
        return None;
    }
    // From the end, so that the earlier spans stay where they were.
    edits.sort_by_key(|(span, _)| std::cmp::Reverse(span.start));
    let mut out = text.to_string();
    for (span, quoted) in edits {
        out.replace_range(span, &quoted);
    }
    Some(out)
}

impl FmuSpec {
    /// Make a relative `file` relative to `base` (the scenario file's directory).
    pub fn resolve(&mut self, base: &Path) {
        if self.file.is_relative() {
            self.file = base.join(&self.file);
        }
    }

    /// The checks that need no FMU: names given, sizes within their limits.
    pub fn validate(&self, origin: &str, at: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, value: String, reason: String| {
            Err(ConfigError::invalid(
                origin,
                &format!("{at}.{field}"),
                value,
                &reason,
            ))
        };
        if self.file.as_os_str().is_empty() {
            return bad("file", "\"\"".into(), "names the .fmu archive".into());
        }
        for (field, name) in [("input", &self.input), ("output", &self.output)] {
            // Each name is a variable of the FMU.
            if name.trim().is_empty() {
                return bad(
                    field,
                    format!("{name:?}"),
                    "names a variable of the FMU".into(),
                );
            }
        }
        if self.steps_per_period == 0 || self.steps_per_period > MAX_FMU_STEPS_PER_PERIOD {
            return bad(
                "steps_per_period",
                self.steps_per_period.to_string(),
                format!(
                    "must be 1..={MAX_FMU_STEPS_PER_PERIOD} (MAX_FMU_STEPS_PER_PERIOD: each tick \
                     makes every DoStep call)"
                ),
            );
        }
        if self.record.len() > MAX_FMU_RECORD {
            return bad(
                "record",
                format!("{} names", self.record.len()),
                format!("at most {MAX_FMU_RECORD} (MAX_FMU_RECORD)"),
            );
        }
        let mut seen = std::collections::BTreeSet::new();
        for (i, r) in self.record.iter().enumerate() {
            if !seen.insert(r) {
                return bad(
                    &format!("record[{i}]"),
                    format!("{r:?}"),
                    "is named twice".into(),
                );
            }
        }
        let settings = self.parameters.len() + self.start.len();
        if settings > MAX_FMU_SETTINGS {
            return bad(
                "parameters",
                format!("{settings} values with start"),
                format!("at most {MAX_FMU_SETTINGS} (MAX_FMU_SETTINGS)"),
            );
        }
        for (field, map) in [("parameters", &self.parameters), ("start", &self.start)] {
            for (name, v) in map {
                if let FmuValue::Real(x) = v
                    && !x.is_finite()
                {
                    return bad(
                        &format!("{field}.{name}"),
                        x.to_string(),
                        "must be finite".into(),
                    );
                }
            }
        }
        for (i, p) in self.preload.iter().enumerate() {
            if p.is_relative() && p.components().count() > 1 {
                return bad(
                    &format!("preload[{i}]"),
                    format!("{:?}", p.display().to_string()),
                    "must be an absolute path or a bare library name (the loader's search path finds it)".into(),
                );
            }
        }
        if let Some(t) = self.step_timeout_s
            && !(t.is_finite() && (0.001..=3600.0).contains(&t))
        {
            return bad(
                "step_timeout_s",
                t.to_string(),
                "must be 0.001..=3600 seconds".into(),
            );
        }
        if let Some(name) = self.parameters.keys().find(|n| self.start.contains_key(*n)) {
            return bad(
                &format!("start.{name}"),
                self.start[name].to_string(),
                "is also in parameters: give each variable one value".into(),
            );
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_relative_fmu_file_is_rebased_and_nothing_else_changes() {
        let text = "# a comment\n[plant]\nkind = \"fmu\"\n[plant.fmu]\nfile = 'models/t.fmu' # here\ninput = \"u\"\n";
        let out = rebase_text(text, Path::new("/base/dir")).unwrap();
        assert_eq!(
            out,
            "# a comment\n[plant]\nkind = \"fmu\"\n[plant.fmu]\nfile = \"/base/dir/models/t.fmu\" # here\ninput = \"u\"\n"
        );
        assert_eq!(
            rebase_text(&out, Path::new("/elsewhere")),
            None,
            "absolute stays"
        );
        assert_eq!(
            rebase_text("[plant]\nkind = \"cstr\"\n", Path::new("/b")),
            None
        );
    }

    #[test]
    fn every_path_key_is_rebased_a_carma_model_file_too() {
        let text = "[plant]\nkind = \"carma\"\n[plant.carma]\nfile = \"ident/model.toml\"\nseed = 1\n\
                    [plant.fmu]\nfile = \"/abs/t.fmu\"\n";
        let out = rebase_text(text, Path::new("/base")).unwrap();
        assert_eq!(
            out,
            "[plant]\nkind = \"carma\"\n[plant.carma]\nfile = \"/base/ident/model.toml\"\nseed = 1\n\
             [plant.fmu]\nfile = \"/abs/t.fmu\"\n"
        );
        // Both at once (validation refuses such a scenario, the rebase does not care), in
        // an inline table, and the later span first in the text.
        let text = "plant = { carma = { file = 'm.toml' }, fmu = { file = \"x/t.fmu\" } }\n";
        assert_eq!(
            rebase_text(text, Path::new("/b")).unwrap(),
            "plant = { carma = { file = \"/b/m.toml\" }, fmu = { file = \"/b/x/t.fmu\" } }\n"
        );
        // Not a string, or not TOML: nothing to do.
        assert_eq!(
            rebase_text("[plant.carma]\nfile = 3\n", Path::new("/b")),
            None
        );
        assert_eq!(rebase_text("[plant\n", Path::new("/b")), None);
    }
}
