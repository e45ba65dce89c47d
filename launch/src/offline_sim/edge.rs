//! The in-memory edge between the plant loop and the control loop: what iceoryx2 is to the
//! live stack, in one thread and without a clock of its own.
//!
//! The plant publishes y(k) into the [`Wire`]; when its lockstep command window then waits
//! for u(k), the wait runs the control loop for one wake-up, which answers y(k) with u(k)
//! into the wire; the plant's next drain takes it. The monitor's [`Recorder`] sees every
//! sample as it is published, as the live monitor subscribes to both services. Samples are
//! numbered per service from 0, as the live ports number them.

use std::cell::RefCell;
use std::collections::VecDeque;
use std::rc::Rc;

use hil_common::clock::ManualClock;
use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use hil_common::transport::TransportError;
use hil_controller::process::{CommandSink, ControlLoop, SensorSource};
use hil_monitor::recorder::Recorder;
use hil_plant::process::{CommandSource, SensorSink};

/// The control loop as the simulator runs it: over the wire's controller ends.
pub type SimControlLoop = ControlLoop<ControllerIn, ControllerOut, ManualClock>;

/// What is in flight between the loops, and what the monitor made of it.
#[derive(Debug)]
pub struct Wire {
    sensors: VecDeque<SensorSample>,
    commands: VecDeque<ActuatorCommand>,
    sensor_seq: u64,
    command_seq: u64,
    stats_seq: u64,
    /// The monitor's recorder: every sample of both loops, in publication order.
    pub recorder: Recorder,
}

/// A wire shared by the four ends.
pub type SharedWire = Rc<RefCell<Wire>>;

impl Wire {
    /// An empty wire recording into `recorder`.
    pub fn shared(recorder: Recorder) -> SharedWire {
        Rc::new(RefCell::new(Self {
            sensors: VecDeque::new(),
            commands: VecDeque::new(),
            sensor_seq: 0,
            command_seq: 0,
            stats_seq: 0,
            recorder,
        }))
    }

    fn record_stats(&mut self, mut stats: Stats) {
        stats.seq = self.stats_seq;
        self.stats_seq += 1;
        self.recorder.on_stats(&stats);
    }
}

/// The plant's command source: a wait with no command in hand runs the control loop.
pub struct PlantIn {
    wire: SharedWire,
    control: SimControlLoop,
    clock: ManualClock,
    /// Whether the control loop answered the `END_OF_RUN` sample.
    ended: bool,
}

impl PlantIn {
    /// The plant's end of `wire`, pumping `control`; `clock` is the loops' clock.
    pub fn new(wire: SharedWire, control: SimControlLoop, clock: ManualClock) -> Self {
        Self {
            wire,
            control,
            clock,
            ended: false,
        }
    }

    /// Run the control loop until it answered every sample in flight. Returns whether it
    /// answered the `END_OF_RUN` sample.
    pub fn pump(&mut self) -> Result<bool, TransportError> {
        while !self.ended && !self.wire.borrow().sensors.is_empty() {
            self.ended |= self.control.iteration()?;
        }
        Ok(self.ended)
    }

    /// The control loop back, once the plant is done.
    pub fn into_control(self) -> SimControlLoop {
        self.control
    }
}

impl CommandSource for PlantIn {
    fn drain(&mut self, out: &mut Vec<ActuatorCommand>) -> Result<(), TransportError> {
        out.extend(self.wire.borrow_mut().commands.drain(..));
        Ok(())
    }

    /// The controller runs now; if it still left no command (it cannot: it answers every
    /// sample), the whole timeout passes, so that the plant's lockstep timeout ends the run
    /// instead of a loop without end.
    fn wait(&mut self, timeout_ns: u64) -> Result<(), TransportError> {
        self.pump()?;
        if self.wire.borrow().commands.is_empty() {
            self.clock.advance(timeout_ns);
        }
        Ok(())
    }
}

/// The plant's sensor sink: y(k) onto the wire and into the recorder.
pub struct PlantOut {
    wire: SharedWire,
}

impl PlantOut {
    /// The plant's publishing end of `wire`.
    pub fn new(wire: SharedWire) -> Self {
        Self { wire }
    }
}

impl SensorSink for PlantOut {
    fn publish(&mut self, mut sample: SensorSample) -> Result<(), TransportError> {
        let mut w = self.wire.borrow_mut();
        sample.seq = w.sensor_seq;
        w.sensor_seq += 1;
        w.recorder.on_sensor(&sample);
        w.sensors.push_back(sample);
        Ok(())
    }

    fn publish_stats(&mut self, stats: Stats) -> Result<(), TransportError> {
        self.wire.borrow_mut().record_stats(stats);
        Ok(())
    }

    /// The plant's log lines (watchdog transitions, stalls) cannot occur in lockstep with a
    /// controller that answers every sample; the offline run has no log.
    fn log(&mut self, _: &str) {}
}

/// The controller's inputs: the sensor samples on the wire; no live setpoints offline.
pub struct ControllerIn {
    wire: SharedWire,
}

impl ControllerIn {
    /// The controller's receiving end of `wire`.
    pub fn new(wire: SharedWire) -> Self {
        Self { wire }
    }
}

impl SensorSource for ControllerIn {
    /// Samples are in flight whenever the plant runs the control loop: nothing to wait for.
    fn wait(&mut self, _timeout_ns: u64) -> Result<(), TransportError> {
        Ok(())
    }

    fn consume_notifications(&mut self) -> Result<(), TransportError> {
        Ok(())
    }

    fn drain_samples(&mut self, out: &mut Vec<SensorSample>) -> Result<(), TransportError> {
        out.extend(self.wire.borrow_mut().sensors.drain(..));
        Ok(())
    }

    fn drain_setpoints(&mut self, _: &mut Vec<Setpoint>) -> Result<(), TransportError> {
        Ok(())
    }
}

/// The controller's outputs: u(k) onto the wire and into the recorder.
pub struct ControllerOut {
    wire: SharedWire,
}

impl ControllerOut {
    /// The controller's publishing end of `wire`.
    pub fn new(wire: SharedWire) -> Self {
        Self { wire }
    }
}

impl CommandSink for ControllerOut {
    fn publish(&mut self, mut command: ActuatorCommand) -> Result<(), TransportError> {
        let mut w = self.wire.borrow_mut();
        command.seq = w.command_seq;
        w.command_seq += 1;
        w.recorder.on_command(&command);
        w.commands.push_back(command);
        Ok(())
    }

    fn publish_stats(&mut self, stats: Stats) -> Result<(), TransportError> {
        self.wire.borrow_mut().record_stats(stats);
        Ok(())
    }

    /// The controller's log lines (a refused setpoint, a re-entry) cannot occur offline:
    /// there are no live setpoints and the controller starts with the plant.
    fn log(&mut self, _: &str) {}
}
