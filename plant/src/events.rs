//! Scenario events resolved to sample indices: output load d_o(k), output-noise variance
//! and the CSTR parameters in force, each a pure function of the tick k.
//!
//! An event at time t (seconds) takes effect at the first sample k with k·Ts ≥ t
//! ([`tick_of`], the stack's timing convention) and stays in effect.

use hil_common::scenario::{CstrParams, Event, Scenario, tick_of};

/// The events of one scenario, per tick.
#[derive(Debug, Clone, PartialEq)]
pub struct EventSchedule {
    /// Nominal parameters (`plant.params`), in force before any parameter change.
    nominal: CstrParams,
    /// (first tick, constant load in units of y), scenario order.
    loads: Vec<(u64, f64)>,
    /// (first tick, variance in units of y²), scenario order.
    noise: Vec<(u64, f64)>,
    /// (first tick, parameters), scenario order.
    params: Vec<(u64, CstrParams)>,
}

impl EventSchedule {
    /// Resolve the events of `scenario` with its period `scenario.ts`.
    ///
    /// A load given as `fraction_of_setpoint` becomes the constant
    /// fraction × y_r(k_event), y_r from the scenario's reference schedule at the event's
    /// own tick (the paper: +20 % of the setpoint at 244 s). Validation rejects a load with
    /// both or neither magnitude; unvalidated, `value` takes precedence and neither adds 0.
    pub fn from_scenario(scenario: &Scenario) -> Self {
        let reference = scenario.reference_schedule();
        let ts = scenario.ts;
        let mut schedule = Self {
            nominal: scenario.plant.params,
            loads: Vec::new(),
            noise: Vec::new(),
            params: Vec::new(),
        };
        for event in &scenario.events {
            let k = tick_of(event.time(), ts);
            match *event {
                Event::Load {
                    value,
                    fraction_of_setpoint,
                    ..
                } => {
                    let step = match (value, fraction_of_setpoint) {
                        (Some(v), _) => v,
                        (None, Some(f)) => f * reference.at(k as i64),
                        (None, None) => 0.0,
                    };
                    schedule.loads.push((k, step));
                }
                Event::Noise { variance, .. } => schedule.noise.push((k, variance)),
                Event::ParamChange {
                    da, phi, b, beta, ..
                } => schedule.params.push((k, CstrParams { da, phi, b, beta })),
            }
        }
        schedule
    }

    /// Output load disturbance d_o(k) added to the measurement, units of y: the sum of all
    /// loads whose tick is ≤ k (0 before the first).
    pub fn load_at(&self, k: u64) -> f64 {
        self.loads
            .iter()
            .filter(|&&(t, _)| t <= k)
            .map(|&(_, v)| v)
            .sum()
    }

    /// Variance of the Gaussian output noise at tick k, units of y²: that of the latest
    /// noise event with tick ≤ k (of equal ticks, the later in the scenario), 0 before any.
    pub fn noise_variance_at(&self, k: u64) -> f64 {
        latest(&self.noise, k).unwrap_or(0.0)
    }

    /// The CSTR parameters in force at tick k: the nominal `plant.params` until the first
    /// parameter change's tick, then those of the latest change with tick ≤ k.
    ///
    /// The parameters in force at tick k govern the transition x(k-1) → x(k); so with a
    /// change at tick k_c, x(k_c) is the first state computed with the new parameters.
    pub fn params_at(&self, k: u64) -> CstrParams {
        latest(&self.params, k).unwrap_or(self.nominal)
    }
}

/// The value of the entry with the largest tick ≤ k, the later one among equal ticks.
fn latest<T: Copy>(entries: &[(u64, T)], k: u64) -> Option<T> {
    let mut best: Option<(u64, T)> = None;
    for &(t, v) in entries {
        if t <= k && best.is_none_or(|(bt, _)| t >= bt) {
            best = Some((t, v));
        }
    }
    best.map(|(_, v)| v)
}

impl EventSchedule {
    /// The measurement of tick `k` of a software plant whose model output is `y_model`:
    /// y(k) = y_model + load(k) + noise(k), the noise drawn from `noise` once, only while
    /// the variance in force is > 0 (the emulator's eq (37) output, and any other model's).
    /// `x` is the model's state as reported (NaN where the model has none to show).
    pub fn measure(
        &self,
        noise: &mut crate::noise::OutputNoise,
        k: u64,
        y_model: f64,
        u_prev: f64,
        x: [f64; 2],
    ) -> crate::backend::Measurement {
        let disturbance = self.load_at(k);
        let noise = noise.sample(self.noise_variance_at(k));
        crate::backend::Measurement {
            k,
            y: y_model + disturbance + noise,
            u_applied: u_prev,
            x,
            disturbance,
            noise,
            quality: hil_common::samples::quality::GOOD,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario(events: &str) -> Scenario {
        let text = format!("[controller]\nlaw = \"uhpc\"\nny = 15\nlambda = 15\n{events}");
        Scenario::from_toml_str(&text, "events-test.toml").unwrap()
    }

    #[test]
    fn paper_load_is_20_percent_of_the_setpoint_at_244_s() {
        let s = EventSchedule::from_scenario(&scenario(
            "[[events]]\nkind = \"load\"\nt = 244.0\nfraction_of_setpoint = 0.2\n",
        ));
        assert_eq!(s.load_at(0), 0.0);
        assert_eq!(s.load_at(813), 0.0);
        // y_r(814) = 3.0 (standard reference 1/3/5 at 0/150/400 s).
        assert!((s.load_at(814) - 0.6).abs() < 1e-15);
        // A constant: it does not follow the reference step to 5.0 at k = 1334.
        assert!((s.load_at(1334) - 0.6).abs() < 1e-15);
        assert!((s.load_at(1_000_000) - 0.6).abs() < 1e-15);
        assert_eq!(s.noise_variance_at(2000), 0.0);
        assert_eq!(s.params_at(2000), CstrParams::default());
    }

    #[test]
    fn loads_add_up() {
        let s = EventSchedule::from_scenario(&scenario(
            "[[events]]\nkind = \"load\"\nt = 30.0\nvalue = 0.5\n\
             [[events]]\nkind = \"load\"\nt = 450.0\nfraction_of_setpoint = -0.1\n",
        ));
        assert_eq!(s.load_at(99), 0.0);
        assert_eq!(s.load_at(100), 0.5);
        assert_eq!(s.load_at(1499), 0.5);
        // 450 s is k = 1500, y_r = 5.0: -0.5.
        assert_eq!(s.load_at(1500), 0.5 + -0.1 * 5.0);
    }

    #[test]
    fn latest_noise_event_wins() {
        let s = EventSchedule::from_scenario(&scenario(
            "[[events]]\nkind = \"noise\"\nt = 60.0\nvariance = 0.01\n\
             [[events]]\nkind = \"noise\"\nt = 0.0\nvariance = 0.005\n\
             [[events]]\nkind = \"noise\"\nt = 90.0\nvariance = 0.0\n",
        ));
        assert_eq!(s.noise_variance_at(0), 0.005);
        assert_eq!(s.noise_variance_at(199), 0.005);
        assert_eq!(s.noise_variance_at(200), 0.01);
        assert_eq!(s.noise_variance_at(299), 0.01);
        assert_eq!(s.noise_variance_at(300), 0.0);
        let none = EventSchedule::from_scenario(&scenario(""));
        assert_eq!(none.noise_variance_at(5), 0.0);
    }

    #[test]
    fn parameter_change_at_244_s_applies_from_tick_814() {
        let s = EventSchedule::from_scenario(&scenario(
            "[[events]]\nkind = \"param_change\"\nt = 244.0\nda = 0.0648\nphi = 30.0\nb = 6.0\nbeta = 0.5\n",
        ));
        assert_eq!(s.params_at(0), CstrParams::default());
        assert_eq!(s.params_at(813), CstrParams::default());
        let new = CstrParams {
            da: 0.0648,
            phi: 30.0,
            b: 6.0,
            beta: 0.5,
        };
        assert_eq!(s.params_at(814), new);
        assert_eq!(s.params_at(5000), new);
        assert_eq!(s.load_at(5000), 0.0);
    }

    #[test]
    fn equal_ticks_take_the_later_event() {
        assert_eq!(latest(&[(3, 1.0), (3, 2.0), (1, 9.0)], 3), Some(2.0));
        assert_eq!(latest(&[(3, 1.0), (3, 2.0), (1, 9.0)], 2), Some(9.0));
        assert_eq!(latest::<f64>(&[(3, 1.0)], 2), None);
    }
}
