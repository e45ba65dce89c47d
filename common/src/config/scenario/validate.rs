//! The checks of a parsed scenario: one `validate` per table, called by
//! [`Scenario::validate`].

use super::{CstrParams, Event, Limits, ModelSpec, PlantKind, PlantSpec, Scenario};
use crate::config::error::ConfigError;

impl Scenario {
    /// Check every field; the error names file, field and value.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        let bad = |field: &str, value: String, why: &str| {
            Err(ConfigError::invalid(origin, field, value, why))
        };
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return bad(
                "ts",
                self.ts.to_string(),
                "must be a positive number of seconds",
            );
        }
        if self.samples == 0 {
            return bad("samples", "0".into(), "must be at least 1");
        }
        self.model.validate(origin)?;
        let c = &self.controller;
        if !(c.lambda.is_finite() && c.lambda >= 0.0) {
            return bad(
                "controller.lambda",
                c.lambda.to_string(),
                "must be a finite number >= 0",
            );
        }
        if let Some(ny) = c.ny
            && ny < self.model.d
        {
            return bad(
                "controller.ny",
                ny.to_string(),
                &format!("must be >= the delay d = {}", self.model.d),
            );
        }
        if let (Some(nu), ny) = (c.nu, c.ny) {
            if nu == 0 {
                return bad("controller.nu", "0".into(), "must be >= 1");
            }
            if let Some(ny) = ny
                && nu > ny
            {
                return bad(
                    "controller.nu",
                    nu.to_string(),
                    &format!("must be <= ny = {ny}"),
                );
            }
        }
        for (name, v) in [("kp", c.kp), ("ki", c.ki), ("kd", c.kd)] {
            if let Some(v) = v
                && !v.is_finite()
            {
                return bad(
                    &format!("controller.{name}"),
                    v.to_string(),
                    "must be finite",
                );
            }
        }
        if let Some(tf) = c.tf
            && !(tf.is_finite() && tf > 0.0)
        {
            return bad("controller.tf", tf.to_string(), "must be > 0 seconds");
        }
        c.limits.validate(origin)?;
        self.plant.validate(origin)?;
        if self.reference.steps.is_empty() {
            return bad("reference.steps", "[]".into(), "needs at least one step");
        }
        let mut last_t = f64::NEG_INFINITY;
        for (i, s) in self.reference.steps.iter().enumerate() {
            if !s.value.is_finite() {
                return bad(
                    &format!("reference.steps[{i}].value"),
                    s.value.to_string(),
                    "must be finite",
                );
            }
            if !s.t.is_finite() || s.t < last_t || s.t < 0.0 {
                return bad(
                    &format!("reference.steps[{i}].t"),
                    s.t.to_string(),
                    "times must be finite, >= 0 and non-decreasing",
                );
            }
            last_t = s.t;
        }
        if let Some(x) = &self.excitation {
            if !(x.amplitude.is_finite() && x.amplitude > 0.0) {
                return bad(
                    "excitation.amplitude",
                    x.amplitude.to_string(),
                    "must be a positive number",
                );
            }
            if x.hold == 0 {
                return bad("excitation.hold", "0".into(), "must be >= 1 sample");
            }
            if let Some(o) = x.offset
                && !o.is_finite()
            {
                return bad("excitation.offset", o.to_string(), "must be finite");
            }
        }
        for (i, e) in self.events.iter().enumerate() {
            let t = e.time();
            if !(t.is_finite() && t >= 0.0) {
                return bad(
                    &format!("events[{i}].t"),
                    t.to_string(),
                    "must be >= 0 seconds",
                );
            }
            match *e {
                Event::Load {
                    value,
                    fraction_of_setpoint,
                    ..
                } => match (value, fraction_of_setpoint) {
                    (Some(v), None) | (None, Some(v)) if v.is_finite() => {}
                    (Some(_), Some(_)) => {
                        return bad(
                            &format!("events[{i}]"),
                            "value and fraction_of_setpoint".into(),
                            "a load takes one of value or fraction_of_setpoint, not both",
                        );
                    }
                    (None, None) => {
                        return bad(
                            &format!("events[{i}]"),
                            "no magnitude".into(),
                            "a load needs value or fraction_of_setpoint",
                        );
                    }
                    (v, f) => {
                        return bad(
                            &format!("events[{i}].value"),
                            format!("{:?}", v.or(f)),
                            "must be finite",
                        );
                    }
                },
                Event::Noise { variance, .. } => {
                    if !(variance.is_finite() && variance >= 0.0) {
                        return bad(
                            &format!("events[{i}].variance"),
                            variance.to_string(),
                            "must be >= 0",
                        );
                    }
                }
                Event::ParamChange {
                    da, phi, b, beta, ..
                } => {
                    CstrParams { da, phi, b, beta }.validate(origin, &format!("events[{i}]"))?;
                }
            }
        }
        Ok(())
    }
}

impl ModelSpec {
    /// Check monic A and C, non-empty B, d >= 1, finite coefficients.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        for (name, p) in [
            ("model.a", &self.a),
            ("model.b", &self.b),
            ("model.c", &self.c),
        ] {
            if p.is_empty() {
                return Err(ConfigError::invalid(
                    origin,
                    name,
                    "[]".into(),
                    "needs at least one coefficient",
                ));
            }
            if let Some(v) = p.iter().find(|v| !v.is_finite()) {
                return Err(ConfigError::invalid(
                    origin,
                    name,
                    v.to_string(),
                    "coefficients must be finite",
                ));
            }
        }
        for (name, p) in [("model.a", &self.a), ("model.c", &self.c)] {
            if (p[0] - 1.0).abs() > 1e-12 {
                return Err(ConfigError::invalid(
                    origin,
                    &format!("{name}[0]"),
                    p[0].to_string(),
                    "must be 1 (monic polynomial in q^-1)",
                ));
            }
        }
        if self.b.iter().all(|&v| v == 0.0) {
            return Err(ConfigError::invalid(
                origin,
                "model.b",
                format!("{:?}", self.b),
                "must not be all zero",
            ));
        }
        if self.d == 0 {
            return Err(ConfigError::invalid(
                origin,
                "model.d",
                "0".into(),
                "the delay must be >= 1 sample",
            ));
        }
        Ok(())
    }
}

impl Limits {
    /// Check that limits are ordered and the rate limit is positive.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        for (name, v) in [
            ("u_min", self.u_min),
            ("u_max", self.u_max),
            ("du_max", self.du_max),
        ] {
            if let Some(v) = v
                && v.is_nan()
            {
                return Err(ConfigError::invalid(
                    origin,
                    &format!("controller.limits.{name}"),
                    v.to_string(),
                    "must be a number",
                ));
            }
        }
        if let (Some(lo), Some(hi)) = (self.u_min, self.u_max)
            && lo > hi
        {
            return Err(ConfigError::invalid(
                origin,
                "controller.limits.u_min",
                lo.to_string(),
                &format!("must be <= u_max = {hi}"),
            ));
        }
        if let Some(r) = self.du_max
            && r <= 0.0
        {
            return Err(ConfigError::invalid(
                origin,
                "controller.limits.du_max",
                r.to_string(),
                "must be > 0",
            ));
        }
        Ok(())
    }
}

impl CstrParams {
    /// All four parameters finite and positive; `at` prefixes the field names.
    pub fn validate(&self, origin: &str, at: &str) -> Result<(), ConfigError> {
        for (name, v) in [
            ("da", self.da),
            ("phi", self.phi),
            ("b", self.b),
            ("beta", self.beta),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(ConfigError::invalid(
                    origin,
                    &format!("{at}.{name}"),
                    v.to_string(),
                    "must be a positive number",
                ));
            }
        }
        Ok(())
    }
}

impl PlantSpec {
    /// Check parameters, initial state, sub-steps and ranges.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        self.params.validate(origin, "plant.params")?;
        if let Some([lo, hi]) = self.u_range {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(ConfigError::invalid(
                    origin,
                    "plant.u_range",
                    format!("[{lo}, {hi}]"),
                    "must be [low, high] with finite low < high",
                ));
            }
            if !(lo..=hi).contains(&self.u0) {
                return Err(ConfigError::invalid(
                    origin,
                    "plant.u0",
                    self.u0.to_string(),
                    &format!("must lie in plant.u_range [{lo}, {hi}]"),
                ));
            }
        }
        if self.watchdog.periods == 0 {
            return Err(ConfigError::invalid(
                origin,
                "plant.watchdog.periods",
                "0".into(),
                "must be >= 1 period",
            ));
        }
        if self.watchdog.hold && self.watchdog.safe_value.is_some() {
            return Err(ConfigError::invalid(
                origin,
                "plant.watchdog.hold",
                "true".into(),
                "give either hold = true or a safe_value, not both",
            ));
        }
        if self.watchdog.hold && self.u_range.is_none() {
            return Err(ConfigError::invalid(
                origin,
                "plant.watchdog.hold",
                "true".into(),
                "holding the last value is safe only within an actuator range: set plant.u_range",
            ));
        }
        if let Some(v) = self.watchdog.safe_value {
            let inside = self.u_range.is_none_or(|[lo, hi]| (lo..=hi).contains(&v));
            if !v.is_finite() || !inside {
                return Err(ConfigError::invalid(
                    origin,
                    "plant.watchdog.safe_value",
                    v.to_string(),
                    "must be finite and inside plant.u_range",
                ));
            }
        }
        for (i, v) in self.x0.iter().enumerate() {
            if !v.is_finite() {
                return Err(ConfigError::invalid(
                    origin,
                    &format!("plant.x0[{i}]"),
                    v.to_string(),
                    "must be finite",
                ));
            }
        }
        if !self.u0.is_finite() {
            return Err(ConfigError::invalid(
                origin,
                "plant.u0",
                self.u0.to_string(),
                "must be finite",
            ));
        }
        if self.substeps == 0 {
            return Err(ConfigError::invalid(
                origin,
                "plant.substeps",
                "0".into(),
                "must be >= 1",
            ));
        }
        for (name, r) in [
            ("plant.x1_range", self.x1_range),
            ("plant.x2_range", self.x2_range),
        ] {
            if r[0].partial_cmp(&r[1]) != Some(std::cmp::Ordering::Less) {
                return Err(ConfigError::invalid(
                    origin,
                    name,
                    format!("{r:?}"),
                    "must be [low, high] with low < high",
                ));
            }
        }
        match (self.kind, &self.modbus) {
            (PlantKind::Modbus, Some(m)) => m.validate(origin, "plant.modbus")?,
            (PlantKind::Modbus, None) => {
                return Err(ConfigError::invalid(
                    origin,
                    "plant.modbus",
                    "(missing)".into(),
                    "kind = \"modbus\" needs a [plant.modbus] table (host, port, register map)",
                ));
            }
            (kind, Some(_)) => {
                return Err(ConfigError::invalid(
                    origin,
                    "plant.modbus",
                    "(a table)".into(),
                    &format!(
                        "is read only with kind = \"modbus\", not {:?}",
                        toml_name(kind)
                    ),
                ));
            }
            (_, None) => {}
        }
        Ok(())
    }
}

fn toml_name(kind: PlantKind) -> &'static str {
    match kind {
        PlantKind::Cstr => "cstr",
        PlantKind::CstrRk4 => "cstr-rk4",
        PlantKind::Modbus => "modbus",
    }
}
