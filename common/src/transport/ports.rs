//! The ports of a process: typed senders (publisher + notifier) and receivers
//! (subscriber + listener) of one service each, and the event listener a [`super::Waiter`]
//! sleeps on.

use std::fmt::Debug;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use super::waiting::Polled;
use iceoryx2::port::listener::{Listener, ListenerWaitError};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::publisher::PublisherCreateError;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::subscriber::SubscriberCreateError;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;

use iceoryx2::service::Service as IceoryxService;

use super::{Result, SourceError, Transport, TransportError};
use crate::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use crate::services::{Depth, ServiceId};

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

impl<S: IceoryxService> Transport<S> {
    pub(super) fn sender<T: Sequenced>(
        &self,
        id: ServiceId,
        event: Option<ServiceId>,
    ) -> Result<Sender<T, S>> {
        let (service, svc, qos) = self.pubsub::<T>(&id, None)?;
        let publisher = svc.publisher_builder().create().map_err(|e| match e {
            PublisherCreateError::ExceedsMaxSupportedPublishers => TransportError::PublisherLimit {
                service: service.clone(),
                max: qos.max_publishers,
            },
            e => TransportError::Port {
                service: service.clone(),
                port: "publisher",
                source: e.into(),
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
                            source: e.into(),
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
}

impl Transport {
    pub(super) fn receiver<T: Sequenced>(
        &self,
        id: ServiceId,
        event: Option<ServiceId>,
        depth: Option<Depth>,
    ) -> Result<Receiver<T>> {
        let (service, svc, qos) = self.pubsub::<T>(&id, depth)?;
        let mut builder = svc.subscriber_builder();
        let buffer = match depth {
            Some(_) => {
                builder = builder.buffer_size(qos.subscriber_buffer);
                qos.subscriber_buffer
            }
            None => svc.static_config().subscriber_max_buffer_size(),
        };
        // Every subscriber asks for its history, so that a service the monitor created with a
        // long one (for its own restart) hands the others no more than their QoS says.
        let wanted = depth.map_or(id.qos().map_or(0, |q| q.history_size), |d| d.history);
        builder =
            builder.history_request(wanted.min(svc.static_config().history_size()).min(buffer));
        let subscriber = builder.create().map_err(|e| match e {
            SubscriberCreateError::ExceedsMaxSupportedSubscribers => {
                TransportError::SubscriberLimit {
                    service: service.clone(),
                    max: qos.max_subscribers,
                }
            }
            e => TransportError::Port {
                service: service.clone(),
                port: "subscriber",
                source: e.into(),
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
                            source: e.into(),
                        })?,
                    service: ev_name,
                    fired: AtomicBool::new(false),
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
}

/// Publisher (+ notifier) of one service; stamps sequence numbers 0, 1, 2, ...
///
/// `S` is the iceoryx2 variant of the [`Transport`] that opened it: `Sender<T, ThreadSafe>`
/// (from [`Transport::open_threadsafe`](super::Transport::open_threadsafe)) is `Send`.
pub struct Sender<T: Sequenced, S: IceoryxService = ipc::Service> {
    service: String,
    publisher: Publisher<S, T, ()>,
    notifier: Option<Notifier<S>>,
    next_seq: u64,
}

impl<T: Sequenced, S: IceoryxService> Debug for Sender<T, S> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Sender")
            .field("service", &self.service)
            .field("next_seq", &self.next_seq)
            .finish()
    }
}

impl<T: Sequenced, S: IceoryxService> Sender<T, S> {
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
        self.publish(value)?;
        Ok(seq)
    }

    /// Publish `value` with the sequence number it already carries (a replayed sample keeps
    /// its original one, gaps included), then notify. The next [`Self::send`] continues
    /// after it.
    pub fn forward(&mut self, value: T) -> Result<()> {
        self.next_seq = value.seq();
        self.publish(value)
    }

    fn publish(&mut self, value: T) -> Result<()> {
        let err = |step: Option<&str>, source: SourceError| TransportError::Send {
            service: self.service.clone(),
            step: step.map(String::from),
            source,
        };
        let sample = self
            .publisher
            .loan_uninit()
            .map_err(|e| err(None, e.into()))?;
        sample
            .write_payload(value)
            .send()
            .map_err(|e| err(None, e.into()))?;
        self.next_seq += 1;
        if let Some(n) = &self.notifier {
            // A missed event deadline is reported but the notification is delivered; this
            // stack sets no deadline, so any error here is real.
            n.notify().map_err(|e| err(Some("notify"), e.into()))?;
        }
        Ok(())
    }

    /// Notify the listeners without a sample. A new publisher sends this once before its
    /// first sample so that sleeping subscribers wake up and attach to it (lazy attach:
    /// the first attach maps the publisher's data segment, which takes milliseconds).
    pub fn notify(&self) -> Result<()> {
        if let Some(n) = &self.notifier {
            n.notify().map_err(|e| TransportError::Send {
                service: self.service.clone(),
                step: Some("notify".into()),
                source: e.into(),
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
                step: Some("update_connections".into()),
                source: e.into(),
            })
    }
}

/// Listener of one event service, to be passed to [`Waiter::wait`](super::Waiter::wait).
pub struct EventListener {
    /// Full name of the event service (a waiter names it in errors).
    pub(super) service: String,
    /// The iceoryx2 listener (a waiter attaches it).
    pub(super) listener: Listener<ipc::Service>,
    /// The last wait saw the socket readable and left its notification to be consumed at
    /// the start of the next wait (see [`EventListener::timed_wait`]).
    pub(super) fired: AtomicBool,
}

impl Debug for EventListener {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("EventListener")
            .field("service", &self.service)
            .finish()
    }
}

impl EventListener {
    /// Sleep on this listener alone until it is notified or `timeout` passes; returns how
    /// many notifications there were (0: timeout or a signal). Two system calls per
    /// notification (a `ppoll`, and the `recvfrom` of iceoryx2's `try_wait` that consumes
    /// it), one per timeout: iceoryx2's own `timed_wait` takes seven (see the module
    /// [`waiting`](super::waiting)).
    ///
    /// **The notification is consumed at the start of the next wait**, which then returns
    /// at once so that the caller looks at its queue again before it sleeps: a notifier
    /// marks a listener notified only after its `sendto`, and a listener woken on another
    /// core that consumes it at once finds the mark not yet set, which costs iceoryx2 a
    /// second `recvfrom` that fails with EAGAIN. By the next wait the mark is long set.
    ///
    /// A signal that interrupts the wait is not an error: it returns 0 like a timeout, and
    /// the caller's loop checks its [`ShutdownFlag`](super::ShutdownFlag). On Linux this
    /// includes a process stopped by SIGSTOP (a debugger, `kill -STOP`, a job-control stop)
    /// and continued by SIGCONT, which fails the wait with EINTR although no handler ran
    /// (signal(7), "Interruption of system calls ... by stop signals").
    pub fn timed_wait(&self, timeout: Duration) -> Result<u64> {
        if self.fired.load(Ordering::Relaxed) {
            return self.drain();
        }
        let mut fd = [libc::pollfd {
            fd: self.raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        }];
        match super::waiting::poll(&mut fd, timeout) {
            Ok(Polled::Timeout | Polled::Stop) => Ok(0),
            Ok(Polled::Ready) => {
                self.fired.store(true, Ordering::Relaxed);
                Ok(1)
            }
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(0),
            Err(e) => Err(TransportError::Receive {
                service: self.service.clone(),
                step: Some("ppoll".into()),
                source: e.into(),
            }),
        }
    }

    /// Consume pending notifications; returns how many there were (a signal interrupting
    /// it counts as none, as in [`EventListener::timed_wait`]).
    pub fn drain(&self) -> Result<u64> {
        self.fired.store(false, Ordering::Relaxed);
        self.interrupted_is_none(self.listener.try_wait(|_| {}))
    }

    fn interrupted_is_none(&self, r: std::result::Result<u64, ListenerWaitError>) -> Result<u64> {
        match r {
            Ok(n) => Ok(n),
            Err(ListenerWaitError::InterruptSignal) => Ok(0),
            Err(e) => Err(TransportError::Receive {
                service: self.service.clone(),
                step: None,
                source: e.into(),
            }),
        }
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
                step: None,
                source: e.into(),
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
                step: Some("update_connections".into()),
                source: e.into(),
            })?;
        let before = out.len();
        while let Some(v) = self.try_recv()? {
            out.push(v);
        }
        Ok(out.len() - before)
    }
}
