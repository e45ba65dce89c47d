//! The one module of the stack that touches iceoryx2.
//!
//! Everything a process needs to talk to its stack goes through [`Transport`] (one node per
//! process), typed [`Sender`]s (publisher + notifier: "send, then notify") and
//! [`Receiver`]s (subscriber + listener), a [`Waiter`] that sleeps on one or more event
//! listeners with a timeout, the launcher's helpers [`missing_services`],
//! [`alive_nodes`], [`dead_nodes`], [`service_names`] and [`remove_stale_nodes`], and [`remove_domain`] for tests and
//! benchmarks. A later network link (Zenoh) implements the same surface; nothing outside
//! this module names an iceoryx2 type (but for the `ZeroCopySend` derive of the samples),
//! and iceoryx2's errors reach callers only as the sources of a [`TransportError`].
//!
//! # Signals
//!
//! Every node and every WaitSet is created with `SignalHandlingMode::Disabled`: iceoryx2
//! installs no handler of its own (its handlers would replace ours at the first wait and
//! make busy loops unkillable). Each process owns SIGINT and SIGTERM through
//! [`ShutdownFlag`] (signal-hook flags): the handler only sets an atomic flag, then writes
//! a byte to the flag's [`SignalPipe`]. Every wait's `ppoll` watches that pipe while the
//! flag is down, so a wait in progress returns [`Wake::Interrupted`] at once, on whichever
//! thread the signal landed and however long its timeout (a signal that comes just before
//! the `ppoll` finds the pipe readable). The loops therefore sleep until their next event
//! or deadline, not in short slices. A listener's own [`EventListener::timed_wait`] returns
//! 0 notifications, the loop sees the flag, finishes its tick and drops its ports and node before returning from `main` (never
//! `process::exit`, which would leave a dead node behind). An interrupted wait is never an
//! error: on Linux a process stopped (SIGSTOP) and continued (SIGCONT) has its wait fail
//! with EINTR though no handler ran, and carries on.
//!
//! # QoS
//!
//! Fixed per service in [`crate::services::Qos`] and used identically by every process
//! (`open_or_create` with the same values), see there for the reasons.
//!
//! # Files
//!
//! # Threads
//!
//! A [`Transport`] and its ports are `!Send` (iceoryx2's `ipc` variant): each lives on the
//! thread that opened it. A process that must publish from a thread it does not own (the
//! bridge publishes from Zenoh's callbacks) opens [`Transport::open_threadsafe`] instead:
//! iceoryx2's `ipc_threadsafe` variant, the same shared memory and services (the two
//! variants differ only in how a port guards its own state, a mutex instead of nothing),
//! whose [`Sender`]s are `Send`. Only senders are offered there.
//!
//! - this file: [`Transport`], the node of one process, and the services it opens;
//! - `ports.rs`: [`Sender`], [`Receiver`], [`EventListener`] and [`Sequenced`];
//! - `waiting.rs`: [`Waiter`], [`Armed`] and [`Wake`];
//! - `admin.rs`: readiness marks ([`ReadyMark`], [`missing_services`]) and the nodes of a
//!   stack ([`alive_nodes`], [`remove_stale_nodes`]);
//! - `domain.rs`: a stack's own iceoryx2 domain (`StackNames::iceoryx_config`,
//!   [`remove_domain`]);
//! - `signals.rs`: [`ShutdownFlag`] and [`SignalPipe`];
//! - `error.rs`: [`TransportError`].

use std::fmt::Debug;

use iceoryx2::prelude::*;
use iceoryx2::service::Service as IceoryxService;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

use crate::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use crate::services::{Depth, Qos, ServiceId, StackNames};
use iceoryx2::service::builder::publish_subscribe::{
    PublishSubscribeOpenError, PublishSubscribeOpenOrCreateError,
};

mod admin;
mod domain;
mod error;
mod linger;
mod ports;
mod signals;
pub mod waiting;

pub use admin::{
    CleanupFailure, NodeInfo, ReadyMark, StaleCleanup, alive_nodes, dead_nodes, is_loop_node,
    missing_services, remove_stale_nodes, service_names,
};
pub use domain::{
    ATTACHED_GRACE, ClaimError, DomainCleanup, refuse_running, remove_domain,
    remove_domain_if_idle, wait_until_free,
};
pub use error::{SourceError, TransportError};
pub use linger::{MIN_PUBLISHER_LIFE, linger_left, linger_since};
pub use ports::{EventListener, Receiver, Sender, Sequenced};
pub use signals::{ShutdownFlag, SignalPipe};
pub use waiting::{Armed, Waiter, Wake};

type Result<T> = std::result::Result<T, TransportError>;

fn service_name(full: &str) -> Result<ServiceName> {
    ServiceName::new(full).map_err(|e| TransportError::Service {
        service: full.into(),
        step: Some("invalid service name".into()),
        source: e.into(),
    })
}

/// iceoryx2's thread-safe IPC variant (see "Threads" in the module docs): a
/// `Transport<ThreadSafe>` opens [`Sender`]s that can be moved to and shared between threads.
pub type ThreadSafe = iceoryx2::service::ipc_threadsafe::Service;

/// The iceoryx2 node of one process of one stack (`S`: the iceoryx2 variant, `ipc` unless
/// opened with [`Transport::open_threadsafe`]).
///
/// Dropping it (after its ports) releases every resource of the process, and **the last
/// node of the stack to go removes the stack's domain** ([`remove_domain_if_idle`]): a
/// `hil top` still attached when a run ended, a `hil setpoint`, a replay or a process
/// started by hand leave nothing in `/dev/shm` or under `/tmp/hil-iox/` when they end, on
/// an error or a stop request too (a process killed by a signal cannot; `hil ls` shows
/// what it left as stale, with the command that removes it).
pub struct Transport<S: IceoryxService = ipc::Service> {
    names: StackNames,
    role: String,
    /// `None` only while being dropped.
    node: Option<Node<S>>,
}

impl<S: IceoryxService> Drop for Transport<S> {
    fn drop(&mut self) {
        drop(self.node.take());
        // Best effort: a failure leaves what `hil ls` shows as stale.
        let _ = remove_domain_if_idle(&self.names);
    }
}

impl<S: IceoryxService> Debug for Transport<S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Transport")
            .field("stack", &self.names.stack())
            .field("role", &self.role)
            .finish()
    }
}

impl Transport {
    /// Create the node `role` (e.g. `plant`) on the stack's own iceoryx2 domain.
    ///
    /// Sets iceoryx2's log level from `IOX2_LOG_LEVEL`, defaulting to `Warn`.
    pub fn open(names: &StackNames, role: &str) -> Result<Self> {
        Self::open_variant(names, role)
    }
}

impl Transport<ThreadSafe> {
    /// Create the node `role` on the stack's own domain, with the thread-safe variant: its
    /// [`Sender`]s are `Send` (see "Threads" in the module docs).
    pub fn open_threadsafe(names: &StackNames, role: &str) -> Result<Self> {
        Self::open_variant(names, role)
    }
}

impl<S: IceoryxService> Transport<S> {
    fn node(&self) -> &Node<S> {
        self.node
            .as_ref()
            .expect("the node lives until the transport is dropped")
    }

    fn open_variant(names: &StackNames, role: &str) -> Result<Self> {
        set_log_level_from_env_or(LogLevel::Warn);
        let node_err = |source: SourceError| TransportError::Node {
            stack: names.stack().into(),
            role: role.into(),
            source,
        };
        let node_name = NodeName::new(role).map_err(|e| node_err(e.into()))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&names.iceoryx_config())
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<S>()
            .map_err(|e| node_err(e.into()))?;
        Ok(Self {
            names: names.clone(),
            role: role.into(),
            node: Some(node),
        })
    }

    /// The stack's names.
    pub fn names(&self) -> &StackNames {
        &self.names
    }

    /// Open (or create) `id` with its [`Qos`], or with a larger subscriber queue and history
    /// (`depth`): a service created here gets both; an existing one must hold the queue,
    /// and one created with a shorter history is opened with what it has.
    fn pubsub<T: Sequenced>(
        &self,
        id: &ServiceId,
        depth: Option<Depth>,
    ) -> Result<(String, PubSubFactory<S, T, ()>, Qos)> {
        let full = self.names.service(id);
        let mut qos = id.qos().expect("a publish-subscribe service has a QoS");
        if let Some(d) = depth {
            qos.subscriber_buffer = qos.subscriber_buffer.max(d.queue);
            qos.history_size = qos.history_size.max(d.history);
        }
        let name = service_name(&full)?;
        let build = |history: usize| {
            self.node()
                .service_builder(&name)
                .publish_subscribe::<T>()
                .max_publishers(qos.max_publishers)
                .max_subscribers(qos.max_subscribers)
                .history_size(history)
                .subscriber_max_buffer_size(qos.subscriber_buffer)
                .open_or_create()
        };
        let default_history = id.qos().map_or(0, |q| q.history_size);
        let svc = match build(qos.history_size) {
            Err(PublishSubscribeOpenOrCreateError::PublishSubscribeOpenError(
                PublishSubscribeOpenError::DoesNotSupportRequestedMinHistorySize,
            )) if qos.history_size > default_history => build(default_history),
            r => r,
        }
        .map_err(|e| TransportError::Service {
            service: full.clone(),
            step: None,
            source: e.into(),
        })?;
        Ok((full, svc, qos))
    }

    fn event(&self, id: &ServiceId) -> Result<(String, EventFactory<S>)> {
        let full = self.names.service(id);
        let ev = self
            .node()
            .service_builder(&service_name(&full)?)
            .event()
            .open_or_create()
            .map_err(|e| TransportError::Service {
                service: full.clone(),
                step: None,
                source: e.into(),
            })?;
        Ok((full, ev))
    }

    /// Sensor samples out (plant): publisher of `sensor`, notifier of `sensor_event`.
    pub fn sensor_sender(&self) -> Result<Sender<SensorSample, S>> {
        self.sender(ServiceId::Sensor, Some(ServiceId::SensorEvent))
    }
    /// Commands out (controller): the only publisher of `command`, notifier of `command_event`.
    pub fn command_sender(&self) -> Result<Sender<ActuatorCommand, S>> {
        self.sender(ServiceId::Command, Some(ServiceId::CommandEvent))
    }
    /// Setpoints out (`hil setpoint`), no event: the controller polls each iteration.
    pub fn setpoint_sender(&self) -> Result<Sender<Setpoint, S>> {
        self.sender(ServiceId::Setpoint, None)
    }
    /// Stats out (plant, controller), no event: the monitor drains them when it wakes.
    pub fn stats_sender(&self) -> Result<Sender<Stats, S>> {
        self.sender(ServiceId::Stats, None)
    }
}

impl Transport {
    /// Sensor samples in (controller, monitor), with a listener on `sensor_event`.
    pub fn sensor_receiver(&self) -> Result<Receiver<SensorSample>> {
        self.receiver(ServiceId::Sensor, Some(ServiceId::SensorEvent), None)
    }
    /// Sensor samples in with a queue of at least `depth.queue` samples (the monitor, sized by
    /// its stall tolerance: `services::monitor_queue`) and a history of `depth.history`
    /// (`services::monitor_history`). The service must be created with the queue (the
    /// monitor starts first) or already hold it; otherwise opening fails. A service created
    /// with a shorter history gives what it has.
    pub fn sensor_receiver_queued(&self, depth: Depth) -> Result<Receiver<SensorSample>> {
        self.receiver(ServiceId::Sensor, Some(ServiceId::SensorEvent), Some(depth))
    }
    /// Sensor samples in without a listener, for observers that poll (`hil top`): the
    /// plant's notify never reaches them, so watching costs the loop one queue push per
    /// sample and no wake-up.
    pub fn sensor_observer(&self) -> Result<Receiver<SensorSample>> {
        self.receiver(ServiceId::Sensor, None, None)
    }
    /// Commands in (plant, monitor), with a listener on `command_event`.
    pub fn command_receiver(&self) -> Result<Receiver<ActuatorCommand>> {
        self.receiver(ServiceId::Command, Some(ServiceId::CommandEvent), None)
    }
    /// Commands in with a queue and a history of `depth` (the monitor; see
    /// [`Self::sensor_receiver_queued`]).
    pub fn command_receiver_queued(&self, depth: Depth) -> Result<Receiver<ActuatorCommand>> {
        self.receiver(
            ServiceId::Command,
            Some(ServiceId::CommandEvent),
            Some(depth),
        )
    }
    /// Commands in without a listener, for observers that poll (see
    /// [`sensor_observer`](Self::sensor_observer)).
    pub fn command_observer(&self) -> Result<Receiver<ActuatorCommand>> {
        self.receiver(ServiceId::Command, None, None)
    }
    /// Setpoints in (controller; the monitor may record them).
    pub fn setpoint_receiver(&self) -> Result<Receiver<Setpoint>> {
        self.receiver(ServiceId::Setpoint, None, None)
    }
    /// Stats in (monitor).
    pub fn stats_receiver(&self) -> Result<Receiver<Stats>> {
        self.receiver(ServiceId::Stats, None, None)
    }
    /// Stats in with the last [`MONITOR_STATS_HISTORY`](crate::services::MONITOR_STATS_HISTORY)
    /// of each publisher first (the monitor, which creates the service with that history).
    pub fn stats_receiver_with_history(&self) -> Result<Receiver<Stats>> {
        let history = crate::services::MONITOR_STATS_HISTORY;
        let queue = Qos::STATS.subscriber_buffer;
        self.receiver(ServiceId::Stats, None, Some(Depth { queue, history }))
    }

    /// A waiter for this process's listeners.
    pub fn waiter(&self) -> Result<Waiter> {
        Waiter::new()
    }
}

#[cfg(test)]
mod tests;
