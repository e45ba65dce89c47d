//! The benchmark's own iceoryx2 code, beside the stack's [`hil_common::transport`] (the only
//! iceoryx2 module the processes link): an opt-in service variant whose event concept is a
//! semaphore in shared memory, and the bare ping-pong port that benchmarks the raw iceoryx2
//! API against the stack's transport.
//!
//! # The semaphore variant
//!
//! [`SemaphoreIpc`] is iceoryx2's `ipc::Service` with one concept swapped, as iceoryx2's
//! `service_variant_customization` example does: `Event` is iceoryx2-cal's
//! `SemaphoreShmCountingBitSet` (a process-shared unnamed POSIX semaphore, i.e. a futex, in
//! the event's shared-memory segment) instead of `UnixDatagramShmCountingBitSet` (a Unix
//! datagram socket per listener). Everything else (payload segments, connections,
//! monitoring, the epoll reactor) is the default. What 0.10 allows with it:
//!
//! - **No WaitSet.** The semaphore trigger implements neither `FileDescriptorBased` nor
//!   `SynchronousMultiplexing`, so `Listener<SemaphoreIpc>` cannot be attached to a WaitSet
//!   (`attach_notification` is a compile error). One listener can only be waited on alone.
//! - **Only `blocking_wait` sleeps.** On CLOCK_MONOTONIC (the default clock of the
//!   semaphore) `timed_wait` is iceoryx2's adaptive wait, a loop of `try_wait` with growing
//!   sleeps, not `sem_timedwait`: it polls. [`RawPort::blocking_wait`] is the real sleep.
//!
//! So the variant cannot replace the stack's [`hil_common::transport::Waiter`] (a WaitSet over
//! several listeners with a timeout); it is offered here as raw ports for the benchmark.
//!
//! # The bare port
//!
//! [`RawPort`] is one side of a ping-pong: a publisher + notifier of `Out`, a subscriber +
//! listener of `In`, on the services `hil/<stack>/bare/{ping,pong}[_event]` of the stack's
//! own iceoryx2 domain ([`StackNames::iceoryx_config`]), with iceoryx2's default QoS. It
//! uses the iceoryx2 API directly, without the stack's sequence numbers,
//! `update_connections` per receive or timeout handling: the floor the stack's own code is
//! measured against.

use std::error::Error;
use std::fmt::Debug;
use std::time::Duration;

use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::Service;
use iceoryx2_bb_elementary_traits::testing::abandonable::Abandonable;
use iceoryx2_cal::shm_allocator::bump_allocator::BumpAllocator;
use iceoryx2_cal::shm_allocator::pool_allocator::PoolAllocator;

use hil_common::services::StackNames;
use hil_common::transport::{SourceError, TransportError};

type Result<T> = std::result::Result<T, TransportError>;

/// `ipc::Service` with a semaphore in shared memory as its event concept (see the module
/// docs for what that allows).
#[derive(Debug, Clone)]
pub struct SemaphoreIpc {}

impl Service for SemaphoreIpc {
    type StaticStorage = iceoryx2_cal::static_storage::recommended::Ipc;
    type ConfigSerializer = iceoryx2_cal::serialize::recommended::Recommended;
    type PersistentDynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        iceoryx2_cal::dynamic_storage::recommended::PersistentIpc<T>;
    type Bag = iceoryx2_cal::bag::recommended::Recommended;
    type DynamicStorage<T: Debug + Send + Sync + ZeroCopySend + 'static> =
        iceoryx2_cal::dynamic_storage::recommended::Ipc<T>;
    type ServiceNameHasher = iceoryx2_cal::hash::recommended::Recommended;
    type SharedMemory = iceoryx2_cal::shared_memory::recommended::Ipc<PoolAllocator>;
    type ResizableSharedMemory =
        iceoryx2_cal::resizable_shared_memory::recommended::Ipc<PoolAllocator>;
    type Connection = iceoryx2_cal::zero_copy_connection::recommended::Ipc;
    /// The one difference to `ipc::Service` (`UnixDatagramShmCountingBitSet` there).
    type Event = iceoryx2_cal::event::SemaphoreShmCountingBitSet;
    type Monitoring = iceoryx2_cal::monitoring::recommended::Ipc;
    type Reactor = iceoryx2_cal::reactor::recommended::Ipc;
    type ArcThreadSafetyPolicy<T: Send + Debug + Abandonable> =
        iceoryx2_cal::arc_sync_policy::single_threaded::SingleThreaded<T>;
    type BlackboardMgmt<KeyType: Send + Sync + Debug + ZeroCopySend + 'static> =
        iceoryx2_cal::dynamic_storage::recommended::Ipc<KeyType>;
    type BlackboardPayload = iceoryx2_cal::shared_memory::recommended::Ipc<BumpAllocator>;
    type UniqueId = iceoryx2::unique_id_generator::unique_system_id::UniqueSystemId;
}

impl iceoryx2::service::internal::ServiceInternal<SemaphoreIpc> for SemaphoreIpc {}

/// Which end of the ping-pong a [`RawPort`] is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Side {
    /// Publishes on `bare/ping`, listens on `bare/pong`.
    Ping,
    /// Publishes on `bare/pong`, listens on `bare/ping`.
    Pong,
}

/// One end of a bare iceoryx2 ping-pong over service variant `S`.
///
/// Fields drop in declaration order: the ports before the node.
pub struct RawPort<
    S: Service,
    Out: ZeroCopySend + Copy + Debug + 'static,
    In: ZeroCopySend + Copy + Debug + 'static,
> {
    publisher: Publisher<S, Out, ()>,
    notifier: Notifier<S>,
    subscriber: Subscriber<S, In, ()>,
    listener: Listener<S>,
    _node: Node<S>,
}

/// The bare port over the default `ipc::Service` (event = Unix datagram socket).
pub type DefaultPort<Out, In> = RawPort<ipc::Service, Out, In>;
/// The bare port over [`SemaphoreIpc`] (event = semaphore in shared memory).
pub type SemaphorePort<Out, In> = RawPort<SemaphoreIpc, Out, In>;

impl<
    S: Service,
    Out: ZeroCopySend + Copy + Debug + 'static,
    In: ZeroCopySend + Copy + Debug + 'static,
> Debug for RawPort<S, Out, In>
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("RawPort")
    }
}

fn err(service: &str, what: &str, e: impl Error + Send + Sync + 'static) -> TransportError {
    TransportError::Service {
        service: service.into(),
        step: Some(what.into()),
        source: e.into(),
    }
}

impl<
    S: Service,
    Out: ZeroCopySend + Copy + Debug + 'static,
    In: ZeroCopySend + Copy + Debug + 'static,
> RawPort<S, Out, In>
{
    /// Create (or open) both services of the ping-pong on the stack's domain and this side's
    /// four ports. Node and ports install no signal handler.
    pub fn open(names: &StackNames, side: Side) -> Result<Self> {
        set_log_level_from_env_or(LogLevel::Warn);
        let base = format!("hil/{}/bare", names.stack());
        let (out_name, in_name) = match side {
            Side::Ping => (format!("{base}/ping"), format!("{base}/pong")),
            Side::Pong => (format!("{base}/pong"), format!("{base}/ping")),
        };
        let role = match side {
            Side::Ping => "bare_ping",
            Side::Pong => "bare_pong",
        };
        let node = NodeBuilder::new()
            .name(&NodeName::new(role).map_err(|e| err(role, "node name", e))?)
            .config(&names.iceoryx_config())
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<S>()
            .map_err(|e| TransportError::Node {
                stack: names.stack().into(),
                role: role.into(),
                source: e.into(),
            })?;
        let svc = |name: &str| ServiceName::new(name).map_err(|e| err(name, "service name", e));
        let out_svc = node
            .service_builder(&svc(&out_name)?)
            .publish_subscribe::<Out>()
            .open_or_create()
            .map_err(|e| err(&out_name, "open_or_create", e))?;
        let in_svc = node
            .service_builder(&svc(&in_name)?)
            .publish_subscribe::<In>()
            .open_or_create()
            .map_err(|e| err(&in_name, "open_or_create", e))?;
        let out_ev_name = format!("{out_name}_event");
        let in_ev_name = format!("{in_name}_event");
        let out_ev = node
            .service_builder(&svc(&out_ev_name)?)
            .event()
            .open_or_create()
            .map_err(|e| err(&out_ev_name, "open_or_create", e))?;
        let in_ev = node
            .service_builder(&svc(&in_ev_name)?)
            .event()
            .open_or_create()
            .map_err(|e| err(&in_ev_name, "open_or_create", e))?;
        Ok(Self {
            publisher: out_svc
                .publisher_builder()
                .create()
                .map_err(|e| err(&out_name, "publisher", e))?,
            notifier: out_ev
                .notifier_builder()
                .create()
                .map_err(|e| err(&out_ev_name, "notifier", e))?,
            subscriber: in_svc
                .subscriber_builder()
                .create()
                .map_err(|e| err(&in_name, "subscriber", e))?,
            listener: in_ev
                .listener_builder()
                .create()
                .map_err(|e| err(&in_ev_name, "listener", e))?,
            _node: node,
        })
    }

    /// Publish `value` zero-copy, then notify the other side.
    pub fn send(&self, value: Out) -> Result<()> {
        let send_err = |source: SourceError| TransportError::Send {
            service: "bare".into(),
            step: None,
            source,
        };
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| send_err(e.into()))?;
        sample
            .write_payload(value)
            .send()
            .map_err(|e| send_err(e.into()))?;
        self.notifier.notify().map_err(|e| send_err(e.into()))?;
        Ok(())
    }

    /// The next queued sample, copied out.
    pub fn try_recv(&self) -> Result<Option<In>> {
        match self.subscriber.receive() {
            Ok(Some(s)) => Ok(Some(*s)),
            Ok(None) => Ok(None),
            Err(e) => Err(TransportError::Receive {
                service: "bare".into(),
                step: None,
                source: e.into(),
            }),
        }
    }

    /// Consume pending notifications without sleeping; returns how many there were.
    pub fn drain_events(&self) -> Result<u64> {
        self.listener.try_wait(|_| {}).map_err(wait_err)
    }

    /// Sleep on the listener alone until a notification arrives (consumed) or `timeout`
    /// passes; returns the notifications consumed. A true sleep for the default variant
    /// (`recv` with a timeout); an adaptive polling loop for [`SemaphoreIpc`] (module docs).
    pub fn timed_wait(&self, timeout: Duration) -> Result<u64> {
        self.listener.timed_wait(|_| {}, timeout).map_err(wait_err)
    }

    /// Sleep on the listener alone until a notification arrives (no timeout: the caller
    /// bounds the run otherwise, e.g. a watchdog thread).
    pub fn blocking_wait(&self) -> Result<u64> {
        self.listener.blocking_wait(|_| {}).map_err(wait_err)
    }
}

fn wait_err(e: impl Error + Send + Sync + 'static) -> TransportError {
    TransportError::Wait {
        step: None,
        source: e.into(),
    }
}

/// A WaitSet for a [`DefaultPort`] (signal handling disabled), as in the iceoryx2 notes'
/// pong loop.
pub struct BareWaitSet {
    ws: WaitSet<ipc::Service>,
}

impl Debug for BareWaitSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("BareWaitSet")
    }
}

impl BareWaitSet {
    /// A WaitSet that installs no signal handler.
    pub fn new() -> Result<Self> {
        let ws = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(wait_err)?;
        Ok(Self { ws })
    }

    /// Attach the port's listener for repeated waits.
    pub fn arm<'w, 'l, Out, In>(
        &'w self,
        port: &'l DefaultPort<Out, In>,
    ) -> Result<BareArmed<'w, 'l, Out, In>>
    where
        Out: ZeroCopySend + Copy + Debug + 'static,
        In: ZeroCopySend + Copy + Debug + 'static,
    {
        let guard = self
            .ws
            .attach_notification(&port.listener)
            .map_err(wait_err)?;
        Ok(BareArmed {
            ws: &self.ws,
            guard,
            port,
        })
    }
}

/// A [`DefaultPort`]'s listener attached to a [`BareWaitSet`].
pub struct BareArmed<'w, 'l, Out, In>
where
    Out: ZeroCopySend + Copy + Debug + 'static,
    In: ZeroCopySend + Copy + Debug + 'static,
{
    ws: &'w WaitSet<ipc::Service>,
    guard: WaitSetGuard<'w, 'l, ipc::Service>,
    port: &'l DefaultPort<Out, In>,
}

impl<Out, In> Debug for BareArmed<'_, '_, Out, In>
where
    Out: ZeroCopySend + Copy + Debug + 'static,
    In: ZeroCopySend + Copy + Debug + 'static,
{
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("BareArmed")
    }
}

impl<Out, In> BareArmed<'_, '_, Out, In>
where
    Out: ZeroCopySend + Copy + Debug + 'static,
    In: ZeroCopySend + Copy + Debug + 'static,
{
    /// Sleep until the listener fires (its notifications are consumed in the callback) or
    /// `timeout` passes; returns whether it fired.
    pub fn wait(&self, timeout: Duration) -> Result<bool> {
        let mut fired = false;
        self.ws
            .wait_and_process_once_with_timeout(
                |id| {
                    if id.has_event_from(&self.guard) {
                        fired = true;
                        let _ = self.port.listener.try_wait(|_| {});
                    }
                    CallbackProgression::Continue
                },
                timeout,
            )
            .map_err(wait_err)?;
        Ok(fired)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hil_common::samples::{ActuatorCommand, SensorSample};
    use hil_common::transport::remove_domain;

    fn round_trip<S: Service>(test: &str) {
        let n = StackNames::new(&format!("t{}_{test}", std::process::id())).unwrap();
        {
            let ping = RawPort::<S, SensorSample, ActuatorCommand>::open(&n, Side::Ping).unwrap();
            let pong = RawPort::<S, ActuatorCommand, SensorSample>::open(&n, Side::Pong).unwrap();
            ping.send(SensorSample {
                k: 7,
                ..Default::default()
            })
            .unwrap();
            assert_eq!(pong.blocking_wait().unwrap(), 1);
            let s = pong.try_recv().unwrap().unwrap();
            pong.send(ActuatorCommand {
                k: s.k,
                ..Default::default()
            })
            .unwrap();
            assert_eq!(ping.blocking_wait().unwrap(), 1);
            assert_eq!(ping.try_recv().unwrap().unwrap().k, 7);
            assert_eq!(ping.drain_events().unwrap(), 0);
        }
        remove_domain(&n);
    }

    #[test]
    fn bare_default_port_round_trips() {
        round_trip::<ipc::Service>("bare_default");
    }

    #[test]
    fn semaphore_variant_round_trips() {
        round_trip::<SemaphoreIpc>("bare_sem");
    }

    #[test]
    fn bare_waitset_wakes_on_a_sample() {
        let n = StackNames::new(&format!("t{}_bare_ws", std::process::id())).unwrap();
        {
            let ping = DefaultPort::<SensorSample, ActuatorCommand>::open(&n, Side::Ping).unwrap();
            let pong = DefaultPort::<ActuatorCommand, SensorSample>::open(&n, Side::Pong).unwrap();
            let ws = BareWaitSet::new().unwrap();
            let armed = ws.arm(&pong).unwrap();
            assert!(!armed.wait(Duration::from_millis(5)).unwrap());
            ping.send(SensorSample::default()).unwrap();
            assert!(armed.wait(Duration::from_secs(1)).unwrap());
            assert!(pong.try_recv().unwrap().is_some());
        }
        remove_domain(&n);
    }
}
