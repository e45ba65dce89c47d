//! What a scenario does to the loop over a run: `[[events]]` on the plant and its
//! measurement, and the `[excitation]` added to the actuator command.

use serde::{Deserialize, Serialize};

/// Something that happens to the plant or its measurement at a time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Event {
    /// Output load disturbance d_o added to the measured output from `t` on (it stays on).
    /// Either an absolute `value`, or `fraction_of_setpoint` × y_r at the event's sample
    /// (the paper: +20 % of the setpoint at 244 s).
    Load {
        /// Seconds.
        t: f64,
        /// Absolute step, units of y.
        #[serde(default)]
        value: Option<f64>,
        /// Fraction of the reference at the event sample, dimensionless.
        #[serde(default)]
        fraction_of_setpoint: Option<f64>,
    },
    /// Zero-mean Gaussian output noise of the given variance from `t` on.
    Noise {
        /// Seconds.
        t: f64,
        /// Variance σ², units of y squared (the paper: 0.005).
        variance: f64,
    },
    /// The CSTR parameters change at `t` (the paper's Fig 10).
    ParamChange {
        /// Seconds.
        t: f64,
        /// New D_a.
        da: f64,
        /// New φ_a.
        phi: f64,
        /// New B_a.
        b: f64,
        /// New β_a.
        beta: f64,
    },
}

impl Event {
    /// Time of the event, seconds.
    pub fn time(&self) -> f64 {
        match *self {
            Event::Load { t, .. } | Event::Noise { t, .. } | Event::ParamChange { t, .. } => t,
        }
    }
}

/// A PRBS added to the actuator command for identification experiments.
///
/// `open_loop = false` (default) adds it as a dither to the output of the stabilizing law;
/// `open_loop = true` replaces the law: u(k) = `offset` + PRBS(k).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExcitationSpec {
    /// Amplitude A: the PRBS takes the values ±A (units of u).
    pub amplitude: f64,
    /// Samples each PRBS bit is held (>= 1); longer holds excite lower frequencies.
    #[serde(default = "default_hold")]
    pub hold: u32,
    /// Seed of the shift register (any value; 0 is mapped to 1).
    #[serde(default = "default_prbs_seed")]
    pub seed: u32,
    /// Replace the law by offset + PRBS.
    #[serde(default)]
    pub open_loop: bool,
    /// Open-loop level of u (default: plant.u0).
    #[serde(default)]
    pub offset: Option<f64>,
}

fn default_hold() -> u32 {
    5
}
fn default_prbs_seed() -> u32 {
    1
}
