//! The controller under test in this process: the controller's own loop
//! (`hil_controller::process::ControlLoop`, what `hil-controller` runs) over in-memory edges
//! instead of iceoryx2. Each sample is one iteration of that loop, so the answers are the
//! process's, without a stack (the unit tests; wherever no stack can run).

use std::cell::RefCell;
use std::rc::Rc;

use hil_common::clock::MonotonicClock;
use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use hil_common::transport::TransportError;
use hil_controller::Controller;
use hil_controller::process::{CommandSink, ControlLoop, SensorSource, Wake};

use super::ControllerUnderTest;

/// What the loop's edges hold between two iterations.
#[derive(Debug, Default)]
struct Queues {
    samples: Vec<SensorSample>,
    setpoints: Vec<Setpoint>,
    commands: Vec<ActuatorCommand>,
}

/// The loop's inputs: what [`InProcess`] queued.
struct Inputs(Rc<RefCell<Queues>>);

impl SensorSource for Inputs {
    fn wait(&mut self, _timeout_ns: u64) -> Result<(), TransportError> {
        Ok(())
    }
    fn consume_notifications(&mut self) -> Result<(), TransportError> {
        Ok(())
    }
    fn drain_samples(&mut self, out: &mut Vec<SensorSample>) -> Result<(), TransportError> {
        out.append(&mut self.0.borrow_mut().samples);
        Ok(())
    }
    fn drain_setpoints(&mut self, out: &mut Vec<Setpoint>) -> Result<(), TransportError> {
        out.append(&mut self.0.borrow_mut().setpoints);
        Ok(())
    }
}

/// The loop's outputs: the commands, for [`InProcess`] to hand back.
struct Outputs(Rc<RefCell<Queues>>);

impl CommandSink for Outputs {
    fn publish(&mut self, command: ActuatorCommand) -> Result<(), TransportError> {
        self.0.borrow_mut().commands.push(command);
        Ok(())
    }
    fn publish_stats(&mut self, _stats: Stats) -> Result<(), TransportError> {
        Ok(())
    }
    fn log(&mut self, _line: &str) {}
}

/// What can go wrong in process.
#[derive(Debug, thiserror::Error)]
pub enum InProcessError {
    /// The loop's edges failed (they do not: kept for the loop's signature).
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// The loop did not answer the sample.
    #[error("the loop did not answer k = {k}")]
    NoAnswer {
        /// The tick.
        k: u64,
    },
}

/// A controller's loop, run one iteration per sample.
pub struct InProcess {
    lp: ControlLoop<Inputs, Outputs, MonotonicClock>,
    queues: Rc<RefCell<Queues>>,
}

impl InProcess {
    /// The loop of `controller` (as `hil-controller` builds it from a scenario).
    pub fn new(controller: Controller) -> Self {
        let queues = Rc::new(RefCell::new(Queues::default()));
        let lp = ControlLoop::new(
            controller,
            Wake::Event,
            0,
            Inputs(queues.clone()),
            Outputs(queues.clone()),
            MonotonicClock,
            Box::new(|| false),
        );
        Self { lp, queues }
    }
}

impl ControllerUnderTest for InProcess {
    type Error = InProcessError;

    fn setpoint(&mut self, sp: Setpoint) -> Result<(), InProcessError> {
        self.queues.borrow_mut().setpoints.push(sp);
        Ok(())
    }

    fn answer(&mut self, s: SensorSample) -> Result<ActuatorCommand, InProcessError> {
        self.queues.borrow_mut().samples.push(s);
        self.lp.iteration()?;
        let mut q = self.queues.borrow_mut();
        let found = q.commands.iter().rev().find(|c| c.k == s.k).copied();
        q.commands.clear();
        found.ok_or(InProcessError::NoAnswer { k: s.k })
    }
}

impl std::fmt::Debug for InProcess {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("InProcess")
            .field("counters", &self.lp.counters())
            .finish()
    }
}
