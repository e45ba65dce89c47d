//! The iceoryx2 side of the monitor, through `hil_common::transport` only: subscribers of
//! the stack's `setpoint`, `sensor`, `command` and `stats` services, a waiter on the sensor
//! and command events, and the readiness mark `ready/monitor`.
//!
//! The monitor only subscribes: it never publishes or notifies, so it cannot slow the loop.
//! Subscriber queues are the services' own (4096 samples for sensor and command, see
//! `hil_common::services::Qos`); with safe overflow a monitor that falls behind loses its
//! oldest samples, which shows as sequence gaps in the report, and never blocks a publisher.

use crate::pump::SampleSource;
use crate::record::{Record, Sample};
use hil_common::clock::now_ns;
use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use hil_common::services::StackNames;
use hil_common::transport::{ReadyMark, Receiver, Sequenced, Transport, TransportError, Waiter};
use std::time::Duration;

/// Node name of the monitor in its stack.
pub const ROLE: &str = "monitor";

/// Every subscription of the monitor on one stack.
///
/// Field order is drop order: ports and the waiter go before the node.
#[derive(Debug)]
pub struct StackSource {
    _ready: ReadyMark,
    waiter: Waiter,
    setpoint: Receiver<Setpoint>,
    sensor: Receiver<SensorSample>,
    command: Receiver<ActuatorCommand>,
    stats: Receiver<Stats>,
    sensors: Vec<SensorSample>,
    commands: Vec<ActuatorCommand>,
    setpoints: Vec<Setpoint>,
    stats_buf: Vec<Stats>,
    _transport: Transport,
}

impl StackSource {
    /// Open the monitor's node on stack `names` and subscribe to everything.
    ///
    /// Stats are subscribed last: the launcher takes the existence of `sensor`, `command`
    /// and `stats` as the monitor's readiness, so by then every subscriber is in place.
    pub fn open(names: &StackNames) -> Result<Self, TransportError> {
        let transport = Transport::open(names, ROLE)?;
        let setpoint = transport.setpoint_receiver()?;
        let sensor = transport.sensor_receiver()?;
        let command = transport.command_receiver()?;
        let stats = transport.stats_receiver()?;
        let waiter = transport.waiter()?;
        let ready = transport.announce_ready()?;
        Ok(Self {
            _ready: ready,
            waiter,
            setpoint,
            sensor,
            command,
            stats,
            sensors: Vec::with_capacity(256),
            commands: Vec::with_capacity(256),
            setpoints: Vec::new(),
            stats_buf: Vec::new(),
            _transport: transport,
        })
    }
}

impl SampleSource for StackSource {
    type Error = TransportError;

    /// Sleep on the sensor and command events (setpoints and stats carry no event; they are
    /// drained on every wake-up, at the latest after `timeout`).
    fn wait(&mut self, timeout: Duration) -> Result<(), TransportError> {
        let listeners: Vec<_> = [self.sensor.listener(), self.command.listener()]
            .into_iter()
            .flatten()
            .collect();
        // Events, timeout and a signal all lead to a drain; the pump checks the stop flag.
        self.waiter.wait(&listeners, timeout)?;
        Ok(())
    }

    /// Take every queued sample; each service's batch is stamped with the time it was taken.
    fn drain(&mut self, out: &mut Vec<Record>) -> Result<(), TransportError> {
        fn take<T: Sequenced>(
            rx: &Receiver<T>,
            buf: &mut Vec<T>,
            out: &mut Vec<Record>,
            wrap: fn(T) -> Sample,
        ) -> Result<(), TransportError> {
            buf.clear();
            if rx.drain_into(buf)? > 0 {
                let t_recv_ns = now_ns();
                out.extend(buf.iter().map(|&v| Record {
                    t_recv_ns,
                    sample: wrap(v),
                }));
            }
            Ok(())
        }
        take(&self.sensor, &mut self.sensors, out, Sample::Sensor)?;
        take(&self.command, &mut self.commands, out, Sample::Command)?;
        take(&self.setpoint, &mut self.setpoints, out, Sample::Setpoint)?;
        take(&self.stats, &mut self.stats_buf, out, Sample::Stats)?;
        Ok(())
    }
}
