//! The controller's edges over the stack's iceoryx2 services (through
//! `hil_common::transport`): samples from `sensor` and `setpoint`, u(k) to `command`, counters
//! to `stats`. The sensor event is waited on by its listener alone, with a timeout: the
//! controller waits for one thing only, so it needs no WaitSet.

use std::time::Duration;

use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use hil_common::transport::{Receiver, Sender, TransportError};

use super::io::{CommandSink, SensorSource};

/// The sensor and setpoint subscribers.
#[derive(Debug)]
pub struct StackInputs {
    sensor: Receiver<SensorSample>,
    setpoints: Receiver<Setpoint>,
}

impl StackInputs {
    /// Over the controller's two subscribers.
    pub fn new(sensor: Receiver<SensorSample>, setpoints: Receiver<Setpoint>) -> Self {
        Self { sensor, setpoints }
    }
}

impl SensorSource for StackInputs {
    fn wait(&mut self, timeout_ns: u64) -> Result<(), TransportError> {
        match self.sensor.listener() {
            Some(l) => l.timed_wait(Duration::from_nanos(timeout_ns)).map(|_| ()),
            None => Ok(()),
        }
    }

    fn consume_notifications(&mut self) -> Result<(), TransportError> {
        match self.sensor.listener() {
            Some(l) => l.drain().map(|_| ()),
            None => Ok(()),
        }
    }

    fn drain_samples(&mut self, out: &mut Vec<SensorSample>) -> Result<(), TransportError> {
        self.sensor.drain_into(out).map(|_| ())
    }

    fn drain_setpoints(&mut self, out: &mut Vec<Setpoint>) -> Result<(), TransportError> {
        self.setpoints.drain_into(out).map(|_| ())
    }
}

/// The command and stats publishers.
#[derive(Debug)]
pub struct StackOutputs {
    commands: Sender<ActuatorCommand>,
    stats: Sender<Stats>,
}

impl StackOutputs {
    /// Over the controller's two publishers.
    pub fn new(commands: Sender<ActuatorCommand>, stats: Sender<Stats>) -> Self {
        Self { commands, stats }
    }
}

impl CommandSink for StackOutputs {
    fn publish(&mut self, command: ActuatorCommand) -> Result<(), TransportError> {
        self.commands.send(command).map(|_| ())
    }

    fn publish_stats(&mut self, stats: Stats) -> Result<(), TransportError> {
        self.stats.send(stats).map(|_| ())
    }
}
