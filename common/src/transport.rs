//! The one module of the stack that touches iceoryx2.
//!
//! Everything a process needs to talk to its stack goes through [`Transport`] (one node per
//! process), typed [`Sender`]s (publisher + notifier: "send, then notify") and
//! [`Receiver`]s (subscriber + listener), a [`Waiter`] that sleeps on one or more event
//! listeners with a timeout, and the launcher's helpers [`missing_services`],
//! [`alive_nodes`] and [`remove_stale_nodes`]. A later network link (Zenoh) implements the
//! same surface; nothing outside this file names an iceoryx2 type.
//!
//! # Signals
//!
//! Every node and every WaitSet is created with `SignalHandlingMode::Disabled`: iceoryx2
//! installs no handler of its own (its handlers would replace ours at the first wait and
//! make busy loops unkillable). Each process owns SIGINT and SIGTERM through
//! [`ShutdownFlag`] (signal-hook flags): the handler only sets an atomic flag; a wait in
//! progress returns [`Wake::Interrupted`] (epoll is interrupted by the signal), the loop
//! sees the flag, finishes its tick and drops its ports and node before returning from
//! `main` (never `process::exit`, which would leave a dead node behind).
//!
//! # QoS
//!
//! Fixed per service in [`crate::services::Qos`] and used identically by every process
//! (`open_or_create` with the same values), see there for the reasons.

use std::fmt::Debug;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::time::Duration;

use iceoryx2::node::NodeView;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use iceoryx2::waitset::WaitSetRunResult;
use thiserror::Error;

use crate::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use crate::services::{Pattern, Qos, ServiceId, StackNameError, StackNames};

/// What went wrong talking to the stack.
#[derive(Debug, Error)]
pub enum TransportError {
    /// The stack name is not usable.
    #[error(transparent)]
    Stack(#[from] StackNameError),
    /// The node of this process could not be created.
    #[error("cannot create the iceoryx2 node `{role}` of stack `{stack}`: {reason}")]
    Node {
        /// Stack name.
        stack: String,
        /// Node (process role) name.
        role: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// A service could not be opened or created (e.g. incompatible QoS or type).
    #[error("cannot open or create service `{service}`: {reason}")]
    Service {
        /// Full service name.
        service: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// The service already has as many publishers as it admits.
    #[error(
        "service `{service}` admits {max} publisher(s) and already has them: is another process of this stack running?"
    )]
    PublisherLimit {
        /// Full service name.
        service: String,
        /// The service's limit.
        max: usize,
    },
    /// The service already has as many subscribers as it admits.
    #[error("service `{service}` admits {max} subscriber(s) and already has them")]
    SubscriberLimit {
        /// Full service name.
        service: String,
        /// The service's limit.
        max: usize,
    },
    /// A port (publisher, subscriber, notifier, listener) could not be created.
    #[error("cannot create the {port} of `{service}`: {reason}")]
    Port {
        /// Full service name.
        service: String,
        /// Which kind of port.
        port: &'static str,
        /// iceoryx2's error.
        reason: String,
    },
    /// Loaning, sending or notifying failed.
    #[error("cannot send on `{service}`: {reason}")]
    Send {
        /// Full service name.
        service: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// Receiving failed.
    #[error("cannot receive on `{service}`: {reason}")]
    Receive {
        /// Full service name.
        service: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// Creating or running a WaitSet failed.
    #[error("cannot wait for events: {0}")]
    Wait(String),
    /// Listing or cleaning the nodes of a stack failed.
    #[error("cannot list the iceoryx2 nodes of stack `{stack}`: {reason}")]
    Nodes {
        /// Stack name.
        stack: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// A service's existence could not be queried.
    #[error("cannot query service `{service}`: {reason}")]
    Query {
        /// Full service name.
        service: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// A signal handler could not be installed.
    #[error("cannot install the handler of signal {signal}: {reason}")]
    Signal {
        /// Signal number.
        signal: i32,
        /// OS error.
        reason: String,
    },
}

type Result<T> = std::result::Result<T, TransportError>;

fn service_name(full: &str) -> Result<ServiceName> {
    ServiceName::new(full).map_err(|e| TransportError::Service {
        service: full.into(),
        reason: format!("invalid service name: {e:?}"),
    })
}

/// Set by SIGINT or SIGTERM (signal-hook), polled by the process loops.
///
/// Installing it replaces the default "terminate" disposition of both signals for the
/// whole process. [`ShutdownFlag::signal`] tells which one came last.
#[derive(Debug, Clone)]
pub struct ShutdownFlag {
    raised: Arc<AtomicBool>,
    last: Arc<AtomicI32>,
}

impl ShutdownFlag {
    /// Install the handlers of SIGINT and SIGTERM.
    pub fn install() -> Result<Self> {
        let flag = Self {
            raised: Arc::new(AtomicBool::new(false)),
            last: Arc::new(AtomicI32::new(0)),
        };
        for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            let err = |e: std::io::Error| TransportError::Signal {
                signal,
                reason: e.to_string(),
            };
            // Record which signal came first, then raise the flag (actions run in order).
            let last = Arc::clone(&flag.last);
            // SAFETY: the action is a single atomic store, which is async-signal-safe.
            unsafe {
                signal_hook::low_level::register(signal, move || {
                    last.store(signal, Ordering::SeqCst)
                })
            }
            .map_err(err)?;
            signal_hook::flag::register(signal, Arc::clone(&flag.raised)).map_err(err)?;
        }
        Ok(flag)
    }

    /// A signal arrived.
    pub fn is_raised(&self) -> bool {
        self.raised.load(Ordering::SeqCst)
    }

    /// The last signal that arrived (0 if none).
    pub fn signal(&self) -> i32 {
        self.last.load(Ordering::SeqCst)
    }
}

/// Sample types that carry a publisher sequence number (0, 1, 2, ... per publisher).
pub trait Sequenced: Copy + Debug + ZeroCopySend + 'static {
    /// Stamp the sequence number.
    fn set_seq(&mut self, seq: u64);
    /// The sequence number.
    fn seq(&self) -> u64;
}

macro_rules! sequenced {
    ($($t:ty),*) => {$(
        impl Sequenced for $t {
            fn set_seq(&mut self, seq: u64) { self.seq = seq; }
            fn seq(&self) -> u64 { self.seq }
        }
    )*};
}
sequenced!(SensorSample, ActuatorCommand, Setpoint, Stats);

/// The iceoryx2 node of one process of one stack.
///
/// Dropping it (after its ports) releases every resource of the process.
pub struct Transport {
    names: StackNames,
    role: String,
    node: Node<ipc::Service>,
}

impl Debug for Transport {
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
        set_log_level_from_env_or(LogLevel::Warn);
        let node_err = |reason: String| TransportError::Node {
            stack: names.stack().into(),
            role: role.into(),
            reason,
        };
        let node_name = NodeName::new(role).map_err(|e| node_err(format!("{e:?}")))?;
        let node = NodeBuilder::new()
            .name(&node_name)
            .config(&names.iceoryx_config())
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| node_err(format!("{e:?}")))?;
        Ok(Self {
            names: names.clone(),
            role: role.into(),
            node,
        })
    }

    /// The stack's names.
    pub fn names(&self) -> &StackNames {
        &self.names
    }

    fn pubsub<T: Sequenced>(
        &self,
        id: &ServiceId,
    ) -> Result<(
        String,
        iceoryx2::service::port_factory::publish_subscribe::PortFactory<ipc::Service, T, ()>,
        Qos,
    )> {
        let full = self.names.service(id);
        let qos = id.qos().expect("a publish-subscribe service has a QoS");
        let svc = self
            .node
            .service_builder(&service_name(&full)?)
            .publish_subscribe::<T>()
            .max_publishers(qos.max_publishers)
            .max_subscribers(qos.max_subscribers)
            .history_size(qos.history_size)
            .subscriber_max_buffer_size(qos.subscriber_buffer)
            .open_or_create()
            .map_err(|e| TransportError::Service {
                service: full.clone(),
                reason: format!("{e:?}"),
            })?;
        Ok((full, svc, qos))
    }

    fn event(&self, id: &ServiceId) -> Result<(String, EventFactory<ipc::Service>)> {
        let full = self.names.service(id);
        let ev = self
            .node
            .service_builder(&service_name(&full)?)
            .event()
            .open_or_create()
            .map_err(|e| TransportError::Service {
                service: full.clone(),
                reason: format!("{e:?}"),
            })?;
        Ok((full, ev))
    }

    fn sender<T: Sequenced>(&self, id: ServiceId, event: Option<ServiceId>) -> Result<Sender<T>> {
        let (service, svc, qos) = self.pubsub::<T>(&id)?;
        let publisher = svc.publisher_builder().create().map_err(|e| match e {
            PublisherCreateError::ExceedsMaxSupportedPublishers => TransportError::PublisherLimit {
                service: service.clone(),
                max: qos.max_publishers,
            },
            e => TransportError::Port {
                service: service.clone(),
                port: "publisher",
                reason: format!("{e:?}"),
            },
        })?;
        let notifier = match event {
            Some(ev_id) => {
                let (ev_name, ev) = self.event(&ev_id)?;
                Some(
                    ev.notifier_builder()
                        .create()
                        .map_err(|e| TransportError::Port {
                            service: ev_name,
                            port: "notifier",
                            reason: format!("{e:?}"),
                        })?,
                )
            }
            None => None,
        };
        Ok(Sender {
            service,
            publisher,
            notifier,
            next_seq: 0,
        })
    }

    fn receiver<T: Sequenced>(
        &self,
        id: ServiceId,
        event: Option<ServiceId>,
    ) -> Result<Receiver<T>> {
        let (service, svc, qos) = self.pubsub::<T>(&id)?;
        let subscriber = svc.subscriber_builder().create().map_err(|e| match e {
            SubscriberCreateError::ExceedsMaxSupportedSubscribers => {
                TransportError::SubscriberLimit {
                    service: service.clone(),
                    max: qos.max_subscribers,
                }
            }
            e => TransportError::Port {
                service: service.clone(),
                port: "subscriber",
                reason: format!("{e:?}"),
            },
        })?;
        let listener = match event {
            Some(ev_id) => {
                let (ev_name, ev) = self.event(&ev_id)?;
                Some(EventListener {
                    listener: ev
                        .listener_builder()
                        .create()
                        .map_err(|e| TransportError::Port {
                            service: ev_name.clone(),
                            port: "listener",
                            reason: format!("{e:?}"),
                        })?,
                    service: ev_name,
                })
            }
            None => None,
        };
        Ok(Receiver {
            service,
            subscriber,
            listener,
        })
    }

    /// Sensor samples out (plant): publisher of `sensor`, notifier of `sensor_event`.
    pub fn sensor_sender(&self) -> Result<Sender<SensorSample>> {
        self.sender(ServiceId::Sensor, Some(ServiceId::SensorEvent))
    }
    /// Sensor samples in (controller, monitor), with a listener on `sensor_event`.
    pub fn sensor_receiver(&self) -> Result<Receiver<SensorSample>> {
        self.receiver(ServiceId::Sensor, Some(ServiceId::SensorEvent))
    }
    /// Commands out (controller): the only publisher of `command`, notifier of `command_event`.
    pub fn command_sender(&self) -> Result<Sender<ActuatorCommand>> {
        self.sender(ServiceId::Command, Some(ServiceId::CommandEvent))
    }
    /// Commands in (plant, monitor), with a listener on `command_event`.
    pub fn command_receiver(&self) -> Result<Receiver<ActuatorCommand>> {
        self.receiver(ServiceId::Command, Some(ServiceId::CommandEvent))
    }
    /// Setpoints out (`hil setpoint`), no event: the controller polls each iteration.
    pub fn setpoint_sender(&self) -> Result<Sender<Setpoint>> {
        self.sender(ServiceId::Setpoint, None)
    }
    /// Setpoints in (controller; the monitor may record them).
    pub fn setpoint_receiver(&self) -> Result<Receiver<Setpoint>> {
        self.receiver(ServiceId::Setpoint, None)
    }
    /// Stats out (plant, controller), no event: the monitor drains them when it wakes.
    pub fn stats_sender(&self) -> Result<Sender<Stats>> {
        self.sender(ServiceId::Stats, None)
    }
    /// Stats in (monitor).
    pub fn stats_receiver(&self) -> Result<Receiver<Stats>> {
        self.receiver(ServiceId::Stats, None)
    }

    /// Create this process's readiness mark `ready/<role>` (an event service). Call it once
    /// every port is set up; the service exists as long as the returned mark is held.
    pub fn announce_ready(&self) -> Result<ReadyMark> {
        let (_, factory) = self.event(&ServiceId::Ready(self.role.clone()))?;
        Ok(ReadyMark { _factory: factory })
    }

    /// A waiter for this process's listeners.
    pub fn waiter(&self) -> Result<Waiter> {
        Waiter::new()
    }
}

/// Keeps the readiness service `ready/<role>` alive (see [`Transport::announce_ready`]).
pub struct ReadyMark {
    _factory: EventFactory<ipc::Service>,
}

impl Debug for ReadyMark {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ReadyMark")
    }
}

/// Publisher (+ notifier) of one service; stamps sequence numbers 0, 1, 2, ...
pub struct Sender<T: Sequenced> {
    service: String,
    publisher: Publisher<ipc::Service, T, ()>,
    notifier: Option<Notifier<ipc::Service>>,
    next_seq: u64,
}

impl<T: Sequenced> Debug for Sender<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sender")
            .field("service", &self.service)
            .field("next_seq", &self.next_seq)
            .finish()
    }
}

impl<T: Sequenced> Sender<T> {
    /// Full service name.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// Sequence number the next sample gets.
    pub fn next_seq(&self) -> u64 {
        self.next_seq
    }

    /// Stamp the next sequence number into `value`, publish it zero-copy, then notify the
    /// listeners. Returns the sequence number used.
    pub fn send(&mut self, mut value: T) -> Result<u64> {
        let seq = self.next_seq;
        value.set_seq(seq);
        let err = |reason: String| TransportError::Send {
            service: self.service.clone(),
            reason,
        };
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| err(format!("{e:?}")))?;
        sample
            .write_payload(value)
            .send()
            .map_err(|e| err(format!("{e:?}")))?;
        self.next_seq += 1;
        if let Some(n) = &self.notifier {
            // A missed event deadline is reported but the notification is delivered; this
            // stack sets no deadline, so any error here is real.
            n.notify().map_err(|e| err(format!("notify: {e:?}")))?;
        }
        Ok(seq)
    }

    /// Notify the listeners without a sample. A new publisher sends this once before its
    /// first sample so that sleeping subscribers wake up and attach to it (lazy attach:
    /// the first attach maps the publisher's data segment, which takes milliseconds).
    pub fn notify(&self) -> Result<()> {
        if let Some(n) = &self.notifier {
            n.notify().map_err(|e| TransportError::Send {
                service: self.service.clone(),
                reason: format!("notify: {e:?}"),
            })?;
        }
        Ok(())
    }

    /// Connect to subscribers that appeared since the last send (delivers the history to a
    /// late subscriber without waiting for the next sample).
    pub fn update_connections(&self) -> Result<()> {
        self.publisher
            .update_connections()
            .map_err(|e| TransportError::Send {
                service: self.service.clone(),
                reason: format!("update_connections: {e:?}"),
            })
    }
}

/// Listener of one event service, to be passed to [`Waiter::wait`].
pub struct EventListener {
    service: String,
    listener: Listener<ipc::Service>,
}

impl Debug for EventListener {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EventListener")
            .field("service", &self.service)
            .finish()
    }
}

impl EventListener {
    /// Sleep on this listener alone until it is notified or `timeout` passes, consuming the
    /// notifications; returns how many there were (0: timeout or a signal). No WaitSet: one
    /// listener needs none, and iceoryx2's semaphore-based event (no file descriptor) can
    /// only be waited on this way.
    pub fn timed_wait(&self, timeout: Duration) -> Result<u64> {
        self.listener
            .timed_wait(|_| {}, timeout)
            .map_err(|e| TransportError::Receive {
                service: self.service.clone(),
                reason: format!("{e:?}"),
            })
    }

    /// Consume pending notifications; returns how many there were.
    pub fn drain(&self) -> Result<u64> {
        self.listener
            .try_wait(|_| {})
            .map_err(|e| TransportError::Receive {
                service: self.service.clone(),
                reason: format!("{e:?}"),
            })
    }
}

/// Subscriber (+ listener) of one service.
pub struct Receiver<T: Sequenced> {
    service: String,
    subscriber: Subscriber<ipc::Service, T, ()>,
    listener: Option<EventListener>,
}

impl<T: Sequenced> Debug for Receiver<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Receiver")
            .field("service", &self.service)
            .finish()
    }
}

impl<T: Sequenced> Receiver<T> {
    /// Full service name.
    pub fn service(&self) -> &str {
        &self.service
    }

    /// The listener of the paired event service (`None` for setpoint and stats).
    pub fn listener(&self) -> Option<&EventListener> {
        self.listener.as_ref()
    }

    /// The next queued sample, copied out (the shared-memory slot is released at once).
    pub fn try_recv(&self) -> Result<Option<T>> {
        match self.subscriber.receive() {
            Ok(Some(s)) => Ok(Some(*s)),
            Ok(None) => Ok(None),
            Err(e) => Err(TransportError::Receive {
                service: self.service.clone(),
                reason: format!("{e:?}"),
            }),
        }
    }

    /// Attach to publishers that appeared since the last call (the lazy-attach gotcha: a
    /// publisher's samples reach this subscriber only after it attached), then append
    /// every queued sample to `out` in FIFO order. Returns how many were appended.
    pub fn drain_into(&self, out: &mut Vec<T>) -> Result<usize> {
        self.subscriber
            .update_connections()
            .map_err(|e| TransportError::Receive {
                service: self.service.clone(),
                reason: format!("update_connections: {e:?}"),
            })?;
        let before = out.len();
        while let Some(v) = self.try_recv()? {
            out.push(v);
        }
        Ok(out.len() - before)
    }
}

/// Why [`Waiter::wait`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// These listeners fired: bit i set for `listeners[i]` (their notifications are consumed).
    Events(u64),
    /// The timeout passed without a notification.
    Timeout,
    /// A signal interrupted the wait (check the [`ShutdownFlag`]).
    Interrupted,
}

/// Sleeps on event listeners: an iceoryx2 WaitSet created with signal handling disabled.
///
/// [`Waiter::arm`] attaches listeners once for a whole loop (cheapest per wait);
/// [`Waiter::wait`] attaches, waits once and detaches.
pub struct Waiter {
    ws: WaitSet<ipc::Service>,
}

impl Debug for Waiter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Waiter")
    }
}

impl Waiter {
    /// A WaitSet that installs no signal handler.
    pub fn new() -> Result<Self> {
        let ws = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| TransportError::Wait(format!("{e:?}")))?;
        Ok(Self { ws })
    }

    /// Attach `listeners` (at most 64) for repeated waits; they stay attached until the
    /// returned [`Armed`] is dropped.
    pub fn arm<'w, 'l>(&'w self, listeners: &[&'l EventListener]) -> Result<Armed<'w, 'l>> {
        assert!(listeners.len() <= 64, "at most 64 listeners per waiter");
        let mut guards = Vec::with_capacity(listeners.len());
        for l in listeners {
            guards.push(
                self.ws
                    .attach_notification(&l.listener)
                    .map_err(|e| TransportError::Wait(format!("attach `{}`: {e:?}", l.service)))?,
            );
        }
        Ok(Armed {
            ws: &self.ws,
            guards,
            listeners: listeners.to_vec(),
        })
    }

    /// Attach `listeners`, sleep once (see [`Armed::wait`]), detach.
    pub fn wait(&self, listeners: &[&EventListener], timeout: Duration) -> Result<Wake> {
        self.arm(listeners)?.wait(timeout)
    }
}

/// Listeners attached to a [`Waiter`].
pub struct Armed<'w, 'l> {
    ws: &'w WaitSet<ipc::Service>,
    guards: Vec<WaitSetGuard<'w, 'l, ipc::Service>>,
    listeners: Vec<&'l EventListener>,
}

impl Debug for Armed<'_, '_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries(self.listeners.iter().map(|l| &l.service))
            .finish()
    }
}

impl Armed<'_, '_> {
    /// Sleep until one of the listeners is notified or `timeout` passes, then consume the
    /// notifications of those that fired (so that the next wait sleeps again).
    ///
    /// The WaitSet's timeout has a resolution of about 1 ms (epoll): pass a deadline that
    /// must be met to a loop that checks the clock, not to a single wait.
    pub fn wait(&self, timeout: Duration) -> Result<Wake> {
        let mut fired = 0u64;
        let mut drain_err = None;
        let result = self
            .ws
            .wait_and_process_once_with_timeout(
                |id| {
                    for (i, g) in self.guards.iter().enumerate() {
                        if id.has_event_from(g) {
                            fired |= 1 << i;
                            if let Err(e) = self.listeners[i].drain() {
                                drain_err = Some(e);
                            }
                        }
                    }
                    CallbackProgression::Continue
                },
                timeout,
            )
            .map_err(|e| TransportError::Wait(format!("{e:?}")))?;
        if let Some(e) = drain_err {
            return Err(e);
        }
        Ok(match result {
            WaitSetRunResult::Interrupt | WaitSetRunResult::TerminationRequest => Wake::Interrupted,
            _ if fired != 0 => Wake::Events(fired),
            _ => Wake::Timeout,
        })
    }
}

fn pattern(p: Pattern) -> MessagingPattern {
    match p {
        Pattern::PublishSubscribe => MessagingPattern::PublishSubscribe,
        Pattern::Event => MessagingPattern::Event,
    }
}

/// Which of `services` do not exist (yet) on the stack; empty means all are there.
/// The launcher polls this for readiness.
pub fn missing_services(names: &StackNames, services: &[ServiceId]) -> Result<Vec<String>> {
    let cfg = names.iceoryx_config();
    let mut missing = Vec::new();
    for id in services {
        let full = names.service(id);
        let exists = <ipc::Service as iceoryx2::service::Service>::does_exist(
            &service_name(&full)?,
            &cfg,
            pattern(id.pattern()),
        )
        .map_err(|e| TransportError::Query {
            service: full.clone(),
            reason: format!("{e:?}"),
        })?;
        if !exists {
            missing.push(full);
        }
    }
    Ok(missing)
}

/// A node of a stack that is alive.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo {
    /// Node name (the process role).
    pub name: String,
    /// Owning process.
    pub pid: i32,
}

/// What [`remove_stale_nodes`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct StaleCleanup {
    /// Dead nodes whose resources were removed.
    pub removed: Vec<NodeInfo>,
    /// Dead nodes whose resources could not be removed, with the reason.
    pub failed: Vec<(NodeInfo, String)>,
}

fn node_info<V: NodeView>(v: &V) -> NodeInfo {
    match v.details() {
        Some(d) => NodeInfo {
            name: d.name().as_str().into(),
            pid: d.process_id().value(),
        },
        None => NodeInfo {
            name: "?".into(),
            pid: 0,
        },
    }
}

/// The nodes of the stack whose process is alive.
pub fn alive_nodes(names: &StackNames) -> Result<Vec<NodeInfo>> {
    let mut alive = Vec::new();
    Node::<ipc::Service>::list(&names.iceoryx_config(), |st| {
        if let NodeState::Alive(v) = &st {
            alive.push(node_info(v));
        }
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::Nodes {
        stack: names.stack().into(),
        reason: format!("{e:?}"),
    })?;
    Ok(alive)
}

/// Remove the resources (services, ports, shared memory) left by dead nodes of the stack,
/// e.g. after a SIGKILL. Nodes of other stacks are never touched (their own domain).
pub fn remove_stale_nodes(names: &StackNames) -> Result<StaleCleanup> {
    let mut report = StaleCleanup::default();
    Node::<ipc::Service>::list(&names.iceoryx_config(), |st| {
        if let NodeState::Dead(v) = st {
            let info = node_info(&v);
            match v.try_remove_stale_resources() {
                Ok(()) => report.removed.push(info),
                Err(e) => report.failed.push((info, format!("{e:?}"))),
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::Nodes {
        stack: names.stack().into(),
        reason: format!("{e:?}"),
    })?;
    Ok(report)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::clock::now_ns;

    /// A stack name unique to this test process and test.
    fn stack(test: &str) -> StackNames {
        StackNames::new(&format!("t{}_{test}", std::process::id())).unwrap()
    }

    /// Remove what a test stack leaves on the host (the /dev/shm node counter and the root path).
    fn remove_domain(n: &StackNames) {
        if let Ok(dir) = std::fs::read_dir("/dev/shm") {
            for e in dir.flatten() {
                if e.file_name().to_string_lossy().starts_with(&n.iox_prefix()) {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        let _ = std::fs::remove_dir_all(n.iox_root_path());
    }

    fn sensor(k: u64, y: f64) -> SensorSample {
        SensorSample {
            k,
            y,
            t_pub_ns: now_ns(),
            ..Default::default()
        }
    }

    #[test]
    fn samples_round_trip_and_wake_the_waiter() {
        let n = stack("roundtrip");
        {
            let plant = Transport::open(&n, "plant").unwrap();
            let ctl = Transport::open(&n, "controller").unwrap();
            let rx = ctl.sensor_receiver().unwrap();
            let mut tx = plant.sensor_sender().unwrap();
            let waiter = ctl.waiter().unwrap();
            let l = rx.listener().unwrap();
            // Nothing sent: the wait times out.
            assert_eq!(
                waiter.wait(&[l], Duration::from_millis(5)).unwrap(),
                Wake::Timeout
            );
            for k in 0..3 {
                assert_eq!(tx.send(sensor(k, k as f64 * 0.5)).unwrap(), k);
            }
            assert_eq!(
                waiter.wait(&[l], Duration::from_secs(1)).unwrap(),
                Wake::Events(1)
            );
            let mut got = Vec::new();
            assert_eq!(rx.drain_into(&mut got).unwrap(), 3);
            let seqs: Vec<u64> = got.iter().map(|s| s.seq).collect();
            assert_eq!(seqs, vec![0, 1, 2]);
            assert_eq!(got[2].y, 1.0);
            // The notifications were consumed: the next wait sleeps again.
            assert_eq!(
                waiter.wait(&[l], Duration::from_millis(5)).unwrap(),
                Wake::Timeout
            );
        }
        remove_domain(&n);
    }

    #[test]
    fn a_second_controller_is_refused() {
        let n = stack("onepub");
        {
            let a = Transport::open(&n, "controller").unwrap();
            let b = Transport::open(&n, "controller2").unwrap();
            let _first = a.command_sender().unwrap();
            let e = b.command_sender().unwrap_err();
            assert!(
                matches!(e, TransportError::PublisherLimit { max: 1, .. }),
                "{e}"
            );
            let msg = e.to_string();
            assert!(
                msg.contains(&n.command()) && msg.contains("admits 1"),
                "{msg}"
            );
            // Setpoints admit several publishers.
            let _s1 = a.setpoint_sender().unwrap();
            let _s2 = b.setpoint_sender().unwrap();
        }
        remove_domain(&n);
    }

    #[test]
    fn stacks_do_not_see_each_other() {
        let n1 = stack("iso1");
        let n2 = stack("iso2");
        {
            let a = Transport::open(&n1, "plant").unwrap();
            let b = Transport::open(&n2, "controller").unwrap();
            let _tx = a.sensor_sender().unwrap();
            assert!(
                missing_services(&n1, &[ServiceId::Sensor])
                    .unwrap()
                    .is_empty()
            );
            assert_eq!(
                missing_services(&n2, &[ServiceId::Sensor]).unwrap(),
                vec![n2.sensor()]
            );
            let names: Vec<String> = alive_nodes(&n2)
                .unwrap()
                .into_iter()
                .map(|i| i.name)
                .collect();
            assert_eq!(names, vec!["controller".to_string()]);
            drop(b);
        }
        remove_domain(&n1);
        remove_domain(&n2);
    }

    #[test]
    fn readiness_marks_live_as_long_as_held() {
        let n = stack("ready");
        let ready = [ServiceId::Ready("plant".into())];
        {
            let t = Transport::open(&n, "plant").unwrap();
            assert_eq!(
                missing_services(&n, &ready).unwrap(),
                vec![format!("hil/{}/ready/plant", n.stack())]
            );
            let mark = t.announce_ready().unwrap();
            assert!(missing_services(&n, &ready).unwrap().is_empty());
            drop(mark);
            assert_eq!(missing_services(&n, &ready).unwrap().len(), 1);
        }
        remove_domain(&n);
    }

    /// Child half of [`stale_resources_of_a_killed_process_are_removed`]: holds the command
    /// publisher of the stack named in `HIL_TEST_STACK` until it is killed.
    #[test]
    #[ignore = "helper process, started by stale_resources_of_a_killed_process_are_removed"]
    fn child_holds_the_command_publisher() {
        let n = StackNames::new(&std::env::var("HIL_TEST_STACK").unwrap()).unwrap();
        let t = Transport::open(&n, "controller").unwrap();
        let _tx = t.command_sender().unwrap();
        let _mark = t.announce_ready().unwrap();
        std::thread::sleep(Duration::from_secs(60));
    }

    #[test]
    fn stale_resources_of_a_killed_process_are_removed() {
        let n = stack("stale");
        let mut child = std::process::Command::new(std::env::current_exe().unwrap())
            .args([
                "--include-ignored",
                "--exact",
                "transport::tests::child_holds_the_command_publisher",
            ])
            .env("HIL_TEST_STACK", n.stack())
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null())
            .spawn()
            .unwrap();
        let ready = [ServiceId::Ready("controller".into())];
        let t0 = now_ns();
        while !missing_services(&n, &ready).unwrap().is_empty() {
            assert!(now_ns() - t0 < 10_000_000_000, "child never became ready");
            std::thread::sleep(Duration::from_millis(5));
        }
        assert_eq!(alive_nodes(&n).unwrap().len(), 1);
        child.kill().unwrap(); // SIGKILL: no destructor runs
        child.wait().unwrap();
        assert!(alive_nodes(&n).unwrap().is_empty());
        let report = remove_stale_nodes(&n).unwrap();
        assert_eq!(report.failed, vec![]);
        assert_eq!(
            report.removed,
            vec![NodeInfo {
                name: "controller".into(),
                pid: child.id() as i32
            }]
        );
        assert!(remove_stale_nodes(&n).unwrap().removed.is_empty());
        {
            // The command service admits a new controller again.
            let t = Transport::open(&n, "controller").unwrap();
            let _tx = t.command_sender().unwrap();
        }
        remove_domain(&n);
    }
}
