//! Zenoh → local shared memory: the samples of the other hosts' processes, for this one's.
//!
//! A Zenoh subscriber per key decodes each payload on arrival ([`decode`]: a payload that
//! is oversized, malformed or of the wrong kind is dropped and counted, never published)
//! and queues the envelope, stamped with its arrival time, in a bounded queue (full: the
//! sample is dropped and counted). One thread ([`publish_local`]) owns an iceoryx2 node,
//! sleeps on the queue (woken by the arrival: no polling) and publishes each sample on the
//! local service with its own sequence number and time stamps (`Sender::forward`), then
//! notifies (`sensor_event`, `command_event`), exactly as the remote publisher did; the
//! monitor's loss accounting and the controller's bumpless restart work as on one host.
//! A sample that was already published here (sent again by a restarted bridge, see
//! [`crate::repeats`]) is dropped and counted (`repeated`).
//! A local service that already has its publisher (a second bridge importing commands for
//! the same stack, a local plant next to an imported sensor) refuses the bridge at start,
//! with the error of a second local publisher.

use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use hil_common::clock::now_ns;
use hil_common::services::StackNames;
use hil_common::transport::{Transport, TransportError};
use zenoh::pubsub::Subscriber;
use zenoh::{Session, Wait};

use crate::bridge_to_bridge::{Body, Envelope, Kind, decode};
use crate::keys::Keys;
use crate::ledger::Ledger;
use crate::plan::Plan;
use crate::repeats::{Repeats, identity};

/// One sample that arrived.
#[derive(Debug)]
pub struct Incoming {
    /// The envelope, decoded and checked.
    pub env: Envelope,
    /// When it arrived here, CLOCK_MONOTONIC ns.
    pub t_arrival_ns: u64,
}

/// Declare the Zenoh subscribers of `plan.receive`; they queue on `tx`.
pub fn subscribe(
    session: &Session,
    stack: &str,
    plan: &Plan,
    tx: SyncSender<Incoming>,
    ledger: Arc<Mutex<Ledger>>,
) -> zenoh::Result<Vec<Subscriber<()>>> {
    let keys = Keys::new(stack);
    let mut subs = Vec::new();
    for &kind in &plan.receive {
        let (tx, ledger) = (tx.clone(), ledger.clone());
        let sub = session
            .declare_subscriber(keys.samples(kind, None))
            .callback(move |sample| {
                let t_arrival_ns = now_ns();
                let bytes = sample.payload().to_bytes();
                match decode(&bytes, kind) {
                    Ok(env) => match tx.try_send(Incoming { env, t_arrival_ns }) {
                        Ok(()) => {}
                        Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                            ledger
                                .lock()
                                .expect("ledger")
                                .received(kind)
                                .dropped_queue_full += 1;
                        }
                    },
                    Err(e) => ledger.lock().expect("ledger").refused(kind, &e),
                }
            })
            .wait()?;
        subs.push(sub);
    }
    Ok(subs)
}

/// The local publishers of what a bridge receives.
struct Local {
    sensor: Option<hil_common::transport::Sender<hil_common::samples::SensorSample>>,
    command: Option<hil_common::transport::Sender<hil_common::samples::ActuatorCommand>>,
    setpoint: Option<hil_common::transport::Sender<hil_common::samples::Setpoint>>,
    stats: Option<hil_common::transport::Sender<hil_common::samples::Stats>>,
}

/// Open the local publishers of `plan.receive`: fails at once when a service already has
/// all the publishers it admits (see the module docs).
fn open_local(t: &Transport, plan: &Plan) -> Result<Local, TransportError> {
    let local = Local {
        sensor: plan
            .receives(Kind::Sensor)
            .then(|| t.sensor_sender())
            .transpose()?,
        command: plan
            .receives(Kind::Command)
            .then(|| t.command_sender())
            .transpose()?,
        setpoint: plan
            .receives(Kind::Setpoint)
            .then(|| t.setpoint_sender())
            .transpose()?,
        stats: plan
            .receives(Kind::Stats)
            .then(|| t.stats_sender())
            .transpose()?,
    };
    // Wake sleeping subscribers so they attach before the first sample (lazy attach).
    if let Some(s) = &local.sensor {
        s.notify()?;
    }
    if let Some(c) = &local.command {
        c.notify()?;
    }
    Ok(local)
}

/// Publish what arrives on `rx` until every sender of it is gone. `opened` is told once
/// the local publishers exist (or why they could not be opened).
pub fn publish_local(
    names: &StackNames,
    plan: &Plan,
    rx: Receiver<Incoming>,
    ledger: Arc<Mutex<Ledger>>,
    opened: SyncSender<Result<(), TransportError>>,
) {
    let t = match Transport::open(names, "bridge-in") {
        Ok(t) => t,
        Err(e) => {
            let _ = opened.send(Err(e));
            return;
        }
    };
    let mut local = match open_local(&t, plan) {
        Ok(l) => {
            let _ = opened.send(Ok(()));
            l
        }
        Err(e) => {
            let _ = opened.send(Err(e));
            return;
        }
    };
    let mut repeats: std::collections::HashMap<Kind, Repeats> = Default::default();
    loop {
        let inc = match rx.recv_timeout(Duration::from_millis(200)) {
            Ok(i) => i,
            Err(RecvTimeoutError::Timeout) => {
                // Deliver the history to a subscriber that appeared meanwhile.
                if let Some(s) = &local.sensor {
                    let _ = s.update_connections();
                }
                continue;
            }
            Err(RecvTimeoutError::Disconnected) => return,
        };
        let kind = inc.env.body.kind();
        if !repeats
            .entry(kind)
            .or_default()
            .first_time(identity(&inc.env.body))
        {
            ledger.lock().expect("ledger").received(kind).repeated += 1;
            continue;
        }
        let sent = match inc.env.body {
            Body::Sensor(s) => local.sensor.as_mut().map(|p| p.forward(s)),
            Body::Command(c) => local.command.as_mut().map(|p| p.forward(c)),
            Body::Setpoint(s) => local.setpoint.as_mut().map(|p| p.forward(s)),
            Body::Stats(s) => local.stats.as_mut().map(|p| p.forward(s)),
        };
        let mut l = ledger.lock().expect("ledger");
        let offset = l.offset(&inc.env.origin);
        let r = l.received(kind);
        match sent {
            Some(Ok(())) => r.forwarded += 1,
            Some(Err(e)) => {
                r.publish_errors += 1;
                if r.publish_errors == 1 {
                    eprintln!("hil-bridge: cannot publish a received {kind:?} sample: {e}");
                }
            }
            None => r.publish_errors += 1,
        }
        r.origin_shm_hop.record(inc.env.shm_hop_ns);
        match offset {
            Some(o) => {
                let exported_here = o.to_local(inc.env.t_export_ns);
                let hop = inc.t_arrival_ns as i128 - exported_here;
                r.network_hop
                    .record_signed(hop.clamp(i64::MIN as i128, i64::MAX as i128) as i64);
            }
            None => r.before_offset += 1,
        }
    }
}
