//! The interface every plant backend implements: the emulator of eq (37) and the Modbus
//! hardware bridge ([`crate::modbus`]).
//!
//! Timing (one sample per tick, period Ts): at tick k the backend applies u(k-1), held over
//! [t_{k-1}, t_k] (the delay d = 1 of the paper's model), advances the state to x(k) and
//! returns y(k). The controller then computes u(k) from y(k), which is applied at tick k+1.
//!
//! A real plant integrates its input continuously, so for u(k) to be held over
//! [t_k, t_{k+1}] it must reach the actuator when it is accepted, not at t_{k+1}: the plant
//! process calls [`PlantBackend::command_ready`] as soon as the command of tick k arrived in
//! time. The emulator ignores that call (it applies u(k) in `tick(k+1, u(k))`); the hardware
//! bridge writes the actuator there, and writes the same value again in `tick`.

/// One measurement y(k) and what was applied to get it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// Sample index k (t_k = k·Ts).
    pub k: u64,
    /// Measured output y(k) = x2(k) + load(k) + noise(k), dimensionless temperature.
    pub y: f64,
    /// The input u(k-1) applied over [t_{k-1}, t_k] (as passed at k = 0, where no
    /// transition takes place).
    pub u_applied: f64,
    /// The state x(k) = (x1, x2). A hardware plant measures only x2 = y: its x1 is NaN.
    pub x: [f64; 2],
    /// Output load disturbance d_o(k) included in y, units of y.
    pub disturbance: f64,
    /// Measurement noise included in y, units of y.
    pub noise: f64,
    /// [`hil_common::samples::quality`] bits: `GOOD` (0) for a valid y; `BAD_READ` or
    /// `OUT_OF_RANGE` when the device could not be read or returned an implausible value,
    /// and then `y` repeats the last good value.
    pub quality: u32,
}

/// Why a backend could not produce y(k).
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum PlantError {
    /// The state left its physical range or became non-finite; the run is over.
    #[error("diverged at t = {t_s:.1} s (k = {k}): {reason}")]
    Diverged {
        /// Tick at which the divergence was detected.
        k: u64,
        /// t_k = k·Ts, seconds.
        t_s: f64,
        /// What left which range.
        reason: String,
    },
    /// `tick` was called with a k other than the next one (ticks are 0, 1, 2, ...).
    #[error("tick out of order: expected k = {expected}, got k = {got}")]
    OutOfOrder {
        /// The next tick the backend can compute.
        expected: u64,
        /// The tick asked for.
        got: u64,
    },
}

/// A plant the control loop can drive one sample at a time.
pub trait PlantBackend {
    /// Tick k: apply u(k-1) (held over [t_{k-1}, t_k]), advance x(k) = f(x(k-1), u(k-1)) (k = 0 gives x(0)), measure y(k) = x2(k) + load(k) + noise(k).
    fn tick(&mut self, k: u64, u_prev: f64) -> Result<Measurement, PlantError>;
    /// The command u(k) of tick k arrived in time: it is the `u_prev` of `tick(k + 1, ..)`.
    /// A hardware backend sends it to the actuator now (see the module docs); the default
    /// does nothing.
    fn command_ready(&mut self, k: u64, u: f64) {
        let _ = (k, u);
    }
    /// Sampling period, seconds.
    fn period_s(&self) -> f64;
    /// Wall-clock time the model's own computation took in the last `tick`, ns (an FMU's
    /// DoStep calls); 0 where it is not measured. The plant loop tells this work apart from
    /// a host stall: a model slower than the period is the plant's lateness, with its cause,
    /// not time the overrun policy slips away.
    fn last_work_ns(&self) -> u64 {
        0
    }
}
