//! The iceoryx2 side of `hil top` and `hil ls`, through `hil_common::transport` only.
//!
//! A watcher only subscribes, and without listeners: the plant's and controller's
//! notifications never reach it, so a watched loop does one more queue push per sample and
//! no more wake-ups. It polls its queues a few times a second. The services keep iceoryx2's
//! safe overflow, so a watcher that falls behind (a slow terminal, a stopped `hil top`)
//! loses its oldest samples, which it counts ([`super::state::ViewCounters::missed`]), and
//! never blocks a publisher. It runs at normal priority and takes one of the eight
//! subscriber slots of `sensor`, `command` and `stats`
//! (`hil_common::services::WATCHED_SUBSCRIBERS`, see `docs/transport.md`).

use hil_common::clock::now_ns;
use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use hil_common::services::StackNames;
use hil_common::transport::{Receiver, Sender, Transport, TransportError};

use super::state::Batch;

/// Where a view takes its samples from: the live stack, or a test's fake.
pub trait WatchSource {
    /// Append every sample queued since the last call to `out`.
    fn drain(&mut self, out: &mut Batch) -> anyhow::Result<()>;
}

/// Where a setpoint typed in the view goes: the stack's `setpoint` service, or a test's fake.
pub trait SetpointSink {
    /// Publish the new reference `value` (units of y).
    fn send(&mut self, value: f64) -> anyhow::Result<()>;
}

/// The subscriptions of one watcher on one stack.
///
/// Field order is drop order: ports before the node.
#[derive(Debug)]
pub struct LiveSource {
    sensor: Option<Receiver<SensorSample>>,
    command: Option<Receiver<ActuatorCommand>>,
    stats: Receiver<Stats>,
    setpoint: Option<Sender<Setpoint>>,
    transport: Transport,
}

impl LiveSource {
    /// Watch the whole loop of `names` as node `role` (sensor, command and stats).
    pub fn open(names: &StackNames, role: &str) -> Result<Self, TransportError> {
        let transport = Transport::open(names, role)?;
        let sensor = Some(transport.sensor_observer()?);
        let command = Some(transport.command_observer()?);
        let stats = transport.stats_receiver()?;
        Ok(Self {
            sensor,
            command,
            stats,
            setpoint: None,
            transport,
        })
    }

    /// Only the stats of `names` (what `hil ls` needs), as node `role`.
    pub fn open_stats(names: &StackNames, role: &str) -> Result<Self, TransportError> {
        let transport = Transport::open(names, role)?;
        let stats = transport.stats_receiver()?;
        Ok(Self {
            sensor: None,
            command: None,
            stats,
            setpoint: None,
            transport,
        })
    }
}

impl WatchSource for LiveSource {
    fn drain(&mut self, out: &mut Batch) -> anyhow::Result<()> {
        if let Some(s) = &self.sensor {
            s.drain_into(&mut out.sensors)?;
        }
        if let Some(c) = &self.command {
            c.drain_into(&mut out.commands)?;
        }
        self.stats.drain_into(&mut out.stats)?;
        Ok(())
    }
}

impl SetpointSink for LiveSource {
    /// The path of `hil setpoint`: one `Setpoint` sample on the stack's `setpoint` service.
    /// The publisher is created at the first setpoint and kept, so the controller has
    /// attached to it by the time it polls (the watcher lives on).
    fn send(&mut self, value: f64) -> anyhow::Result<()> {
        if !value.is_finite() {
            anyhow::bail!("setpoint {value}: must be a finite number");
        }
        if self.setpoint.is_none() {
            self.setpoint = Some(self.transport.setpoint_sender()?);
        }
        let tx = self.setpoint.as_mut().expect("created above");
        tx.send(Setpoint {
            t_ns: now_ns(),
            value,
            ..Default::default()
        })?;
        Ok(())
    }
}
