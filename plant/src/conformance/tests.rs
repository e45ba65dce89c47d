//! The suite on the plants that need no device: the built-in CSTR under both integrators and
//! the CARMA model (a model file written to a scratch directory, as `hil identify` writes
//! one). The FMU, Modbus and OPC UA runs are integration tests (`hil-tests`,
//! `tests/tests/it/plant_conformance.rs`): they need the packed FMU and the test devices.

use hil_common::Scenario;

use super::{Check, Kind, Mark, Subject};
use crate::{CarmaPlant, Emulator};

/// The CSTR's step input: u = 0.5 lifts it off its start (x = 0).
const CSTR_STEP_U: f64 = 0.5;

fn scenario(plant: &str) -> Scenario {
    let text = format!("[controller]\nlaw = \"uhpc\"\nny = 6\nlambda = 4.0\n{plant}");
    Scenario::from_toml_str(&text, "conformance.toml").expect("a valid scenario")
}

fn emulator(plant: &str, name: &str) -> Subject<Emulator> {
    Subject::new(
        name,
        scenario(plant),
        Kind::Model,
        CSTR_STEP_U,
        Box::new(Emulator::from_scenario),
    )
}

mod emulator_cstr {
    crate::plant_conformance_tests!(super::emulator("", "emulator cstr"));
}

mod emulator_cstr_rk4 {
    crate::plant_conformance_tests!(super::emulator(
        "[plant]\nkind = \"cstr-rk4\"\nsubsteps = 10\n",
        "emulator cstr-rk4"
    ));
}

/// The paper's identified model (section 5) as `hil identify` writes it, read from a file.
fn carma() -> Subject<CarmaPlant> {
    let dir = tempfile::tempdir().expect("a scratch directory");
    let file = dir.path().join("model.toml");
    std::fs::write(
        &file,
        "a = [1.0, -1.8419, 0.8422]\nb = [0.09, -0.0888]\nc = [1.0, -0.0681, -0.0401]\nd = 1\n",
    )
    .expect("the model file");
    let sc = scenario(&format!(
        "[plant]\nkind = \"carma\"\n[plant.carma]\nfile = {:?}\ny_offset = 1.0\nu_offset = 0.0\n",
        file.display().to_string()
    ));
    Subject::new(
        "carma",
        sc,
        Kind::Model,
        1.0,
        Box::new(move |sc| {
            // The scratch directory lives as long as the factory.
            let _ = &dir;
            CarmaPlant::from_scenario(sc).expect("the model file loads")
        }),
    )
    .mark(
        Check::OnePeriodPerTick,
        Mark::NotApplicable(
            "a sampled model: its difference equation is one step per tick at the period it \
             was identified at, whatever `ts` says (one tick is one period by definition; \
             halving ts cannot halve its step)",
        ),
    )
}

mod carma_model {
    crate::plant_conformance_tests!(super::carma());
}

/// A device in memory behind [`crate::field::FieldPlant`]: the field path of the suite,
/// without a process or a socket (the real devices run in `hil-tests`).
mod field_in_memory {
    use std::cell::RefCell;
    use std::rc::Rc;
    use std::time::Duration;

    use super::super::{FieldProbe, Kind, Subject};
    use super::scenario;
    use crate::field::actuator::{Actuator, Encoding};
    use crate::field::{
        Exchange, FieldError, FieldLink, FieldPlant, LinkCounters, LinkError, LinkEvent, Plausible,
        Reading,
    };
    use crate::process::ProcessBackend;

    /// The device: a first-order lag stepped once per exchange, its actuator's log.
    #[derive(Debug, Default)]
    struct Device {
        down: bool,
        connected: bool,
        y: f64,
        written: Vec<f64>,
    }

    #[derive(Debug)]
    struct Link {
        device: Rc<RefCell<Device>>,
        events: Vec<LinkEvent>,
    }

    impl Link {
        fn up(&mut self) -> Result<(), FieldError> {
            let mut d = self.device.borrow_mut();
            if d.down {
                if d.connected {
                    self.events.push(LinkEvent::Lost("pulled".into()));
                }
                d.connected = false;
                return Err(LinkError::Transport("the device is gone".into()).into());
            }
            if !d.connected {
                d.connected = true;
                self.events.push(LinkEvent::Connected { reconnect: false });
            }
            Ok(())
        }
    }

    impl Drop for Link {
        fn drop(&mut self) {
            self.device.borrow_mut().connected = false;
        }
    }

    impl FieldLink for Link {
        type Command = f64;
        fn protocol(&self) -> &'static str {
            "memory"
        }
        fn endpoint(&self) -> &str {
            "in-process"
        }
        fn has_heartbeat(&self) -> bool {
            true
        }
        fn connect(&mut self) -> Result<(), String> {
            self.up().map_err(|e| e.to_string())
        }
        fn exchange(&mut self, u: &f64, _heartbeat: u16) -> Exchange {
            if let Err(e) = self.up() {
                return Exchange::failed(&e);
            }
            let mut d = self.device.borrow_mut();
            d.written.push(*u);
            d.y += 0.2 * (*u - d.y);
            Exchange {
                write_u: Ok(()),
                read_y: Ok(Reading {
                    y: d.y,
                    doubt: None,
                }),
                heartbeat: Ok(()),
            }
        }
        fn write_u(&mut self, u: &f64) -> Result<(), FieldError> {
            self.up()?;
            self.device.borrow_mut().written.push(*u);
            Ok(())
        }
        fn take_events(&mut self) -> Vec<LinkEvent> {
            std::mem::take(&mut self.events)
        }
        fn counters(&self) -> LinkCounters {
            LinkCounters::default()
        }
    }

    /// u as an f64, as is.
    #[derive(Debug, Clone, Copy)]
    struct Plain;

    impl Encoding for Plain {
        type Encoded = f64;
        fn data_type(&self) -> &'static str {
            "f64"
        }
        fn encode_within(&self, value: f64, lo: f64, hi: f64) -> Option<(f64, f64)> {
            let v = value.clamp(lo, hi);
            Some((v, v))
        }
    }

    type MemoryPlant = FieldPlant<Link, Plain>;

    impl ProcessBackend for MemoryPlant {
        fn log(&mut self) -> Vec<String> {
            self.take_log()
        }
    }

    fn subject() -> Subject<MemoryPlant> {
        let device = Rc::new(RefCell::new(Device::default()));
        let (d1, d2, d3, d4) = (
            device.clone(),
            device.clone(),
            device.clone(),
            device.clone(),
        );
        let probe = FieldProbe {
            written: Box::new(move || d1.borrow().written.clone()),
            lose: Box::new(move || d2.borrow_mut().down = true),
            restore: Box::new(move || d3.borrow_mut().down = false),
            tick_budget: Duration::from_secs(1),
            reconnect_within: Duration::from_secs(5),
        };
        let build = move |sc: &hil_common::Scenario| {
            let link = Link {
                device: device.clone(),
                events: Vec::new(),
            };
            let actuator = Actuator::new(Plain, -2.0, 8.0, sc.plant.u0).expect("limits");
            let y = Plausible {
                range: sc.plant.x2_range,
                y0: sc.plant.x0[1],
            };
            let mut p = FieldPlant::new(link, actuator, sc.ts, y);
            p.connect().expect("the device is up");
            p
        };
        Subject::new(
            "field plant on an in-memory device",
            scenario(""),
            Kind::Field(probe),
            0.5,
            Box::new(build),
        )
        .with_release(Box::new(move |_: &MemoryPlant| {
            let d = d4.clone();
            Box::new(move || d.borrow().connected.then(|| "its connection".to_string()))
        }))
    }

    crate::plant_conformance_tests!(subject());
}

/// `run_all` runs every check on fresh subjects.
#[test]
fn run_all_runs_every_check_on_the_emulator() {
    super::run_all(|| emulator("", "emulator cstr (run_all)"));
}

/// The suite itself: each check fails a backend with the fault it is there to catch.
mod the_suite_catches {
    use std::path::Path;

    use super::super::{Check, Kind, Mark, Subject, run};
    use super::{CSTR_STEP_U, scenario};
    use crate::Emulator;
    use crate::backend::{Measurement, PlantBackend, PlantError};
    use crate::process::{FinishError, ProcessBackend};

    /// What is wrong with a [`Faulty`] emulator.
    #[derive(Debug, Clone, Copy, PartialEq)]
    enum Fault {
        /// The measurement says k + 1.
        WrongK,
        /// Steps 0.3 s whatever `ts` is.
        FixedStep,
        /// Applies u0, whatever it is given.
        IgnoresInput,
        /// Applies the value `command_ready` announced, not the tick's.
        AppliesAnnounced,
        /// Claims a second of work per tick.
        OverstatesWork,
        /// Never leaves its range: a silent good value.
        NoRange,
        /// Writes no report.
        NoReport,
    }

    #[derive(Debug)]
    struct Faulty {
        inner: Emulator,
        fault: Fault,
        ts: f64,
        u0: f64,
        announced: Option<f64>,
    }

    impl PlantBackend for Faulty {
        fn tick(&mut self, k: u64, u_prev: f64) -> Result<Measurement, PlantError> {
            let u = match (self.fault, self.announced.take()) {
                (Fault::IgnoresInput, _) => self.u0,
                (Fault::AppliesAnnounced, Some(a)) => a,
                _ => u_prev,
            };
            let mut m = self.inner.tick(k, u)?;
            m.u_applied = u_prev;
            if self.fault == Fault::WrongK {
                m.k += 1;
            }
            Ok(m)
        }
        fn command_ready(&mut self, _: u64, u: f64) {
            self.announced = Some(u);
        }
        fn period_s(&self) -> f64 {
            self.ts
        }
        fn last_work_ns(&self) -> u64 {
            if self.fault == Fault::OverstatesWork {
                1_000_000_000
            } else {
                0
            }
        }
    }

    impl ProcessBackend for Faulty {
        fn finish(&self, out: Option<&Path>) -> Result<(), FinishError> {
            if let (Some(dir), false) = (out, self.fault == Fault::NoReport) {
                let write = |e| FinishError::Write {
                    path: dir.display().to_string(),
                    source: e,
                };
                std::fs::create_dir_all(dir).map_err(write)?;
                std::fs::write(dir.join("faulty.json"), "{}\n").map_err(write)?;
            }
            Ok(())
        }
    }

    fn faulty(fault: Fault) -> Subject<Faulty> {
        let build = move |sc: &hil_common::Scenario| {
            let mut inner = sc.clone();
            if fault == Fault::FixedStep {
                inner.ts = 0.3;
            }
            if fault == Fault::NoRange {
                inner.plant.x2_range = [f64::MIN, f64::MAX];
            }
            Faulty {
                inner: Emulator::from_scenario(&inner),
                fault,
                ts: sc.ts,
                u0: sc.plant.u0,
                announced: None,
            }
        };
        Subject::new(
            &format!("emulator with fault {fault:?}"),
            scenario(""),
            Kind::Model,
            CSTR_STEP_U,
            Box::new(build),
        )
        .with_report("faulty.json")
    }

    /// `check` must fail on `fault` (and the sound emulator passes it: the other tests).
    fn caught(check: Check, fault: Fault) {
        run(
            check,
            faulty(fault).mark(check, Mark::Fails("the fault the check is there to catch")),
        );
    }

    #[test]
    fn a_sound_wrapper_passes_everything() {
        super::super::run_all(|| {
            let mut s = faulty(Fault::NoReport);
            s.report_file = None;
            s
        });
    }

    #[test]
    fn a_wrong_k() {
        caught(Check::StepLength, Fault::WrongK);
    }

    #[test]
    fn a_step_that_ignores_ts() {
        caught(Check::OnePeriodPerTick, Fault::FixedStep);
    }

    #[test]
    fn an_ignored_input() {
        caught(Check::HeldInput, Fault::IgnoresInput);
    }

    #[test]
    fn an_announced_command_applied_instead_of_the_ticks() {
        caught(Check::CommandReady, Fault::AppliesAnnounced);
    }

    #[test]
    fn overstated_work() {
        caught(Check::TimeReporting, Fault::OverstatesWork);
    }

    #[test]
    fn a_silent_good_value_outside_the_range() {
        caught(Check::FailureReporting, Fault::NoRange);
    }

    #[test]
    fn a_missing_report() {
        caught(Check::Shutdown, Fault::NoReport);
    }
}
