//! The `[plant.carma]` table: an identified CARMA model as the plant (`[plant] kind =
//! "carma"`), read from a model file such as the `model.toml` that `hil identify` writes.
//!
//! ```toml
//! [plant]
//! kind = "carma"
//!
//! [plant.carma]
//! file = "ident/model.toml"   # relative to the scenario file
//! noise_variance = 0.0        # σ² of e(k); default: the file's noise_variance, else 0
//! seed = 7                    # of e(k); default: the scenario's seed
//! y_offset = 0.0              # the operating point of a deviation model (default 0)
//! u_offset = 0.0
//! ```
//!
//! The model is A(q⁻¹) (y(k) − y_offset) = q⁻ᵈ B(q⁻¹) (u(k) − u_offset) + C(q⁻¹) e(k)
//! (`hil_plant::carma`). What the file holds is checked when the plant is built; this table
//! checks what it can without the file.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::error::ConfigError;

/// `[plant.carma]`: which model file, and the noise and operating point it runs with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CarmaSpec {
    /// The model file (the keys `a`, `b`, `c`, `d` at top level or in a `[model]` table,
    /// or a scenario: its `[model]`); a relative path is taken relative to the scenario file
    /// ([`crate::Scenario::from_file`] makes it absolute).
    pub file: PathBuf,
    /// Variance σ² of the white Gaussian e(k) that drives C(q⁻¹), units of y²; none: the
    /// file's `noise_variance` (the residual variance `hil identify` records), else 0.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub noise_variance: Option<f64>,
    /// Seed of e(k); none: the scenario's `seed` (e(k) is drawn from its own stream, apart
    /// from the output noise of the scenario's noise events).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Output of the operating point the model was identified around, units of y: the
    /// plant measures y_offset + the model's deviation. `hil identify` fits raw data (no
    /// means removed), so a model it wrote needs none (0, the default).
    #[serde(default)]
    pub y_offset: f64,
    /// Input of the operating point, units of u: the model is driven by u − u_offset
    /// (default 0).
    #[serde(default)]
    pub u_offset: f64,
}

impl CarmaSpec {
    /// Make a relative `file` relative to `base` (the scenario file's directory).
    pub fn resolve(&mut self, base: &Path) {
        if self.file.is_relative() {
            self.file = base.join(&self.file);
        }
    }

    /// The checks that need no file: a file named, a finite variance >= 0, finite offsets;
    /// `at` prefixes the field names.
    pub fn validate(&self, origin: &str, at: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, value: String, reason: &str| {
            Err(ConfigError::invalid(
                origin,
                &format!("{at}.{field}"),
                value,
                reason,
            ))
        };
        if self.file.as_os_str().is_empty() {
            return bad(
                "file",
                "\"\"".into(),
                "names the model file (as `hil identify` writes model.toml)",
            );
        }
        if let Some(v) = self.noise_variance
            && !(v.is_finite() && v >= 0.0)
        {
            return bad(
                "noise_variance",
                v.to_string(),
                "must be a finite variance >= 0 (units of y²)",
            );
        }
        for (field, v) in [("y_offset", self.y_offset), ("u_offset", self.u_offset)] {
            if !v.is_finite() {
                return bad(field, v.to_string(), "must be finite");
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use crate::Scenario;
    use crate::scenario::{OverrunPolicy, PlantKind};
    use std::path::Path;

    const HEAD: &str = "[controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10\n";

    fn sc(extra: &str) -> Result<Scenario, String> {
        Scenario::from_toml_str(&format!("{HEAD}{extra}"), "c.toml").map_err(|e| e.to_string())
    }

    #[test]
    fn a_carma_plant_needs_its_table_and_only_it_takes_one() {
        let ok =
            sc("[plant]\nkind = \"carma\"\n[plant.carma]\nfile = \"ident/model.toml\"\n").unwrap();
        assert_eq!(ok.plant.kind, PlantKind::Carma);
        assert_eq!(ok.plant.kind.as_str(), "carma");
        assert!(ok.plant.kind.is_emulated() && !ok.plant.kind.is_builtin_cstr());
        assert_eq!(ok.plant.overrun_policy(), OverrunPolicy::Slip);
        let c = ok.plant.carma.as_ref().unwrap();
        assert_eq!(
            (c.noise_variance, c.seed, c.y_offset, c.u_offset),
            (None, None, 0.0, 0.0)
        );
        let e = sc("[plant]\nkind = \"carma\"\n").unwrap_err();
        assert!(e.contains("c.toml: field `plant.carma` = (missing)"), "{e}");
        let e = sc("[plant.carma]\nfile = \"m.toml\"\n").unwrap_err();
        assert!(
            e.contains(
                "field `plant.carma` = (a table): is read only with kind = \"carma\", not \"cstr\""
            ),
            "{e}"
        );
        let e = sc("[plant]\nkind = \"carma\"\n[plant.carma]\nfile = \"\"\n").unwrap_err();
        assert!(e.contains("field `plant.carma.file` = \"\""), "{e}");
        let e = sc(
            "[plant]\nkind = \"carma\"\n[plant.carma]\nfile = \"m.toml\"\nnoise_variance = -0.1\n",
        )
        .unwrap_err();
        assert!(
            e.contains("field `plant.carma.noise_variance` = -0.1: must be a finite variance >= 0"),
            "{e}"
        );
        let e = sc("[plant]\nkind = \"carma\"\n[plant.carma]\nfile = \"m.toml\"\ny_offset = inf\n")
            .unwrap_err();
        assert!(
            e.contains("field `plant.carma.y_offset` = inf: must be finite"),
            "{e}"
        );
        let e = sc("[plant]\nkind = \"carma\"\n[plant.carma]\nfile = \"m.toml\"\nnoise = 1.0\n")
            .unwrap_err();
        assert!(e.contains("noise") && e.contains("unknown field"), "{e}");
    }

    #[test]
    fn a_parameter_change_is_refused_on_a_carma_plant() {
        let e = sc("[plant]\nkind = \"carma\"\n[plant.carma]\nfile = \"m.toml\"\n\
                    [[events]]\nkind = \"param_change\"\nt = 1.0\nda = 0.07\nphi = 20.0\nb = 8.0\nbeta = 0.3\n")
        .unwrap_err();
        assert!(
            e.contains("field `events[0].kind` = \"param_change\"")
                && e.contains("plant.carma.file"),
            "{e}"
        );
        // Loads and noise are fine.
        assert!(
            sc(
                "[plant]\nkind = \"carma\"\n[plant.carma]\nfile = \"m.toml\"\n\
                    [[events]]\nkind = \"noise\"\nt = 1.0\nvariance = 0.01\n"
            )
            .is_ok()
        );
    }

    #[test]
    fn the_model_file_is_taken_from_the_scenario_directory() {
        let mut s =
            sc("[plant]\nkind = \"carma\"\n[plant.carma]\nfile = \"ident/model.toml\"\n").unwrap();
        s.resolve_paths(Path::new("scenarios/carma"));
        assert_eq!(
            s.plant.carma.as_ref().unwrap().file,
            Path::new("scenarios/carma/ident/model.toml")
        );
        let mut s =
            sc("[plant]\nkind = \"carma\"\n[plant.carma]\nfile = \"/abs/model.toml\"\n").unwrap();
        s.resolve_paths(Path::new("scenarios/carma"));
        assert_eq!(
            s.plant.carma.as_ref().unwrap().file,
            Path::new("/abs/model.toml")
        );
    }
}
