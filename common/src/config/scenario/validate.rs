//! The checks of a parsed scenario: one `validate` per table, called by
//! [`Scenario::validate`] in the order of the file's sections.
//!
//! Every check stops at the first bad value and names the file (`origin`), the dotted
//! field and the value as written; units are those of the field (see its doc comment).

use std::fmt::Display;

use super::LawKind;
use super::limits::{MAX_DELAY, MAX_GPC_NY, MAX_GPC_NY_NU, MAX_MODEL_ORDER, MAX_NY};
use super::{
    ControllerSpec, CstrParams, Event, ExcitationSpec, Limits, ModelSpec, PlantKind, PlantSpec,
    ReferenceSpec, Scenario, WatchdogSpec,
};
use crate::config::error::ConfigError;

/// Refuse `field` = `value` of file `origin`: `reason` says what was expected.
fn invalid<T>(
    origin: &str,
    field: &str,
    value: impl Display,
    reason: &str,
) -> Result<T, ConfigError> {
    Err(ConfigError::invalid(
        origin,
        field,
        value.to_string(),
        reason,
    ))
}

impl Scenario {
    /// Check every field; the error names file, field and value.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        self.validate_run(origin)?;
        self.model.validate(origin)?;
        self.controller.validate(origin, self.model.d)?;
        self.plant.validate(origin)?;
        self.reference.validate(origin)?;
        self.validate_references_in_range(origin)?;
        if let Some(x) = &self.excitation {
            x.validate(origin)?;
        }
        for (i, e) in self.events.iter().enumerate() {
            e.validate(origin, i)?;
            if self.plant.kind == PlantKind::Fmu && matches!(e, Event::ParamChange { .. }) {
                return invalid(
                    origin,
                    &format!("events[{i}].kind"),
                    "\"param_change\"",
                    "changes the built-in CSTR's parameters; an FMU plant's parameters are \
                     set before initialisation in plant.fmu.parameters",
                );
            }
            if self.plant.kind == PlantKind::Carma && matches!(e, Event::ParamChange { .. }) {
                return invalid(
                    origin,
                    &format!("events[{i}].kind"),
                    "\"param_change\"",
                    "changes the built-in CSTR's parameters; a CARMA plant is the model of \
                     plant.carma.file, whose coefficients do not change during a run",
                );
            }
        }
        self.monitor.validate(origin)?;
        if let Some(a) = &self.monitor.metrics
            && let Some(why) = super::metrics_addr_problem(a, self.monitor.metrics_remote)
        {
            return invalid(origin, "monitor.metrics", a, why);
        }
        Ok(())
    }

    /// Every reference step lies in the plant's setpoint range.
    fn validate_references_in_range(&self, origin: &str) -> Result<(), ConfigError> {
        let [lo, hi] = self.plant.setpoint_range();
        for (i, st) in self.reference.steps.iter().enumerate() {
            if !(st.value >= lo && st.value <= hi) {
                return invalid(
                    origin,
                    &format!("reference.steps[{i}].value"),
                    st.value,
                    &format!(
                        "must lie in the plant's setpoint range [{lo}, {hi}] (plant.setpoint_range{})",
                        if self.plant.setpoint_range.is_none() {
                            ", the default of this plant kind"
                        } else {
                            ""
                        }
                    ),
                );
            }
        }
        Ok(())
    }

    /// Warnings about references near an edge of the setpoint range (within
    /// [`super::plant::SETPOINT_EDGE_FRACTION`] of its width): one line each.
    pub fn setpoint_warnings(&self) -> Vec<String> {
        let [lo, hi] = self.plant.setpoint_range();
        self.reference
            .steps
            .iter()
            .enumerate()
            .filter_map(|(i, st)| {
                near_edge(st.value, [lo, hi]).map(|edge| {
                    format!(
                        "reference.steps[{i}].value = {} is near the {edge} edge of the setpoint range [{lo}, {hi}]: a load step or an overshoot may leave the region the plant can hold",
                        st.value
                    )
                })
            })
            .collect()
    }

    /// The top-level keys: a positive period `ts` (seconds) and at least one sample.
    fn validate_run(&self, origin: &str) -> Result<(), ConfigError> {
        if !(self.ts.is_finite() && self.ts > 0.0) {
            return invalid(
                origin,
                "ts",
                self.ts,
                "must be a positive number of seconds",
            );
        }
        if self.samples == 0 {
            return invalid(origin, "samples", 0, "must be at least 1");
        }
        Ok(())
    }
}

impl ModelSpec {
    /// Check monic A and C, non-empty B, d >= 1, finite coefficients, the orders and the
    /// delay within [`MAX_MODEL_ORDER`] and [`MAX_DELAY`].
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        self.validate_sizes(origin)?;
        for (name, p) in [
            ("model.a", &self.a),
            ("model.b", &self.b),
            ("model.c", &self.c),
        ] {
            if p.is_empty() {
                return invalid(origin, name, "[]", "needs at least one coefficient");
            }
            if let Some(v) = p.iter().find(|v| !v.is_finite()) {
                return invalid(origin, name, v, "coefficients must be finite");
            }
        }
        for (name, p) in [("model.a", &self.a), ("model.c", &self.c)] {
            if (p[0] - 1.0).abs() > 1e-12 {
                return invalid(
                    origin,
                    &format!("{name}[0]"),
                    p[0],
                    "must be 1 (monic polynomial in q^-1)",
                );
            }
        }
        if self.b.iter().all(|&v| v == 0.0) {
            return invalid(
                origin,
                "model.b",
                format!("{:?}", self.b),
                "must not be all zero",
            );
        }
        if self.d == 0 {
            return invalid(origin, "model.d", 0, "the delay must be >= 1 sample");
        }
        Ok(())
    }

    /// Orders at most [`MAX_MODEL_ORDER`], the delay at most [`MAX_DELAY`] (the messages of
    /// `hil_controller::limits`).
    fn validate_sizes(&self, origin: &str) -> Result<(), ConfigError> {
        for (name, p) in [
            ("model.a", &self.a),
            ("model.b", &self.b),
            ("model.c", &self.c),
        ] {
            let order = p.len().saturating_sub(1);
            if order > MAX_MODEL_ORDER {
                return invalid(
                    origin,
                    name,
                    format!("order {order} ({} coefficients)", p.len()),
                    &format!(
                        "at most order {MAX_MODEL_ORDER} (MAX_MODEL_ORDER: the design is O(Ny·order²) and the analysis finds the roots of polynomials of about that degree)"
                    ),
                );
            }
        }
        if self.d > MAX_DELAY {
            return invalid(
                origin,
                "model.d",
                self.d,
                &format!(
                    "at most {MAX_DELAY} (MAX_DELAY: GMV's horizon is the delay and the closed loop's degree grows with it)"
                ),
            );
        }
        Ok(())
    }
}

impl ControllerSpec {
    /// Check λ >= 0, d <= Ny (`delay` d of the design model, samples), 1 <= Nu <= Ny, the
    /// horizons within [`MAX_NY`] (GPC: [`MAX_GPC_NY`], Ny·Nu within [`MAX_GPC_NY_NU`]),
    /// finite PID gains, a positive filter time constant (seconds), then the limits.
    pub fn validate(&self, origin: &str, delay: usize) -> Result<(), ConfigError> {
        self.validate_horizons(origin)?;
        if !(self.lambda.is_finite() && self.lambda >= 0.0) {
            return invalid(
                origin,
                "controller.lambda",
                self.lambda,
                "must be a finite number >= 0",
            );
        }
        if let Some(ny) = self.ny
            && ny < delay
        {
            return invalid(
                origin,
                "controller.ny",
                ny,
                &format!("must be >= the delay d = {delay}"),
            );
        }
        if let Some(nu) = self.nu {
            if nu == 0 {
                return invalid(origin, "controller.nu", 0, "must be >= 1");
            }
            if let Some(ny) = self.ny
                && nu > ny
            {
                return invalid(
                    origin,
                    "controller.nu",
                    nu,
                    &format!("must be <= ny = {ny}"),
                );
            }
        }
        for (name, v) in [("kp", self.kp), ("ki", self.ki), ("kd", self.kd)] {
            if let Some(v) = v
                && !v.is_finite()
            {
                return invalid(origin, &format!("controller.{name}"), v, "must be finite");
            }
        }
        if let Some(tf) = self.tf
            && !(tf.is_finite() && tf > 0.0)
        {
            return invalid(origin, "controller.tf", tf, "must be > 0 seconds");
        }
        self.limits.validate(origin)
    }

    /// Ny at most [`MAX_NY`] (whatever the law: the monitor sizes its index window from
    /// it); GPC's Ny at most [`MAX_GPC_NY`] and Ny·Nu (Nu defaults to Ny) at most
    /// [`MAX_GPC_NY_NU`]. The messages are those of `hil_controller::limits`.
    fn validate_horizons(&self, origin: &str) -> Result<(), ConfigError> {
        let Some(ny) = self.ny else {
            return Ok(());
        };
        let gpc = self.law == LawKind::Gpc;
        let (limit, name, why) = if gpc {
            (
                MAX_GPC_NY,
                "MAX_GPC_NY",
                "GPC's preview gains have Ny coefficients, evaluated at every frequency of the analysis",
            )
        } else {
            (
                MAX_NY,
                "MAX_NY",
                "the design takes O(Ny) time and memory; R's tail beyond the model's orders is zero for every Ny, so the law hardly changes at such horizons",
            )
        };
        if ny > limit {
            return invalid(
                origin,
                "controller.ny",
                ny,
                &format!("at most {limit} ({name}: {why})"),
            );
        }
        let nu = self.nu.unwrap_or(ny);
        let max_nu = MAX_GPC_NY_NU / ny.max(1);
        if gpc && nu > max_nu {
            return invalid(
                origin,
                "controller.nu",
                nu,
                &format!(
                    "at most {max_nu} (MAX_GPC_NY_NU: GPC's matrix G is Ny×Nu and Ny·Nu must be <= {MAX_GPC_NY_NU}, so Nu <= {max_nu} for Ny = {ny}{})",
                    if self.nu.is_none() {
                        "; Nu defaults to Ny: give a smaller Nu"
                    } else {
                        ""
                    }
                ),
            );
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
                return invalid(
                    origin,
                    &format!("controller.limits.{name}"),
                    v,
                    "must be a number",
                );
            }
        }
        if let (Some(lo), Some(hi)) = (self.u_min, self.u_max)
            && lo > hi
        {
            return invalid(
                origin,
                "controller.limits.u_min",
                lo,
                &format!("must be <= u_max = {hi}"),
            );
        }
        if let Some(r) = self.du_max
            && r <= 0.0
        {
            return invalid(origin, "controller.limits.du_max", r, "must be > 0");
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
                return invalid(
                    origin,
                    &format!("{at}.{name}"),
                    v,
                    "must be a positive number",
                );
            }
        }
        Ok(())
    }
}

impl PlantSpec {
    /// Check parameters, actuator range, watchdog, initial state, sub-steps, ranges and
    /// the Modbus, OPC UA, FMU and CARMA tables.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        self.params.validate(origin, "plant.params")?;
        self.validate_u_range(origin)?;
        self.watchdog.validate(origin, self.u_range)?;
        self.validate_state(origin)?;
        self.validate_ranges(origin)?;
        self.validate_modbus(origin)?;
        self.validate_opcua(origin)?;
        self.validate_fmu(origin)?;
        self.validate_carma(origin)
    }

    /// A `[plant.carma]` table exactly when `kind = "carma"`, and a valid one.
    fn validate_carma(&self, origin: &str) -> Result<(), ConfigError> {
        match (self.kind, &self.carma) {
            (PlantKind::Carma, Some(c)) => c.validate(origin, "plant.carma"),
            (PlantKind::Carma, None) => invalid(
                origin,
                "plant.carma",
                "(missing)",
                "kind = \"carma\" needs a [plant.carma] table (file = the model file)",
            ),
            (kind, Some(_)) => invalid(
                origin,
                "plant.carma",
                "(a table)",
                &format!(
                    "is read only with kind = \"carma\", not {:?}",
                    kind.as_str()
                ),
            ),
            (_, None) => Ok(()),
        }
    }

    /// A `[plant.fmu]` table exactly when `kind = "fmu"`, and a valid one.
    fn validate_fmu(&self, origin: &str) -> Result<(), ConfigError> {
        match (self.kind, &self.fmu) {
            (PlantKind::Fmu, Some(f)) => f.validate(origin, "plant.fmu"),
            (PlantKind::Fmu, None) => invalid(
                origin,
                "plant.fmu",
                "(missing)",
                "kind = \"fmu\" needs a [plant.fmu] table (file, input, output)",
            ),
            (kind, Some(_)) => invalid(
                origin,
                "plant.fmu",
                "(a table)",
                &format!("is read only with kind = \"fmu\", not {:?}", kind.as_str()),
            ),
            (_, None) => Ok(()),
        }
    }

    /// `u_range` (units of u), when given, is finite and ordered and holds `u0`.
    fn validate_u_range(&self, origin: &str) -> Result<(), ConfigError> {
        let Some([lo, hi]) = self.u_range else {
            return Ok(());
        };
        if !(lo.is_finite() && hi.is_finite() && lo < hi) {
            return invalid(
                origin,
                "plant.u_range",
                format!("[{lo}, {hi}]"),
                "must be [low, high] with finite low < high",
            );
        }
        if !(lo..=hi).contains(&self.u0) {
            return invalid(
                origin,
                "plant.u0",
                self.u0,
                &format!("must lie in plant.u_range [{lo}, {hi}]"),
            );
        }
        Ok(())
    }

    /// A finite initial state x(0) and input u(-1), and at least one RK4 sub-step.
    fn validate_state(&self, origin: &str) -> Result<(), ConfigError> {
        for (i, v) in self.x0.iter().enumerate() {
            if !v.is_finite() {
                return invalid(origin, &format!("plant.x0[{i}]"), v, "must be finite");
            }
        }
        if !self.u0.is_finite() {
            return invalid(origin, "plant.u0", self.u0, "must be finite");
        }
        if self.substeps == 0 {
            return invalid(origin, "plant.substeps", 0, "must be >= 1");
        }
        if self.substeps > super::MAX_SUBSTEPS {
            return invalid(
                origin,
                "plant.substeps",
                self.substeps,
                &format!(
                    "at most {} (MAX_SUBSTEPS: each tick integrates every sub-step)",
                    super::MAX_SUBSTEPS
                ),
            );
        }
        Ok(())
    }

    /// The physical ranges of x1 and x2 are ordered, low < high; the setpoint range, when
    /// written, is finite, ordered and inside `x2_range`.
    fn validate_ranges(&self, origin: &str) -> Result<(), ConfigError> {
        if let Some(r) = self.setpoint_range {
            let [x_lo, x_hi] = self.x2_range;
            if !(r[0].is_finite() && r[1].is_finite() && r[0] < r[1]) {
                return invalid(
                    origin,
                    "plant.setpoint_range",
                    format!("{r:?}"),
                    "must be [low, high] of finite numbers with low < high",
                );
            }
            if r[0] < x_lo || r[1] > x_hi {
                return invalid(
                    origin,
                    "plant.setpoint_range",
                    format!("{r:?}"),
                    &format!("must lie inside plant.x2_range [{x_lo}, {x_hi}]"),
                );
            }
        }
        for (name, r) in [
            ("plant.x1_range", self.x1_range),
            ("plant.x2_range", self.x2_range),
        ] {
            if r[0].partial_cmp(&r[1]) != Some(std::cmp::Ordering::Less) {
                return invalid(
                    origin,
                    name,
                    format!("{r:?}"),
                    "must be [low, high] with low < high",
                );
            }
        }
        Ok(())
    }

    /// A `[plant.opcua]` table exactly when `kind = "opcua"`, and a valid one.
    fn validate_opcua(&self, origin: &str) -> Result<(), ConfigError> {
        match (self.kind, &self.opcua) {
            (PlantKind::Opcua, Some(m)) => m.validate(origin, "plant.opcua"),
            (PlantKind::Opcua, None) => invalid(
                origin,
                "plant.opcua",
                "(missing)",
                "kind = \"opcua\" needs a [plant.opcua] table (endpoint, nodes)",
            ),
            (kind, Some(_)) => invalid(
                origin,
                "plant.opcua",
                "(a table)",
                &format!(
                    "is read only with kind = \"opcua\", not {:?}",
                    kind.as_str()
                ),
            ),
            (_, None) => Ok(()),
        }
    }

    /// A `[plant.modbus]` table exactly when `kind = "modbus"`, and a valid one.
    fn validate_modbus(&self, origin: &str) -> Result<(), ConfigError> {
        match (self.kind, &self.modbus) {
            (PlantKind::Modbus, Some(m)) => m.validate(origin, "plant.modbus"),
            (PlantKind::Modbus, None) => invalid(
                origin,
                "plant.modbus",
                "(missing)",
                "kind = \"modbus\" needs a [plant.modbus] table (host, port, register map)",
            ),
            (kind, Some(_)) => invalid(
                origin,
                "plant.modbus",
                "(a table)",
                &format!(
                    "is read only with kind = \"modbus\", not {:?}",
                    kind.as_str()
                ),
            ),
            (_, None) => Ok(()),
        }
    }
}

impl WatchdogSpec {
    /// At least one period, and a safe state that is either `hold` (which needs the plant's
    /// actuator range `u_range`, units of u) or a finite `safe_value` inside that range.
    pub fn validate(&self, origin: &str, u_range: Option<[f64; 2]>) -> Result<(), ConfigError> {
        if self.periods == 0 {
            return invalid(origin, "plant.watchdog.periods", 0, "must be >= 1 period");
        }
        if self.hold && self.safe_value.is_some() {
            return invalid(
                origin,
                "plant.watchdog.hold",
                true,
                "give either hold = true or a safe_value, not both",
            );
        }
        if self.hold && u_range.is_none() {
            return invalid(
                origin,
                "plant.watchdog.hold",
                true,
                "holding the last value is safe only within an actuator range: set plant.u_range",
            );
        }
        if let Some(v) = self.safe_value {
            let inside = u_range.is_none_or(|[lo, hi]| (lo..=hi).contains(&v));
            if !v.is_finite() || !inside {
                return invalid(
                    origin,
                    "plant.watchdog.safe_value",
                    v,
                    "must be finite and inside plant.u_range",
                );
            }
        }
        Ok(())
    }
}

impl ReferenceSpec {
    /// At least one step; finite values (units of y); times finite, >= 0 and
    /// non-decreasing (seconds).
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        if self.steps.is_empty() {
            return invalid(origin, "reference.steps", "[]", "needs at least one step");
        }
        let mut last_t = f64::NEG_INFINITY;
        for (i, s) in self.steps.iter().enumerate() {
            if !s.value.is_finite() {
                return invalid(
                    origin,
                    &format!("reference.steps[{i}].value"),
                    s.value,
                    "must be finite",
                );
            }
            if !s.t.is_finite() || s.t < last_t || s.t < 0.0 {
                return invalid(
                    origin,
                    &format!("reference.steps[{i}].t"),
                    s.t,
                    "times must be finite, >= 0 and non-decreasing",
                );
            }
            last_t = s.t;
        }
        Ok(())
    }
}

impl ExcitationSpec {
    /// A positive amplitude (units of u), a hold of at least one sample, a finite offset.
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        if !(self.amplitude.is_finite() && self.amplitude > 0.0) {
            return invalid(
                origin,
                "excitation.amplitude",
                self.amplitude,
                "must be a positive number",
            );
        }
        if self.hold == 0 {
            return invalid(origin, "excitation.hold", 0, "must be >= 1 sample");
        }
        if let Some(o) = self.offset
            && !o.is_finite()
        {
            return invalid(origin, "excitation.offset", o, "must be finite");
        }
        Ok(())
    }
}

impl Event {
    /// Check event `i` (its index in `events`): a time >= 0 seconds, then what its kind
    /// needs (one finite load magnitude, a variance >= 0, valid CSTR parameters).
    pub fn validate(&self, origin: &str, i: usize) -> Result<(), ConfigError> {
        let t = self.time();
        if !(t.is_finite() && t >= 0.0) {
            return invalid(origin, &format!("events[{i}].t"), t, "must be >= 0 seconds");
        }
        match *self {
            Event::Load {
                value,
                fraction_of_setpoint,
                ..
            } => validate_load(origin, i, value, fraction_of_setpoint),
            Event::Noise { variance, .. } => {
                if !(variance.is_finite() && variance >= 0.0) {
                    return invalid(
                        origin,
                        &format!("events[{i}].variance"),
                        variance,
                        "must be >= 0",
                    );
                }
                Ok(())
            }
            Event::ParamChange {
                da, phi, b, beta, ..
            } => CstrParams { da, phi, b, beta }.validate(origin, &format!("events[{i}]")),
        }
    }
}

/// A load event `i` takes exactly one finite magnitude: `value` (units of y) or
/// `fraction_of_setpoint` (dimensionless).
fn validate_load(
    origin: &str,
    i: usize,
    value: Option<f64>,
    fraction_of_setpoint: Option<f64>,
) -> Result<(), ConfigError> {
    match (value, fraction_of_setpoint) {
        (Some(v), None) | (None, Some(v)) if v.is_finite() => Ok(()),
        (Some(_), Some(_)) => invalid(
            origin,
            &format!("events[{i}]"),
            "value and fraction_of_setpoint",
            "a load takes one of value or fraction_of_setpoint, not both",
        ),
        (None, None) => invalid(
            origin,
            &format!("events[{i}]"),
            "no magnitude",
            "a load needs value or fraction_of_setpoint",
        ),
        (v, f) => invalid(
            origin,
            &format!("events[{i}].value"),
            format!("{:?}", v.or(f)),
            "must be finite",
        ),
    }
}

/// `"upper"` or `"lower"` when `v` lies within [`super::plant::SETPOINT_EDGE_FRACTION`] of
/// the range's width from that edge.
pub fn near_edge(v: f64, [lo, hi]: [f64; 2]) -> Option<&'static str> {
    let margin = (hi - lo) * super::plant::SETPOINT_EDGE_FRACTION;
    if v > hi - margin {
        Some("upper")
    } else if v < lo + margin {
        Some("lower")
    } else {
        None
    }
}
