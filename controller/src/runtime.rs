//! The controller as the processes and the simulator run it: design from a scenario, then one
//! RST iteration per tick. (Interface fixed; the body lands with the control engine.)

use hil_common::Scenario;

/// What one iteration produced.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlOutput {
    /// u(k), after actuator limits.
    pub u: f64,
    /// Δu(k) = u(k) − u(k−1), after limits.
    pub du: f64,
    /// The reference y_r(k) at this tick (for the record).
    pub y_r: f64,
    /// The limits clamped the law's output.
    pub saturated: bool,
}

/// A designed controller with its RST memory.
#[derive(Debug, Clone)]
pub struct Controller {}

/// A design that cannot be made (names the field and the value).
#[derive(Debug, Clone, thiserror::Error)]
#[error("{0}")]
pub struct DesignError(pub String);

impl Controller {
    /// Design the scenario's law on its model.
    pub fn from_scenario(_sc: &Scenario) -> Result<Self, DesignError> {
        todo!("control engine")
    }
    /// One iteration at tick k with the measured y(k).
    pub fn step(&mut self, _k: u64, _y: f64) -> ControlOutput {
        todo!("control engine")
    }
    /// Live setpoint override: from the next step on the reference holds `value`.
    pub fn set_setpoint(&mut self, _value: f64) {
        todo!("control engine")
    }
}

/// (λ, Ny, d) that define the generalized output φ of the scenario's law (see [`crate::indices`]).
pub fn phi_params(_sc: &Scenario) -> (f64, usize, usize) {
    todo!("control engine")
}
