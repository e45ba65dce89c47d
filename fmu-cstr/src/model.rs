//! The model behind both FMI interfaces: the CSTR's variables, their value references and
//! the rules for reading and writing them, and the communication step.
//!
//! The physics is not re-implemented here: a step is exactly one call of
//! [`hil_plant::cstr::step_discrete`] (eq 37, `substeps = 0`) or [`hil_plant::cstr::step_rk4`]
//! (`substeps = N ≥ 1`) with `ts` = the communication step size, so an FMU stepped with
//! h = Ts reproduces the built-in emulator bit for bit.

use hil_common::scenario::CstrParams;
use hil_plant::cstr::{CstrState, step_discrete, step_rk4};

/// Value references, the same in FMI 2.0 and FMI 3.0 (`modelDescription.xml`).
pub mod vr {
    /// `u`: input, cooling jacket temperature (dimensionless), held over each step.
    pub const U: u32 = 0;
    /// `y`: output, reactor temperature x2 (dimensionless).
    pub const Y: u32 = 1;
    /// `x1`: output, reactant concentration (dimensionless).
    pub const X1: u32 = 2;
    /// `da`: tunable parameter, Damköhler number D_a.
    pub const DA: u32 = 3;
    /// `phi`: tunable parameter, activation energy φ.
    pub const PHI: u32 = 4;
    /// `b`: tunable parameter, heat of reaction coefficient B.
    pub const B: u32 = 5;
    /// `beta`: tunable parameter, heat transfer coefficient β.
    pub const BETA: u32 = 6;
    /// `x1_0`: fixed parameter, initial concentration x1(0).
    pub const X1_0: u32 = 7;
    /// `x2_0`: fixed parameter, initial temperature x2(0).
    pub const X2_0: u32 = 8;
    /// `substeps`: fixed integer parameter, 0 for eq (37), N ≥ 1 for RK4 with N sub-steps.
    pub const SUBSTEPS: u32 = 9;
    /// `time`: the independent variable (seconds in the stack).
    pub const TIME: u32 = 10;
}

/// Where an instance is in the life cycle both standards share (FMI 2.0 names in brackets
/// where they differ).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    /// Instantiated: parameters and the input may be set.
    Instantiated,
    /// Initialization Mode.
    Initialization,
    /// Step Mode (FMI 2.0: stepComplete): `DoStep` runs, the input and the tunable
    /// parameters may be set.
    Stepping,
    /// Terminated: values may be read, nothing set.
    Terminated,
    /// A step failed (non-finite state): values may be read; only `Reset` or `FreeInstance`
    /// go on.
    Error,
}

impl Phase {
    /// The phase's name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Instantiated => "Instantiated",
            Phase::Initialization => "Initialization Mode",
            Phase::Stepping => "Step Mode",
            Phase::Terminated => "Terminated",
            Phase::Error => "Error",
        }
    }
}

/// A refused read or write of a variable.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VariableError {
    /// No variable of this type has the value reference.
    #[error("value reference {0} is not a {1} variable of hil_cstr")]
    Unknown(u32, &'static str),
    /// The variable cannot be set in this phase (or ever: an output, `time`).
    #[error("{name} cannot be set in {phase}")]
    NotSettable {
        /// The variable's name.
        name: &'static str,
        /// The phase's name.
        phase: &'static str,
    },
    /// The value is outside the variable's domain.
    #[error("{name} = {value} refused: {why}")]
    Invalid {
        /// The variable's name.
        name: &'static str,
        /// The refused value, formatted.
        value: String,
        /// What the domain is.
        why: &'static str,
    },
}

/// A refused or failed communication step.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StepError {
    /// The step size is not a finite positive number.
    #[error("communication step size h = {0} is not a finite positive number")]
    StepSize(f64),
    /// The step left the state non-finite; the state is left at its value before the step.
    #[error(
        "the state is not finite after the step from t = {t} with h = {h} \
         (x1 = {x1}, x2 = {x2}, u = {u}; before the step x1 = {x1_prev}, x2 = {x2_prev})"
    )]
    NotFinite {
        /// Communication point the step started from.
        t: f64,
        /// Step size.
        h: f64,
        /// The non-finite x1 the step produced.
        x1: f64,
        /// The non-finite x2 the step produced.
        x2: f64,
        /// The input held over the step.
        u: f64,
        /// x1 before the step (kept).
        x1_prev: f64,
        /// x2 before the step (kept).
        x2_prev: f64,
    },
}

/// Nominal start value of `u`.
pub const U_START: f64 = 0.0;

/// The CSTR of one FMU instance: parameters, input, state and time.
#[derive(Debug, Clone, PartialEq)]
pub struct Cstr {
    /// Model parameters (`da`, `phi`, `b`, `beta`); the paper's nominal values at start.
    pub params: CstrParams,
    /// Initial state (`x1_0`, `x2_0`), taken over at the end of initialisation.
    pub x0: CstrState,
    /// 0: eq (37) over the step; N ≥ 1: RK4 with N sub-steps.
    pub substeps: u32,
    /// Input held over the next step.
    pub u: f64,
    /// State at the current communication point (meaningful from Step Mode on).
    pub x: CstrState,
    /// Start time given by the importer.
    pub start_time: f64,
    /// Current communication point.
    pub time: f64,
}

impl Default for Cstr {
    /// The start values of `modelDescription.xml`.
    fn default() -> Self {
        let x0 = CstrState { x1: 0.0, x2: 0.0 };
        Self {
            params: CstrParams::default(),
            x0,
            substeps: 0,
            u: U_START,
            x: x0,
            start_time: 0.0,
            time: 0.0,
        }
    }
}

fn finite(name: &'static str, value: f64) -> Result<f64, VariableError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(VariableError::Invalid {
            name,
            value: value.to_string(),
            why: "not a finite number",
        })
    }
}

impl Cstr {
    /// The state the outputs show: the initial state until initialisation ends (the initial
    /// unknowns y = x2_0, x1 = x1_0), the integrated state from then on.
    pub fn visible_state(&self, phase: Phase) -> CstrState {
        match phase {
            Phase::Instantiated | Phase::Initialization => self.x0,
            Phase::Stepping | Phase::Terminated | Phase::Error => self.x,
        }
    }

    /// The value of a real (FMI 3.0: Float64) variable. Reading is allowed in every phase.
    pub fn get_real(&self, phase: Phase, vr: u32) -> Result<f64, VariableError> {
        Ok(match vr {
            vr::U => self.u,
            vr::Y => self.visible_state(phase).x2,
            vr::X1 => self.visible_state(phase).x1,
            vr::DA => self.params.da,
            vr::PHI => self.params.phi,
            vr::B => self.params.b,
            vr::BETA => self.params.beta,
            vr::X1_0 => self.x0.x1,
            vr::X2_0 => self.x0.x2,
            vr::TIME => match phase {
                Phase::Instantiated | Phase::Initialization => self.start_time,
                Phase::Stepping | Phase::Terminated | Phase::Error => self.time,
            },
            _ => return Err(VariableError::Unknown(vr, "Real/Float64")),
        })
    }

    /// Set a real (FMI 3.0: Float64) variable. The input and the tunable parameters may be
    /// set from instantiation through Step Mode, the fixed parameters until initialisation
    /// ends, the outputs and `time` never; every value must be finite.
    pub fn set_real(&mut self, phase: Phase, vr: u32, value: f64) -> Result<(), VariableError> {
        let name = match vr {
            vr::U => "u",
            vr::Y => "y",
            vr::X1 => "x1",
            vr::DA => "da",
            vr::PHI => "phi",
            vr::B => "b",
            vr::BETA => "beta",
            vr::X1_0 => "x1_0",
            vr::X2_0 => "x2_0",
            vr::TIME => "time",
            _ => return Err(VariableError::Unknown(vr, "Real/Float64")),
        };
        let settable = match vr {
            vr::U | vr::DA | vr::PHI | vr::B | vr::BETA => matches!(
                phase,
                Phase::Instantiated | Phase::Initialization | Phase::Stepping
            ),
            vr::X1_0 | vr::X2_0 => matches!(phase, Phase::Instantiated | Phase::Initialization),
            _ => false,
        };
        if !settable {
            return Err(VariableError::NotSettable {
                name,
                phase: phase.name(),
            });
        }
        let value = finite(name, value)?;
        match vr {
            vr::U => self.u = value,
            vr::DA => self.params.da = value,
            vr::PHI => self.params.phi = value,
            vr::B => self.params.b = value,
            vr::BETA => self.params.beta = value,
            vr::X1_0 => self.x0.x1 = value,
            _ => self.x0.x2 = value,
        }
        Ok(())
    }

    /// The value of an integer (FMI 3.0: Int32) variable: `substeps`.
    pub fn get_integer(&self, vr: u32) -> Result<i32, VariableError> {
        match vr {
            vr::SUBSTEPS => Ok(i32::try_from(self.substeps).unwrap_or(i32::MAX)),
            _ => Err(VariableError::Unknown(vr, "Integer/Int32")),
        }
    }

    /// Set `substeps` (fixed: until initialisation ends; ≥ 0).
    pub fn set_integer(&mut self, phase: Phase, vr: u32, value: i32) -> Result<(), VariableError> {
        if vr != vr::SUBSTEPS {
            return Err(VariableError::Unknown(vr, "Integer/Int32"));
        }
        if !matches!(phase, Phase::Instantiated | Phase::Initialization) {
            return Err(VariableError::NotSettable {
                name: "substeps",
                phase: phase.name(),
            });
        }
        self.substeps = u32::try_from(value).map_err(|_| VariableError::Invalid {
            name: "substeps",
            value: value.to_string(),
            why: "must be 0 (eq 37) or a number of RK4 sub-steps ≥ 1",
        })?;
        Ok(())
    }

    /// End of initialisation: the state starts at (x1_0, x2_0), the time at the start time.
    pub fn initialize(&mut self) {
        self.x = self.x0;
        self.time = self.start_time;
    }

    /// One communication step from `t` over `h` with the input `u` held: exactly one call of
    /// [`step_discrete`]`(x, u, &p, h)` (`substeps = 0`) or [`step_rk4`]`(x, u, &p, h, N)`.
    ///
    /// A non-finite result is refused (the state keeps its value before the step).
    pub fn do_step(&mut self, t: f64, h: f64) -> Result<(), StepError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(StepError::StepSize(h));
        }
        let next = match self.substeps {
            0 => step_discrete(self.x, self.u, &self.params, h),
            n => step_rk4(self.x, self.u, &self.params, h, n),
        };
        if !next.is_finite() {
            return Err(StepError::NotFinite {
                t,
                h,
                x1: next.x1,
                x2: next.x2,
                u: self.u,
                x1_prev: self.x.x1,
                x2_prev: self.x.x2,
            });
        }
        self.x = next;
        self.time = t + h;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_step_is_one_call_of_the_plant_functions() {
        let mut m = Cstr {
            x0: CstrState { x1: 0.1, x2: 0.4 },
            ..Cstr::default()
        };
        m.initialize();
        m.u = 0.3;
        m.do_step(0.0, 0.3).unwrap();
        let p = CstrParams::default();
        assert_eq!(
            m.x,
            step_discrete(CstrState { x1: 0.1, x2: 0.4 }, 0.3, &p, 0.3)
        );
        m.substeps = 7;
        let before = m.x;
        m.do_step(0.3, 0.3).unwrap();
        assert_eq!(m.x, step_rk4(before, 0.3, &p, 0.3, 7));
        assert_eq!(m.time, 0.6);
    }

    #[test]
    fn outputs_show_the_initial_state_until_initialisation_ends() {
        let mut m = Cstr::default();
        m.set_real(Phase::Instantiated, vr::X2_0, 1.5).unwrap();
        assert_eq!(m.get_real(Phase::Initialization, vr::Y), Ok(1.5));
        m.initialize();
        assert_eq!(m.get_real(Phase::Stepping, vr::Y), Ok(1.5));
    }

    #[test]
    fn setting_follows_causality_and_variability() {
        let mut m = Cstr::default();
        assert!(m.set_real(Phase::Stepping, vr::U, 1.0).is_ok());
        assert!(m.set_real(Phase::Stepping, vr::DA, 0.08).is_ok());
        assert!(matches!(
            m.set_real(Phase::Stepping, vr::X1_0, 0.0),
            Err(VariableError::NotSettable { .. })
        ));
        assert!(matches!(
            m.set_real(Phase::Instantiated, vr::Y, 0.0),
            Err(VariableError::NotSettable { .. })
        ));
        assert!(matches!(
            m.set_real(Phase::Instantiated, vr::U, f64::NAN),
            Err(VariableError::Invalid { .. })
        ));
        assert!(matches!(
            m.set_integer(Phase::Instantiated, vr::SUBSTEPS, -1),
            Err(VariableError::Invalid { .. })
        ));
        assert!(matches!(
            m.set_integer(Phase::Stepping, vr::SUBSTEPS, 4),
            Err(VariableError::NotSettable { .. })
        ));
        assert_eq!(
            m.get_real(Phase::Stepping, 99),
            Err(VariableError::Unknown(99, "Real/Float64"))
        );
    }

    #[test]
    fn a_non_finite_step_is_refused_and_keeps_the_state() {
        let mut m = Cstr::default();
        m.params.da = 1e3;
        m.initialize();
        let mut t = 0.0;
        let err = loop {
            let before = m.x;
            match m.do_step(t, 0.3) {
                Ok(()) => t += 0.3,
                Err(e) => {
                    assert_eq!(m.x, before);
                    break e;
                }
            }
            assert!(t < 30.0, "never diverged");
        };
        assert!(matches!(err, StepError::NotFinite { .. }), "{err}");
        assert!(matches!(m.do_step(0.0, 0.0), Err(StepError::StepSize(_))));
    }
}
