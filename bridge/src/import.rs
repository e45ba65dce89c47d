//! Zenoh → local shared memory: the samples of the other hosts' processes, for this one's.
//!
//! A Zenoh subscriber per key decodes each payload on arrival ([`decode`]: a payload that
//! is oversized, malformed or of the wrong kind is dropped and counted, never published)
//! and publishes the sample at once, from Zenoh's own callback, on the local service with
//! its own sequence number and time stamps (`Sender::forward`), then notifies
//! (`sensor_event`, `command_event`), exactly as the remote publisher did: no thread of
//! ours between the network and the loop, so no wake-up of ours on the loop's path. The
//! local publishers are iceoryx2's thread-safe variant
//! ([`Transport::open_threadsafe`]), behind one mutex shared by the callbacks of every
//! kind. A local publish does not block (a subscriber's full queue drops its oldest
//! sample), so the callback never holds up Zenoh's receiving. The monitor's loss
//! accounting and the controller's bumpless restart work as on one host.
//!
//! A sample that was already published here (sent again by a restarted bridge, see
//! [`crate::repeats`]) is dropped and counted (`repeated`).
//! A local service that already has its publisher (a second bridge importing commands for
//! the same stack, a local plant next to an imported sensor) refuses the bridge at start,
//! with the error of a second local publisher.

use std::collections::HashMap;
use std::sync::{Arc, Mutex};

use hil_common::clock::now_ns;
use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use hil_common::services::StackNames;
use hil_common::transport::{Sender, ThreadSafe, Transport, TransportError};
use zenoh::pubsub::Subscriber;
use zenoh::{Session, Wait};

use crate::bridge_to_bridge::{Body, Envelope, Kind, decode};
use crate::keys::Keys;
use crate::ledger::Ledger;
use crate::plan::Plan;
use crate::repeats::{Repeats, identity};

/// The local publishers of what a bridge receives, and what they remember. Fields drop in
/// order: the ports before their node.
struct Local {
    sensor: Option<Sender<SensorSample, ThreadSafe>>,
    command: Option<Sender<ActuatorCommand, ThreadSafe>>,
    setpoint: Option<Sender<Setpoint, ThreadSafe>>,
    stats: Option<Sender<Stats, ThreadSafe>>,
    repeats: HashMap<Kind, Repeats>,
    _node: Transport<ThreadSafe>,
}

/// The local side of the import: the publishers of `plan.receive`, shared by the Zenoh
/// callbacks ([`subscribe`]).
#[derive(Clone)]
pub struct Importer {
    local: Arc<Mutex<Local>>,
}

impl std::fmt::Debug for Importer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Importer")
    }
}

impl Importer {
    /// Open the local publishers of `plan.receive`: fails at once when a service already
    /// has all the publishers it admits (see the module docs).
    pub fn open(names: &StackNames, plan: &Plan) -> Result<Self, TransportError> {
        let t = Transport::open_threadsafe(names, "bridge-in")?;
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
            repeats: HashMap::new(),
            _node: t,
        };
        // Wake sleeping subscribers so they attach before the first sample (lazy attach).
        if let Some(s) = &local.sensor {
            s.notify()?;
        }
        if let Some(c) = &local.command {
            c.notify()?;
        }
        Ok(Self {
            local: Arc::new(Mutex::new(local)),
        })
    }

    /// Connect the sensor publisher to subscribers that appeared since its last sample (a
    /// late subscriber gets the history without waiting for the next sample); called a few
    /// times a second by the bridge's main thread.
    pub fn refresh(&self) {
        if let Some(s) = &self.local.lock().expect("importer").sensor {
            let _ = s.update_connections();
        }
    }

    /// Publish one arrived envelope locally (unless it is a repeat) and account for it.
    pub fn publish(&self, env: &Envelope, t_arrival_ns: u64, ledger: &Mutex<Ledger>) {
        let kind = env.body.kind();
        let sent = {
            let mut local = self.local.lock().expect("importer");
            if !local
                .repeats
                .entry(kind)
                .or_default()
                .first_time(identity(&env.body))
            {
                drop(local);
                ledger.lock().expect("ledger").received(kind).repeated += 1;
                return;
            }
            match env.body {
                Body::Sensor(s) => local.sensor.as_mut().map(|p| p.forward(s)),
                Body::Command(c) => local.command.as_mut().map(|p| p.forward(c)),
                Body::Setpoint(s) => local.setpoint.as_mut().map(|p| p.forward(s)),
                Body::Stats(s) => local.stats.as_mut().map(|p| p.forward(s)),
            }
        };
        let mut l = ledger.lock().expect("ledger");
        let offset = l.offset(&env.origin);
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
        r.origin_shm_hop.record(env.shm_hop_ns);
        match offset {
            Some(o) => {
                let exported_here = o.to_local(env.t_export_ns);
                let hop = t_arrival_ns as i128 - exported_here;
                r.network_hop
                    .record_signed(hop.clamp(i64::MIN as i128, i64::MAX as i128) as i64);
            }
            None => r.before_offset += 1,
        }
    }
}

/// Declare the Zenoh subscribers of `plan.receive`; each publishes through `importer`.
pub fn subscribe(
    session: &Session,
    stack: &str,
    plan: &Plan,
    importer: &Importer,
    ledger: Arc<Mutex<Ledger>>,
) -> zenoh::Result<Vec<Subscriber<()>>> {
    let keys = Keys::new(stack);
    let mut subs = Vec::new();
    for &kind in &plan.receive {
        let (importer, ledger) = (importer.clone(), ledger.clone());
        let sub = session
            .declare_subscriber(keys.samples(kind, None))
            .callback(move |sample| {
                let t_arrival_ns = now_ns();
                let bytes = sample.payload().to_bytes();
                match decode(&bytes, kind) {
                    Ok(env) => importer.publish(&env, t_arrival_ns, &ledger),
                    Err(e) => ledger.lock().expect("ledger").refused(kind, &e),
                }
            })
            .wait()?;
        subs.push(sub);
    }
    Ok(subs)
}
