//! The CSTR emulator: eq (37) (or the continuous model under RK4) driven tick by tick,
//! with the scenario's load, noise and parameter-change events.

use hil_common::scenario::{PlantKind, Scenario};

use crate::backend::{Measurement, PlantBackend, PlantError};
use crate::cstr::{CstrState, step_discrete, step_rk4};
use crate::events::EventSchedule;
use crate::noise::OutputNoise;

/// A software CSTR behind [`PlantBackend`].
///
/// - x(0) = `plant.x0`; tick k ≥ 1 computes x(k) from x(k-1) and u(k-1) with the
///   parameters [`EventSchedule::params_at`]`(k)`: by eq (37) ([`step_discrete`]) for
///   `kind = "cstr"`, by RK4 with `plant.substeps` sub-steps ([`step_rk4`]) for
///   `kind = "cstr-rk4"`.
/// - y(k) = x2(k) + load(k) + noise(k); the noise stream is seeded with `scenario.seed`
///   and drawn once per tick only while the variance in force is > 0.
/// - A non-finite input or state, or a state outside `plant.x1_range` / `plant.x2_range`
///   (inclusive bounds), is a divergence; it is reported with t = k·Ts and repeated for
///   every later tick. No NaN is ever returned as a measurement.
#[derive(Debug, Clone)]
pub struct Emulator {
    kind: PlantKind,
    ts: f64,
    substeps: u32,
    x0: CstrState,
    x1_range: [f64; 2],
    x2_range: [f64; 2],
    schedule: EventSchedule,
    noise: OutputNoise,
    state: CstrState,
    next_k: u64,
    failed: Option<PlantError>,
}

impl Emulator {
    /// The emulator a scenario describes (the scenario is assumed validated).
    ///
    /// # Panics
    /// If `plant.kind` is not the built-in CSTR ([`PlantKind::is_builtin_cstr`]): a Modbus
    /// plant is the hardware itself, an FMU plant is [`crate::fmu::FmuPlant`], a CARMA plant
    /// [`crate::carma::CarmaPlant`].
    pub fn from_scenario(scenario: &Scenario) -> Self {
        let plant = &scenario.plant;
        assert!(
            plant.kind.is_builtin_cstr(),
            "Emulator::from_scenario: plant.kind = {:?} is not the built-in CSTR",
            plant.kind
        );
        let x0 = CstrState::from_array(plant.x0);
        Self {
            kind: plant.kind,
            ts: scenario.ts,
            substeps: plant.substeps,
            x0,
            x1_range: plant.x1_range,
            x2_range: plant.x2_range,
            schedule: EventSchedule::from_scenario(scenario),
            noise: OutputNoise::new(scenario.seed),
            state: x0,
            next_k: 0,
            failed: None,
        }
    }

    /// The current state: x(k) of the last successful tick (x(0) before the first).
    pub fn state(&self) -> CstrState {
        self.state
    }

    /// The event schedule the emulator follows.
    pub fn schedule(&self) -> &EventSchedule {
        &self.schedule
    }

    /// The next tick `tick` accepts.
    pub fn next_tick(&self) -> u64 {
        self.next_k
    }

    fn diverged(&mut self, k: u64, reason: String) -> PlantError {
        let e = PlantError::Diverged {
            k,
            t_s: k as f64 * self.ts,
            reason,
        };
        self.failed = Some(e.clone());
        e
    }

    /// Why `x` is not an acceptable state, if it is not.
    fn check(&self, x: CstrState) -> Option<String> {
        if !x.is_finite() {
            return Some(format!(
                "state is not finite (x1 = {}, x2 = {})",
                x.x1, x.x2
            ));
        }
        for (name, v, r) in [("x1", x.x1, self.x1_range), ("x2", x.x2, self.x2_range)] {
            if !(r[0] <= v && v <= r[1]) {
                return Some(format!(
                    "{name} = {v:.6e} left its range [{}, {}]",
                    r[0], r[1]
                ));
            }
        }
        None
    }
}

impl PlantBackend for Emulator {
    fn tick(&mut self, k: u64, u_prev: f64) -> Result<Measurement, PlantError> {
        if let Some(e) = &self.failed {
            return Err(e.clone());
        }
        if k != self.next_k {
            return Err(PlantError::OutOfOrder {
                expected: self.next_k,
                got: k,
            });
        }
        let x = if k == 0 {
            self.x0
        } else {
            if !u_prev.is_finite() {
                return Err(self.diverged(k, format!("input u(k-1) = {u_prev} is not finite")));
            }
            let p = self.schedule.params_at(k);
            match self.kind {
                PlantKind::Cstr => step_discrete(self.state, u_prev, &p, self.ts),
                PlantKind::CstrRk4 => step_rk4(self.state, u_prev, &p, self.ts, self.substeps),
                PlantKind::Modbus | PlantKind::Opcua | PlantKind::Fmu | PlantKind::Carma => {
                    unreachable!("refused by Emulator::from_scenario")
                }
            }
        };
        if let Some(reason) = self.check(x) {
            return Err(self.diverged(k, reason));
        }
        self.state = x;
        self.next_k = k + 1;
        Ok(self
            .schedule
            .measure(&mut self.noise, k, x.x2, u_prev, x.to_array()))
    }

    fn period_s(&self) -> f64 {
        self.ts
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::static_curve::equilibria_for_input;
    use hil_common::scenario::CstrParams;

    /// A scenario with `extra` TOML after the controller table (top-level keys must use
    /// [`scenario_top`]).
    fn scenario(extra: &str) -> Scenario {
        scenario_top("", extra)
    }

    fn scenario_top(top: &str, extra: &str) -> Scenario {
        let text = format!("{top}[controller]\nlaw = \"uhpc\"\nny = 15\nlambda = 15\n{extra}");
        Scenario::from_toml_str(&text, "emulator-test.toml").unwrap()
    }

    #[test]
    fn first_ticks_follow_eq_37() {
        let mut e = Emulator::from_scenario(&scenario(""));
        assert_eq!(e.period_s(), 0.3);
        let m0 = e.tick(0, 0.0).unwrap();
        assert_eq!((m0.k, m0.y, m0.x), (0, 0.0, [0.0, 0.0]));
        let m1 = e.tick(1, 0.0).unwrap();
        assert!((m1.x[0] - 0.0216).abs() < 1e-15);
        assert!((m1.x[1] - 0.1728).abs() < 1e-15);
        assert_eq!(m1.y, m1.x[1]);
        assert_eq!((m1.disturbance, m1.noise, m1.u_applied), (0.0, 0.0, 0.0));
        assert_eq!(e.state().to_array(), m1.x);
    }

    #[test]
    fn open_loop_at_u_zero_settles_on_the_lower_equilibrium() {
        let mut e = Emulator::from_scenario(&scenario(""));
        let mut last = None;
        for k in 0..2000 {
            last = Some(e.tick(k, 0.0).unwrap());
        }
        let lower = equilibria_for_input(0.0, &CstrParams::default())[0];
        let m = last.unwrap();
        assert!((m.x[1] - lower.y).abs() < 1e-12, "{m:?} vs {lower:?}");
        assert!((m.x[0] - lower.x1).abs() < 1e-12);
        assert!((m.y - 0.885_965_022_322_576).abs() < 1e-12);
    }

    #[test]
    fn rk4_kind_uses_the_continuous_model() {
        let mut e =
            Emulator::from_scenario(&scenario("[plant]\nkind = \"cstr-rk4\"\nsubsteps = 50\n"));
        e.tick(0, 0.0).unwrap();
        let m = e.tick(1, 0.0).unwrap();
        let expect = step_rk4(
            CstrState { x1: 0.0, x2: 0.0 },
            0.0,
            &CstrParams::default(),
            0.3,
            50,
        );
        assert_eq!(m.x, expect.to_array());
        assert!((m.x[1] - 0.1728).abs() > 1e-3);
    }

    #[test]
    fn huge_input_diverges_with_its_time_and_stays_diverged() {
        let mut e = Emulator::from_scenario(&scenario(""));
        e.tick(0, 0.0).unwrap();
        e.tick(1, 0.0).unwrap();
        // x2(2) = 0.306... + 0.3·0.3·1e6 ≈ 9e4, far above 50.
        let err = e.tick(2, 1e6).unwrap_err();
        match &err {
            PlantError::Diverged { k, t_s, reason } => {
                assert_eq!(*k, 2);
                assert!((t_s - 0.6).abs() < 1e-15);
                assert!(reason.contains("x2"), "{reason}");
            }
            other => panic!("{other:?}"),
        }
        assert!(
            err.to_string()
                .starts_with("diverged at t = 0.6 s (k = 2): x2"),
            "{err}"
        );
        // The state is the last good one; every later tick repeats the error.
        assert!((e.state().x2 - 0.1728).abs() < 1e-15);
        assert_eq!(e.tick(3, 0.0), Err(err.clone()));
        assert_eq!(e.tick(2, 0.0), Err(err));
    }

    #[test]
    fn non_finite_input_and_initial_state_out_of_range_are_divergences() {
        let mut e = Emulator::from_scenario(&scenario(""));
        e.tick(0, 0.0).unwrap();
        let err = e.tick(1, f64::NAN).unwrap_err();
        assert!(matches!(err, PlantError::Diverged { k: 1, .. }), "{err}");
        let mut e = Emulator::from_scenario(&scenario("[plant]\nx0 = [0.0, 60.0]\n"));
        let err = e.tick(0, 0.0).unwrap_err();
        assert!(
            matches!(err, PlantError::Diverged { k: 0, t_s, .. } if t_s == 0.0),
            "{err}"
        );
    }

    #[test]
    fn fig_11_initial_state_needs_a_wider_x1_range() {
        // The paper's Fig 11 starts at x1 = x2 = 2: x1 = 2 is outside the default
        // physical range [-0.5, 1.5] of a dimensionless concentration.
        let mut e = Emulator::from_scenario(&scenario("[plant]\nx0 = [2.0, 2.0]\n"));
        let err = e.tick(0, 0.0).unwrap_err();
        assert!(
            err.to_string().contains("x1 = 2.000000e0 left its range"),
            "{err}"
        );
        // Widened, the open loop at u = 0 falls back to the lower equilibrium.
        let mut e = Emulator::from_scenario(&scenario(
            "[plant]\nx0 = [2.0, 2.0]\nx1_range = [-0.5, 2.5]\n",
        ));
        let mut m = e.tick(0, 0.0).unwrap();
        for k in 1..3000 {
            m = e.tick(k, 0.0).unwrap();
        }
        assert!((m.y - 0.885_965_022_322_576).abs() < 1e-12, "{m:?}");
    }

    #[test]
    fn ticks_must_come_in_order() {
        let mut e = Emulator::from_scenario(&scenario(""));
        assert_eq!(
            e.tick(1, 0.0),
            Err(PlantError::OutOfOrder {
                expected: 0,
                got: 1
            })
        );
        e.tick(0, 0.0).unwrap();
        assert_eq!(
            e.tick(0, 0.0),
            Err(PlantError::OutOfOrder {
                expected: 1,
                got: 0
            })
        );
        // An out-of-order call changes nothing.
        let m = e.tick(1, 0.0).unwrap();
        assert!((m.x[1] - 0.1728).abs() < 1e-15);
        assert_eq!(e.next_tick(), 2);
    }

    #[test]
    fn load_and_parameter_change_enter_at_tick_814() {
        let sc = scenario(
            "[[events]]\nkind = \"load\"\nt = 244.0\nfraction_of_setpoint = 0.2\n\
             [[events]]\nkind = \"param_change\"\nt = 244.0\nda = 0.0648\nphi = 30.0\nb = 6.0\nbeta = 0.5\n",
        );
        let mut e = Emulator::from_scenario(&sc);
        let nominal = CstrParams::default();
        let new = CstrParams {
            da: 0.0648,
            phi: 30.0,
            b: 6.0,
            beta: 0.5,
        };
        let mut prev = e.state();
        for k in 0..=815u64 {
            let m = e.tick(k, 0.1).unwrap();
            if k > 0 {
                let p = if k >= 814 { new } else { nominal };
                assert_eq!(m.x, step_discrete(prev, 0.1, &p, 0.3).to_array(), "k = {k}");
            }
            let load = if k >= 814 { 0.2 * 3.0 } else { 0.0 };
            assert_eq!(m.disturbance, load, "k = {k}");
            assert_eq!(m.y, m.x[1] + load);
            prev = e.state();
        }
    }

    #[test]
    fn noise_is_seeded_and_drawn_only_while_active() {
        let sc = scenario_top(
            "seed = 11\n",
            "[[events]]\nkind = \"noise\"\nt = 3.0\nvariance = 0.005\n",
        );
        let run = || {
            let mut e = Emulator::from_scenario(&sc);
            (0..40u64)
                .map(|k| e.tick(k, 0.0).unwrap())
                .collect::<Vec<_>>()
        };
        let a = run();
        assert_eq!(a, run());
        // 3 s is k = 10: silent before, then the seeded stream from its first draw.
        assert!(a[..10].iter().all(|m| m.noise == 0.0 && m.y == m.x[1]));
        let mut n = OutputNoise::new(11);
        for m in &a[10..] {
            assert_eq!(m.noise, n.sample(0.005));
            assert_eq!(m.y, m.x[1] + m.noise);
        }
    }
}
