//! The `[model]` table: the design model the controller is computed from.

use serde::{Deserialize, Serialize};

/// CARMA/CARIMA design model `A y = q^-d B u + C ξ` (paper eq 1 / eq 13).
///
/// Coefficients are in powers of q^-1, q^0 first; `a[0]` and `c[0]` must be 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ModelSpec {
    /// A(q^-1), monic, q^0 first.
    pub a: Vec<f64>,
    /// B(q^-1), q^0 first (b[0] != 0 unless the delay is folded in).
    pub b: Vec<f64>,
    /// C(q^-1), monic, roots inside the unit circle.
    #[serde(default = "one")]
    pub c: Vec<f64>,
    /// Delay d >= 1, samples.
    #[serde(default = "one_usize")]
    pub d: usize,
    /// Incremental (CARIMA, eq 13) design: the law computes Δu (default true).
    #[serde(default = "yes")]
    pub incremental: bool,
}

fn one() -> Vec<f64> {
    vec![1.0]
}
fn one_usize() -> usize {
    1
}
fn yes() -> bool {
    true
}

impl Default for ModelSpec {
    /// The paper's identified CSTR model (section 5, Ts = 0.3 s).
    fn default() -> Self {
        Self {
            a: vec![1.0, -1.8419, 0.8422],
            b: vec![0.0900, -0.0888],
            c: vec![1.0, -0.0681, -0.0401],
            d: 1,
            incremental: true,
        }
    }
}

/// `[model]` with the rest of the file ignored (an identification run's `model.toml`
/// carries its fit statistics beside the table).
#[derive(Deserialize)]
struct Wrapped {
    model: ModelSpec,
}

impl ModelSpec {
    /// Parse and validate a model file (`hil design --model FILE`): the keys `a`, `b`, `c`,
    /// `d`, `incremental` at top level, or in a `[model]` table, or a scenario (a file with a
    /// `[controller]` table, validated as one: its `[model]`, the paper's when it has none).
    /// `origin` names the file in errors.
    pub fn from_model_file_str(
        text: &str,
        origin: &str,
    ) -> Result<Self, crate::config::error::ConfigError> {
        use crate::config::error::from_toml;
        let table: toml::Table = from_toml(text, origin)?;
        if table.contains_key("controller") {
            return Ok(super::Scenario::from_toml_str(text, origin)?.model);
        }
        let spec = if table.contains_key("model") {
            from_toml::<Wrapped>(text, origin)?.model
        } else {
            from_toml::<ModelSpec>(text, origin)?
        };
        spec.validate(origin)?;
        Ok(spec)
    }
}
