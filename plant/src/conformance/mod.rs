//! The plant seam's conformance suite: what the plant loop ([`crate::process::PlantLoop`])
//! relies on of a [`ProcessBackend`], written once and run for every plant kind (the
//! built-in CSTR, the CARMA model, FMUs, Modbus and OPC UA devices), in the manner of
//! iceoryx2's conformance tests: generic checks ([`checks`]) over a [`Subject`] — a factory
//! closure that builds a fresh backend for a scenario, and what the kind lets the suite
//! observe — instantiated as one `#[test]` per check by
//! [`plant_conformance_tests!`](crate::plant_conformance_tests).
//!
//! What the loop uses, and so what is checked ([`Check`]):
//! - [`Check::StepLength`]: `tick(k, ..)` for k = 0, 1, 2, … only (anything else is
//!   [`PlantError::OutOfOrder`](crate::PlantError::OutOfOrder) and changes nothing), each
//!   measurement says its k, `period_s()` is the scenario's `ts`, a model is deterministic
//!   (the `skip` policy advances it unseen, lockstep replays it);
//! - [`Check::OnePeriodPerTick`]: a model advances one period per tick (half the period,
//!   two ticks: the same displacement; a device runs on its own clock and passes);
//! - [`Check::HeldInput`]: the `u_prev` of `tick(k, u_prev)` is what acts over
//!   [t_{k−1}, t_k] (and is reported as `u_applied`): y(k) answers it, nothing before does;
//!   a device's actuator receives it;
//! - [`Check::CommandReady`]: `command_ready(k, u)` before `tick(k + 1, ..)` leaves a model
//!   unchanged and puts u on a device's actuator at once; the tick's own `u_prev` (the
//!   guard may have held or clamped) is what stays applied;
//! - [`Check::SafeValue`]: through the real loop on a manual clock, a controller that goes
//!   silent: the watchdog's safe value is what the backend is given, reports and (a device)
//!   receives;
//! - [`Check::TimeReporting`]: `last_work_ns()` never exceeds the wall time of the tick it
//!   describes (the loop subtracts it from the tick's work before it looks for host
//!   stalls), a model's measurements are finite and `GOOD`;
//! - [`Check::FailureReporting`]: a model that leaves `plant.x2_range` is
//!   [`PlantError::Diverged`](crate::PlantError::Diverged) at that very tick, with
//!   t = k·Ts, and stays diverged; a lost device is a bad-quality sample that repeats the
//!   last good y (never an error, never a wait beyond the link's budget), said in the
//!   process log (`log()`, which drains), an implausible one is `OUT_OF_RANGE`, and a
//!   restored device is read again;
//! - [`Check::Shutdown`]: `finish` writes its report (valid JSON) or nothing, returns an
//!   error where the report cannot be written, works after a divergence; dropping the
//!   backend releases what it held (a device connection, an FMU's library and files).
//!
//! A variant that does not pass a check carries a [`Mark`]: [`Mark::Fails`] (a finding:
//! the check still runs and must still fail, so that a fix is noticed) or
//! [`Mark::NotApplicable`] (skipped, with the reason printed).
//!
//! ```no_run
//! use hil_common::Scenario;
//! use hil_plant::Emulator;
//! use hil_plant::conformance::{Kind, Subject};
//!
//! fn emulator() -> Subject<Emulator> {
//!     let toml = "[controller]\nlaw = \"uhpc\"\nny = 6\nlambda = 4.0\n";
//!     let sc = Scenario::from_toml_str(toml, "conformance").unwrap();
//!     Subject::new("cstr", sc, Kind::Model, 0.5, Box::new(|sc| Emulator::from_scenario(sc)))
//! }
//!
//! mod cstr {
//!     hil_plant::plant_conformance_tests!(super::emulator());
//! }
//! # fn main() {}
//! ```

pub mod checks;
pub mod harness;
#[cfg(test)]
mod tests;

use std::time::Duration;

use hil_common::Scenario;

use crate::process::ProcessBackend;

/// Builds a fresh backend for a scenario (the subject's, or a variant a check derived from
/// it: another `ts`, a narrower `plant.x2_range`). It panics when it cannot: a setup
/// failure, not a finding.
pub type Factory<B> = Box<dyn FnMut(&Scenario) -> B>;

/// Given a live backend, a probe that says what it still holds (`Some(what)`) or that
/// everything is released (`None`); asked before and after the backend is dropped.
pub type ReleaseProbe<B> = Box<dyn Fn(&B) -> Box<dyn Fn() -> Option<String>>>;

/// One plant kind under test.
pub struct Subject<B> {
    /// Its name in the checks' messages.
    pub name: String,
    /// The scenario the factory builds from (the checks derive variants of it).
    pub scenario: Scenario,
    /// Builds a fresh backend.
    pub build: Factory<B>,
    /// A model or a device, with what the suite can observe of a device.
    pub kind: Kind,
    /// A finite input other than `plant.u0`, inside the actuator's limits, that moves the
    /// plant away from its start, units of u. Values the suite writes are `plant.u0`, this,
    /// and their midpoint.
    pub step_u: f64,
    /// The file `finish` writes into its directory; `None`: it writes none.
    pub report_file: Option<&'static str>,
    /// How to see that a dropped backend released what it held; `None`: it holds nothing
    /// outside its own memory.
    pub release: Option<ReleaseProbe<B>>,
    /// The checks this variant is known not to pass, or to which it does not apply.
    pub marks: Vec<(Check, Mark)>,
}

impl<B> Subject<B> {
    /// A subject with no report file, no release probe and no marks.
    pub fn new(name: &str, scenario: Scenario, kind: Kind, step_u: f64, build: Factory<B>) -> Self {
        Self {
            name: name.to_string(),
            scenario,
            build,
            kind,
            step_u,
            report_file: None,
            release: None,
            marks: Vec::new(),
        }
    }

    /// The same, writing `file` in `finish`.
    pub fn with_report(mut self, file: &'static str) -> Self {
        self.report_file = Some(file);
        self
    }

    /// The same, with a release probe.
    pub fn with_release(mut self, probe: ReleaseProbe<B>) -> Self {
        self.release = Some(probe);
        self
    }

    /// The same, with `check` marked.
    pub fn mark(mut self, check: Check, mark: Mark) -> Self {
        self.marks.push((check, mark));
        self
    }

    /// A fresh backend for the subject's scenario.
    pub fn fresh(&mut self) -> B {
        let sc = self.scenario.clone();
        (self.build)(&sc)
    }

    /// A fresh backend for a variant of the scenario.
    pub fn fresh_with(&mut self, change: impl FnOnce(&mut Scenario)) -> B {
        let mut sc = self.scenario.clone();
        change(&mut sc);
        (self.build)(&sc)
    }
}

/// What the plant is, as far as the suite can tell.
pub enum Kind {
    /// A model computed inside the tick (emulator, CARMA, FMU): y(k) is a function of the
    /// scenario and u(0..k−1) alone, so two fresh backends given the same inputs agree bit
    /// for bit.
    Model,
    /// A device in the field, running on its own clock.
    Field(FieldProbe),
}

/// What the suite can see of and do to a device.
pub struct FieldProbe {
    /// Every value the device's actuator received so far, oldest first, units of u.
    pub written: Box<dyn Fn() -> Vec<f64>>,
    /// Make the device unreachable (a killed device, a pulled cable).
    pub lose: Box<dyn FnMut()>,
    /// Bring it back.
    pub restore: Box<dyn FnMut()>,
    /// Longest one tick may take whatever the device does (the link's timeout, a margin).
    pub tick_budget: Duration,
    /// Longest the link may take to read the device again once it is back (its backoff,
    /// the device's start, a margin).
    pub reconnect_within: Duration,
}

/// One check of the suite.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Check {
    /// Ticks in order, each saying its k; `period_s`; a model deterministic.
    StepLength,
    /// A model's tick is one period of it.
    OnePeriodPerTick,
    /// `u_prev` is what is applied.
    HeldInput,
    /// `command_ready` semantics.
    CommandReady,
    /// The watchdog's safe value reaches the plant (through the loop).
    SafeValue,
    /// `last_work_ns` and the measurement's fields.
    TimeReporting,
    /// Divergence, a lost device, an implausible reading.
    FailureReporting,
    /// `finish` and drop.
    Shutdown,
}

impl Check {
    /// Every check, in the order above.
    pub const ALL: [Check; 8] = [
        Check::StepLength,
        Check::OnePeriodPerTick,
        Check::HeldInput,
        Check::CommandReady,
        Check::SafeValue,
        Check::TimeReporting,
        Check::FailureReporting,
        Check::Shutdown,
    ];
}

/// Why a check is not expected to pass for a variant.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// The check does not apply to this kind: it is skipped, the reason printed.
    NotApplicable(&'static str),
    /// A finding: the variant fails the check. The check still runs and must fail; once it
    /// passes, the mark must go.
    Fails(&'static str),
}

/// Run `check` on `subject`, as its mark says; panics when the check fails unmarked, or
/// passes marked [`Mark::Fails`].
pub fn run<B: ProcessBackend>(check: Check, mut subject: Subject<B>) {
    let mark = subject
        .marks
        .iter()
        .find(|(c, _)| *c == check)
        .map(|(_, m)| *m);
    let name = subject.name.clone();
    match mark {
        None => checks::run(check, &mut subject),
        Some(Mark::NotApplicable(why)) => {
            eprintln!("conformance: {name}: {check:?} does not apply: {why}");
        }
        Some(Mark::Fails(why)) => {
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                checks::run(check, &mut subject)
            }));
            match r {
                Err(_) => eprintln!("conformance: {name}: {check:?} fails as marked: {why}"),
                Ok(()) => {
                    panic!("conformance: {name} now passes {check:?}: remove its mark ({why})")
                }
            }
        }
    }
}

/// Every check on a fresh subject each, in order (a subject that is costly to set up
/// several times over may be run this way in one test).
pub fn run_all<B: ProcessBackend>(mut subject: impl FnMut() -> Subject<B>) {
    for check in Check::ALL {
        run(check, subject());
    }
}

/// One `#[test]` per [`Check`] for the subject that `$subject` (an expression, evaluated
/// afresh in each test) builds: put it in a module of its own per variant.
#[macro_export]
macro_rules! plant_conformance_tests {
    ($subject:expr) => {
        #[test]
        fn step_length() {
            $crate::conformance::run($crate::conformance::Check::StepLength, $subject);
        }
        #[test]
        fn one_period_per_tick() {
            $crate::conformance::run($crate::conformance::Check::OnePeriodPerTick, $subject);
        }
        #[test]
        fn held_input() {
            $crate::conformance::run($crate::conformance::Check::HeldInput, $subject);
        }
        #[test]
        fn command_ready() {
            $crate::conformance::run($crate::conformance::Check::CommandReady, $subject);
        }
        #[test]
        fn safe_value() {
            $crate::conformance::run($crate::conformance::Check::SafeValue, $subject);
        }
        #[test]
        fn time_reporting() {
            $crate::conformance::run($crate::conformance::Check::TimeReporting, $subject);
        }
        #[test]
        fn failure_reporting() {
            $crate::conformance::run($crate::conformance::Check::FailureReporting, $subject);
        }
        #[test]
        fn shutdown() {
            $crate::conformance::run($crate::conformance::Check::Shutdown, $subject);
        }
    };
}
