//! The plant's guard over its actuator: command validation, the deadline-miss policy and the
//! watchdog (see `docs/timing.md`).
//!
//! At every tick k the plant asks [`Watchdog::decide`] what to apply over [t_k, t_{k+1}]:
//!
//! - a command for tick k−1 that arrived in time and is finite is applied, clamped to the
//!   actuator range (clamps are counted);
//! - a missing, late or non-finite command is a miss: the last applied value is held;
//! - after `periods` misses in a row the watchdog trips: the actuator goes to its safe state
//!   (`safe_value`; or, with `hold = true`, the held value clamped to the actuator range;
//!   by default the scenario's initial input `plant.u0`, where the plant started at rest —
//!   never an extreme value a failing loop happened to leave behind) and an alarm is raised
//!   ([`ActuatorState::Safe`], counted in trips), until a valid command arrives again — a
//!   restarted controller re-enters bumplessly from the plant's history, so the first command
//!   after the outage continues from the safe value.
//!
//! Whatever the controller sends, the actuator never receives NaN, ±∞, or a value outside
//! its range.

pub use hil_common::scenario::WatchdogSpec;
use serde::Serialize;

/// What the actuator is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum ActuatorState {
    /// Applying the controller's commands.
    Normal,
    /// A command was missed: holding the last applied value.
    Holding,
    /// The watchdog tripped: the safe value is applied.
    Safe,
}

/// The decision for one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decision {
    /// The value to apply, always finite and inside the actuator range.
    pub u: f64,
    /// The actuator state over this period.
    pub state: ActuatorState,
    /// The offered command was rejected (not finite).
    pub rejected: bool,
    /// The offered command was clamped to the actuator range.
    pub clamped: bool,
}

/// Counters for stats and the report.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct WatchdogCounters {
    /// Periods without a valid command.
    pub misses: u64,
    /// Non-finite commands rejected.
    pub rejected: u64,
    /// Commands clamped to the actuator range.
    pub clamped: u64,
    /// Times the watchdog tripped.
    pub trips: u64,
    /// Periods spent in the safe state.
    pub safe_periods: u64,
    /// Tick of the last trip.
    pub last_trip_k: Option<u64>,
}

/// The guard itself.
#[derive(Debug, Clone)]
pub struct Watchdog {
    spec: WatchdogSpec,
    default_safe: f64,
    range: (f64, f64),
    in_row: u32,
    state: ActuatorState,
    counters: WatchdogCounters,
}

impl Watchdog {
    /// A watchdog for an actuator with range [lo, hi] (use ±∞ for none) whose safe value,
    /// when the spec names none and does not hold, is `default_safe` (the plant's u0).
    pub fn new(spec: WatchdogSpec, lo: f64, hi: f64, default_safe: f64) -> Self {
        Self {
            spec,
            default_safe,
            range: (lo, hi),
            in_row: 0,
            state: ActuatorState::Normal,
            counters: WatchdogCounters::default(),
        }
    }

    /// Decide what to apply at tick `k` given the command offered for it (None: none in
    /// time) and the value applied over the last period.
    pub fn decide(&mut self, k: u64, offered: Option<f64>, last_applied: f64) -> Decision {
        let (lo, hi) = self.range;
        let mut rejected = false;
        if let Some(u) = offered {
            if u.is_finite() {
                let c = u.clamp(lo, hi);
                let clamped = c != u;
                self.counters.clamped += u64::from(clamped);
                self.in_row = 0;
                self.state = ActuatorState::Normal;
                return Decision {
                    u: c,
                    state: ActuatorState::Normal,
                    rejected: false,
                    clamped,
                };
            }
            rejected = true;
            self.counters.rejected += 1;
        }
        self.counters.misses += 1;
        self.in_row = self.in_row.saturating_add(1);
        if self.in_row >= self.spec.periods.max(1) {
            if self.state != ActuatorState::Safe {
                self.counters.trips += 1;
                self.counters.last_trip_k = Some(k);
            }
            self.state = ActuatorState::Safe;
            self.counters.safe_periods += 1;
        } else {
            self.state = ActuatorState::Holding;
        }
        let u = match self.state {
            ActuatorState::Safe => self.safe_value(last_applied),
            _ => last_applied,
        };
        let u = if u.is_finite() {
            u.clamp(lo, hi)
        } else {
            lo.max(hi.min(0.0))
        };
        Decision {
            u,
            state: self.state,
            rejected,
            clamped: false,
        }
    }

    /// The value the safe state applies, given the value applied over the last period.
    pub fn safe_value(&self, last_applied: f64) -> f64 {
        match (self.spec.safe_value, self.spec.hold) {
            (Some(v), _) => v,
            (None, true) => last_applied,
            (None, false) => self.default_safe,
        }
    }

    /// The counters so far.
    pub fn counters(&self) -> WatchdogCounters {
        self.counters
    }

    /// The current state.
    pub fn state(&self) -> ActuatorState {
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn misses_hold_then_trip_to_the_safe_value_and_recover() {
        let mut w = Watchdog::new(
            WatchdogSpec {
                periods: 3,
                safe_value: Some(0.1),
                hold: false,
            },
            -1.0,
            1.0,
            0.0,
        );
        assert_eq!(w.decide(0, Some(0.5), 0.0).u, 0.5);
        let d1 = w.decide(1, None, 0.5);
        assert_eq!((d1.u, d1.state), (0.5, ActuatorState::Holding));
        assert_eq!(w.decide(2, None, 0.5).state, ActuatorState::Holding);
        let d3 = w.decide(3, None, 0.5);
        assert_eq!((d3.u, d3.state), (0.1, ActuatorState::Safe));
        assert_eq!(w.decide(4, None, 0.1).u, 0.1);
        let back = w.decide(5, Some(0.2), 0.1);
        assert_eq!((back.u, back.state), (0.2, ActuatorState::Normal));
        let c = w.counters();
        assert_eq!(
            (c.misses, c.trips, c.safe_periods, c.last_trip_k),
            (4, 1, 2, Some(3))
        );
    }

    #[test]
    fn nan_and_infinity_never_reach_the_actuator() {
        let mut w = Watchdog::new(WatchdogSpec::default(), -0.5, 0.5, 0.0);
        for (k, bad) in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY]
            .into_iter()
            .enumerate()
        {
            let d = w.decide(k as u64, Some(bad), 0.25);
            assert!(d.rejected && d.u == 0.25, "{d:?}");
        }
        let d = w.decide(3, Some(7.0), 0.25);
        assert!(d.clamped && d.u == 0.5);
        let d = w.decide(4, Some(-7.0), 0.25);
        assert!(d.clamped && d.u == -0.5);
        assert_eq!(w.counters().rejected, 3);
        assert_eq!(w.counters().clamped, 2);
        // A safe value outside the range is clamped too; a NaN last value falls back inside.
        let mut w = Watchdog::new(
            WatchdogSpec {
                periods: 1,
                safe_value: Some(9.0),
                hold: false,
            },
            -0.5,
            0.5,
            0.0,
        );
        assert_eq!(w.decide(0, None, 0.0).u, 0.5);
        let mut w = Watchdog::new(
            WatchdogSpec {
                periods: 9,
                safe_value: None,
                hold: true,
            },
            -0.5,
            0.5,
            0.0,
        );
        assert!(w.decide(0, None, f64::NAN).u.is_finite());
    }

    #[test]
    fn hold_keeps_the_last_value_inside_the_range() {
        let mut w = Watchdog::new(
            WatchdogSpec {
                periods: 2,
                safe_value: None,
                hold: true,
            },
            -1.0,
            1.0,
            0.0,
        );
        w.decide(0, Some(0.3), 0.0);
        w.decide(1, None, 0.3);
        let d = w.decide(2, None, 0.3);
        assert_eq!((d.u, d.state), (0.3, ActuatorState::Safe));
        // An extreme held value is clamped to the range.
        assert_eq!(w.decide(3, None, -15.65).u, -1.0);
    }

    #[test]
    fn the_default_safe_state_is_the_initial_input_not_the_last_value() {
        // The soak that diverged held u = −15.65 as its "safe" value; by default the
        // actuator goes back to u0, where the plant started at rest.
        let mut w = Watchdog::new(
            WatchdogSpec {
                periods: 2,
                ..WatchdogSpec::default()
            },
            f64::NEG_INFINITY,
            f64::INFINITY,
            0.25,
        );
        w.decide(0, Some(-15.65), 0.0);
        assert_eq!(w.decide(1, None, -15.65).u, -15.65, "one miss holds");
        let d = w.decide(2, None, -15.65);
        assert_eq!((d.u, d.state), (0.25, ActuatorState::Safe));
        assert_eq!(w.safe_value(-15.65), 0.25);
    }
}
