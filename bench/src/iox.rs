//! The iceoryx2 transports: the stack's own (`hil_common::transport`) with a WaitSet or busy
//! polling, and the bare ports of [`crate::transport_variant`] (raw API, default event
//! with a WaitSet or a lone listener, or the semaphore event variant).

use std::time::Duration;

use hil_common::clock::now_ns;
use hil_common::samples::{ActuatorCommand, SensorSample};
use hil_common::transport::{Armed, Receiver, Sender, Sequenced};

use crate::link::{PingLink, PongLink};
use crate::transport_variant::{BareArmed, DefaultPort, SemaphorePort};

/// One side on the stack's transport: a sender, a receiver and, when sleeping, the
/// receiver's listener armed on a WaitSet (`None`: busy polling).
pub struct StackSide<'a, Out: Sequenced, In: Sequenced> {
    /// Publisher + notifier.
    pub tx: Sender<Out>,
    /// Subscriber + listener.
    pub rx: &'a Receiver<In>,
    /// The armed listener; `None` polls.
    pub armed: Option<Armed<'a, 'a>>,
    inbox: Vec<In>,
    next: usize,
}

impl<'a, Out: Sequenced, In: Sequenced> StackSide<'a, Out, In> {
    /// A side from its ports.
    pub fn new(tx: Sender<Out>, rx: &'a Receiver<In>, armed: Option<Armed<'a, 'a>>) -> Self {
        Self {
            tx,
            rx,
            armed,
            inbox: Vec::with_capacity(64),
            next: 0,
        }
    }

    /// What `hil-plant` / `hil-controller` do: sleep on the event (or spin), then
    /// `drain_into` (update_connections + receive until empty), until a sample or the deadline.
    fn recv_until(&mut self, deadline_ns: u64) -> anyhow::Result<Option<In>> {
        loop {
            if self.next < self.inbox.len() {
                self.next += 1;
                return Ok(Some(self.inbox[self.next - 1]));
            }
            self.inbox.clear();
            self.next = 0;
            let now = now_ns();
            if let Some(armed) = &self.armed {
                if now >= deadline_ns {
                    return Ok(None);
                }
                armed.wait(Duration::from_nanos(deadline_ns - now))?;
            } else if now >= deadline_ns {
                return Ok(None);
            } else {
                std::hint::spin_loop();
            }
            self.rx.drain_into(&mut self.inbox)?;
        }
    }
}

impl PingLink for StackSide<'_, SensorSample, ActuatorCommand> {
    fn send(&mut self, s: &SensorSample) -> anyhow::Result<()> {
        self.tx.send(*s)?;
        Ok(())
    }
    fn recv(&mut self, deadline_ns: u64) -> anyhow::Result<Option<ActuatorCommand>> {
        self.recv_until(deadline_ns)
    }
}

impl PongLink for StackSide<'_, ActuatorCommand, SensorSample> {
    fn recv(&mut self, slice_ns: u64) -> anyhow::Result<Option<SensorSample>> {
        self.recv_until(now_ns() + slice_ns)
    }
    fn send(&mut self, c: &ActuatorCommand) -> anyhow::Result<()> {
        self.tx.send(*c)?;
        Ok(())
    }
}

/// One side on a bare iceoryx2 port, with the way it sleeps.
pub enum BareSide<'a, Out, In>
where
    Out: Sequenced,
    In: Sequenced,
{
    /// Default event, listener attached to a WaitSet.
    WaitSet {
        /// The port.
        port: &'a DefaultPort<Out, In>,
        /// Its listener on a WaitSet.
        armed: BareArmed<'a, 'a, Out, In>,
    },
    /// Default event, `Listener::timed_wait` alone.
    Listener(&'a DefaultPort<Out, In>),
    /// Semaphore event variant, `Listener::blocking_wait` (its only real sleep).
    Semaphore(&'a SemaphorePort<Out, In>),
}

impl<Out: Sequenced, In: Sequenced> BareSide<'_, Out, In> {
    fn send_value(&self, v: Out) -> anyhow::Result<()> {
        match self {
            BareSide::WaitSet { port, .. } | BareSide::Listener(port) => port.send(v)?,
            BareSide::Semaphore(port) => port.send(v)?,
        }
        Ok(())
    }

    fn try_recv(&self) -> anyhow::Result<Option<In>> {
        Ok(match self {
            BareSide::WaitSet { port, .. } | BareSide::Listener(port) => port.try_recv()?,
            BareSide::Semaphore(port) => port.try_recv()?,
        })
    }

    /// Receive first, sleep only when nothing is queued (as in the notes' pong loop).
    fn recv_until(&self, deadline_ns: u64) -> anyhow::Result<Option<In>> {
        loop {
            if let Some(v) = self.try_recv()? {
                return Ok(Some(v));
            }
            let now = now_ns();
            if now >= deadline_ns {
                return Ok(None);
            }
            let left = Duration::from_nanos(deadline_ns - now);
            match self {
                BareSide::WaitSet { armed, .. } => {
                    armed.wait(left)?;
                }
                BareSide::Listener(port) => {
                    port.timed_wait(left)?;
                }
                BareSide::Semaphore(port) => {
                    port.blocking_wait()?;
                }
            }
        }
    }
}

impl PingLink for BareSide<'_, SensorSample, ActuatorCommand> {
    fn send(&mut self, s: &SensorSample) -> anyhow::Result<()> {
        self.send_value(*s)
    }
    fn recv(&mut self, deadline_ns: u64) -> anyhow::Result<Option<ActuatorCommand>> {
        self.recv_until(deadline_ns)
    }
}

impl PongLink for BareSide<'_, ActuatorCommand, SensorSample> {
    fn recv(&mut self, slice_ns: u64) -> anyhow::Result<Option<SensorSample>> {
        self.recv_until(now_ns() + slice_ns)
    }
    fn send(&mut self, c: &ActuatorCommand) -> anyhow::Result<()> {
        self.send_value(*c)
    }
}
