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
/// carries its fit statistics beside the table), but for `noise_variance`.
#[derive(Deserialize)]
struct Wrapped {
    model: ModelSpec,
    #[serde(default)]
    noise_variance: Option<f64>,
}

/// A model file's keys at top level: those of [`ModelSpec`] and `noise_variance`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TopLevel {
    a: Vec<f64>,
    b: Vec<f64>,
    #[serde(default = "one")]
    c: Vec<f64>,
    #[serde(default = "one_usize")]
    d: usize,
    #[serde(default = "yes")]
    incremental: bool,
    #[serde(default)]
    noise_variance: Option<f64>,
}

/// A model file: the model, and the residual variance σ̂² of the identification that
/// produced it, when the file records one.
///
/// `noise_variance` (units of y²) is an optional top-level key (beside a `[model]` table
/// when the file has one): `hil identify` writes the variance of its fit's residuals there.
/// The design ignores it; a `[plant] kind = "carma"` plant on the file takes it as the
/// default variance of its e(k).
#[derive(Debug, Clone, PartialEq)]
pub struct ModelFile {
    /// The model, validated.
    pub model: ModelSpec,
    /// The file's `noise_variance`, as written (not checked beyond being a number).
    pub noise_variance: Option<f64>,
}

impl ModelFile {
    /// Parse and validate a model file: the keys `a`, `b`, `c`, `d`, `incremental` and
    /// `noise_variance` at top level, or a `[model]` table (and a top-level
    /// `noise_variance`), or a scenario (a file with a `[controller]` table, validated as
    /// one: its `[model]`, the paper's when it has none; no variance). `origin` names the
    /// file in errors.
    pub fn parse(text: &str, origin: &str) -> Result<Self, crate::config::error::ConfigError> {
        use crate::config::error::from_toml;
        let table: toml::Table = from_toml(text, origin)?;
        if table.contains_key("controller") {
            return Ok(Self {
                model: super::Scenario::from_toml_str(text, origin)?.model,
                noise_variance: None,
            });
        }
        let file = if table.contains_key("model") {
            let w = from_toml::<Wrapped>(text, origin)?;
            Self {
                model: w.model,
                noise_variance: w.noise_variance,
            }
        } else {
            let t = from_toml::<TopLevel>(text, origin)?;
            Self {
                model: ModelSpec {
                    a: t.a,
                    b: t.b,
                    c: t.c,
                    d: t.d,
                    incremental: t.incremental,
                },
                noise_variance: t.noise_variance,
            }
        };
        file.model.validate(origin)?;
        Ok(file)
    }
}

impl ModelSpec {
    /// Parse and validate a model file (`hil design --model FILE`): the keys `a`, `b`, `c`,
    /// `d`, `incremental` at top level, or in a `[model]` table, or a scenario (a file with a
    /// `[controller]` table, validated as one: its `[model]`, the paper's when it has none).
    /// A top-level `noise_variance` is accepted and ignored ([`ModelFile`]). `origin` names
    /// the file in errors.
    pub fn from_model_file_str(
        text: &str,
        origin: &str,
    ) -> Result<Self, crate::config::error::ConfigError> {
        Ok(ModelFile::parse(text, origin)?.model)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_model_file_may_record_its_noise_variance_and_the_design_ignores_it() {
        let top = "a = [1.0, -0.9]\nb = [0.1]\nc = [1.0, 0.2]\nd = 2\nnoise_variance = 0.005\n";
        let f = ModelFile::parse(top, "m.toml").unwrap();
        assert_eq!(f.noise_variance, Some(0.005));
        assert_eq!(f.model.d, 2);
        assert_eq!(
            ModelSpec::from_model_file_str(top, "m.toml").unwrap(),
            f.model
        );
        let wrapped = "noise_variance = 0.01\n[model]\na = [1.0, -0.9]\nb = [0.1]\n";
        let f = ModelFile::parse(wrapped, "m.toml").unwrap();
        assert_eq!(
            (f.noise_variance, f.model.c.clone()),
            (Some(0.01), vec![1.0])
        );
        let none = ModelFile::parse("a = [1.0]\nb = [1.0]\n", "m.toml").unwrap();
        assert_eq!(none.noise_variance, None);
        let sc = "[controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10\n";
        let f = ModelFile::parse(sc, "s.toml").unwrap();
        assert_eq!((f.model, f.noise_variance), (ModelSpec::default(), None));
        // Unknown keys are still refused, with a hint; a variance must be a number.
        let e = ModelFile::parse("a = [1.0]\nb = [1.0]\nnoise_varience = 1.0\n", "m.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("noise_varience") && e.contains("noise_variance"),
            "{e}"
        );
        let e = ModelFile::parse("a = [1.0]\nb = [1.0]\nnoise_variance = \"x\"\n", "m.toml")
            .unwrap_err()
            .to_string();
        assert!(e.contains("m.toml: field `noise_variance`"), "{e}");
        let e = ModelFile::parse("a = [2.0]\nb = [1.0]\nnoise_variance = 1.0\n", "m.toml")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("m.toml: field `model.a[0]` = 2: must be 1"),
            "{e}"
        );
    }
}
