//! The plant's edges over the stack's iceoryx2 services (through `hil_common::transport`):
//! commands from the `command` service, y(k) to `sensor`, counters to `stats`.

use std::time::Duration;

use hil_common::samples::{ActuatorCommand, SensorSample, Stats};
use hil_common::transport::{Armed, Receiver, Sender, TransportError};

use super::io::{CommandSource, SensorSink};

/// The WaitSet rounds its timeout up to the next millisecond (epoll), ns.
const WAITSET_RESOLUTION_NS: u64 = 1_000_000;

/// Commands from the controller: the receiver and its listener, attached to a WaitSet once.
#[derive(Debug)]
pub struct StackCommands<'a> {
    commands: &'a Receiver<ActuatorCommand>,
    armed: Armed<'a, 'a>,
}

impl<'a> StackCommands<'a> {
    /// Over `commands`, whose listener is armed in `armed`.
    pub fn new(commands: &'a Receiver<ActuatorCommand>, armed: Armed<'a, 'a>) -> Self {
        Self { commands, armed }
    }
}

impl CommandSource for StackCommands<'_> {
    fn drain(&mut self, out: &mut Vec<ActuatorCommand>) -> Result<(), TransportError> {
        self.commands.drain_into(out).map(|_| ())
    }

    fn wait(&mut self, timeout_ns: u64) -> Result<(), TransportError> {
        self.armed
            .wait(Duration::from_nanos(timeout_ns))
            .map(|_| ())
    }

    fn wait_granularity_ns(&self) -> u64 {
        WAITSET_RESOLUTION_NS
    }
}

/// The sensor and stats publishers.
#[derive(Debug)]
pub struct StackSink {
    sensor: Sender<SensorSample>,
    stats: Sender<Stats>,
}

impl StackSink {
    /// Over the plant's two publishers.
    pub fn new(sensor: Sender<SensorSample>, stats: Sender<Stats>) -> Self {
        Self { sensor, stats }
    }
}

impl SensorSink for StackSink {
    fn publish(&mut self, sample: SensorSample) -> Result<(), TransportError> {
        self.sensor.send(sample).map(|_| ())
    }

    fn publish_stats(&mut self, stats: Stats) -> Result<(), TransportError> {
        self.stats.send(stats).map(|_| ())
    }

    fn refresh_connections(&mut self) -> Result<(), TransportError> {
        self.sensor.update_connections()
    }
}
