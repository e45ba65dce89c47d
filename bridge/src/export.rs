//! Local shared memory → Zenoh: the samples this host's processes publish, for the others.
//!
//! One thread ([`take_local`]) owns an iceoryx2 node and sleeps on the `sensor_event` and
//! `command_event` listeners of the services it sends (a WaitSet, woken by the publisher's
//! notification: no polling period on the loop's path); setpoints and stats, which have no
//! event, are drained on every wake-up and at least every [`SLOW_POLL`]. Each sample goes,
//! in an [`Envelope`] stamped with the time it was taken, into a bounded queue; a full
//! queue (the link slower than the loop) drops the sample and counts it. A second thread
//! ([`put_remote`]) empties the queue into Zenoh publishers (congestion control `Block`,
//! priority `RealTime`, express), so that a slow link blocks only that thread.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use hil_common::clock::now_ns;
use hil_common::launchfile::Role;
use hil_common::samples::stats_source;
use hil_common::services::StackNames;
use hil_common::transport::{Transport, TransportError, Wake};
use zenoh::qos::{CongestionControl, Priority};
use zenoh::{Session, Wait};

use crate::bridge_to_bridge::{Body, Envelope, Kind, encode};
use crate::keys::Keys;
use crate::ledger::Ledger;
use crate::plan::Plan;

/// Longest sleep of the local side: setpoints and stats are drained at least this often,
/// and a stop request is seen this late at most.
pub const SLOW_POLL: Duration = Duration::from_millis(20);

/// One sample on its way out: its key and its bytes.
#[derive(Debug)]
pub struct Outgoing {
    /// The Zenoh key expression.
    pub key: String,
    /// Its kind (for the counts).
    pub kind: Kind,
    /// The encoded envelope.
    pub bytes: Vec<u8>,
}

fn source_role(source: u32) -> Option<Role> {
    match source {
        stats_source::PLANT => Some(Role::Plant),
        stats_source::CONTROLLER => Some(Role::Controller),
        _ => None,
    }
}

/// Take the samples of `plan.send` from local shared memory and queue them on `out` until
/// `stop` is set; then drain once more and return (dropping `out` ends [`put_remote`]).
pub fn take_local(
    names: &StackNames,
    host: &str,
    plan: &Plan,
    out: SyncSender<Outgoing>,
    ledger: Arc<Mutex<Ledger>>,
    stop: Arc<AtomicBool>,
) -> Result<(), TransportError> {
    let keys = Keys::new(names.stack());
    let t = Transport::open(names, "bridge-out")?;
    let sensor = plan
        .sends(Kind::Sensor)
        .then(|| t.sensor_receiver())
        .transpose()?;
    let command = plan
        .sends(Kind::Command)
        .then(|| t.command_receiver())
        .transpose()?;
    let setpoint = plan
        .sends(Kind::Setpoint)
        .then(|| t.setpoint_receiver())
        .transpose()?;
    let stats = plan
        .sends(Kind::Stats)
        .then(|| t.stats_receiver())
        .transpose()?;
    let waiter = t.waiter()?;
    let listeners: Vec<_> = sensor
        .iter()
        .filter_map(|r| r.listener())
        .chain(command.iter().filter_map(|r| r.listener()))
        .collect();
    let armed = waiter.arm(&listeners)?;
    let queue = |kind: Kind, key: String, body: Body| {
        let bytes = encode(&Envelope::new(host, now_ns(), body));
        match out.try_send(Outgoing { key, kind, bytes }) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) | Err(TrySendError::Disconnected(_)) => {
                ledger.lock().expect("ledger").sent(kind).dropped_queue_full += 1;
            }
        }
    };
    let (mut s_buf, mut c_buf, mut p_buf, mut st_buf) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    loop {
        let last = stop.load(Ordering::Relaxed);
        if let Some(r) = &sensor {
            s_buf.clear();
            r.drain_into(&mut s_buf)?;
            for s in &s_buf {
                queue(
                    Kind::Sensor,
                    keys.samples(Kind::Sensor, None),
                    Body::Sensor(*s),
                );
            }
        }
        if let Some(r) = &command {
            c_buf.clear();
            r.drain_into(&mut c_buf)?;
            for c in &c_buf {
                queue(
                    Kind::Command,
                    keys.samples(Kind::Command, None),
                    Body::Command(*c),
                );
            }
        }
        if let Some(r) = &setpoint {
            p_buf.clear();
            r.drain_into(&mut p_buf)?;
            for p in &p_buf {
                queue(
                    Kind::Setpoint,
                    keys.samples(Kind::Setpoint, None),
                    Body::Setpoint(*p),
                );
            }
        }
        if let Some(r) = &stats {
            st_buf.clear();
            r.drain_into(&mut st_buf)?;
            // Only this host's processes' stats: the others' came in over the bridge.
            for s in &st_buf {
                if let Some(role) = source_role(s.source).filter(|r| plan.stats_sources.contains(r))
                {
                    queue(
                        Kind::Stats,
                        keys.samples(Kind::Stats, Some(role)),
                        Body::Stats(*s),
                    );
                }
            }
        }
        if last {
            return Ok(());
        }
        match armed.wait(SLOW_POLL)? {
            Wake::Events(_) | Wake::Timeout | Wake::Interrupted => {}
        }
    }
}

/// Put every queued sample on Zenoh until the queue's sender is dropped.
pub fn put_remote(session: &Session, queue: Receiver<Outgoing>, ledger: Arc<Mutex<Ledger>>) {
    let mut publishers = HashMap::new();
    while let Ok(o) = queue.recv() {
        if !publishers.contains_key(&o.key) {
            match session
                .declare_publisher(o.key.clone())
                .congestion_control(CongestionControl::Block)
                .priority(Priority::RealTime)
                .express(true)
                .wait()
            {
                Ok(p) => {
                    publishers.insert(o.key.clone(), p);
                }
                Err(e) => {
                    eprintln!("hil-bridge: cannot publish on {}: {e}", o.key);
                    ledger.lock().expect("ledger").sent(o.kind).put_errors += 1;
                    continue;
                }
            }
        }
        let ok = publishers[&o.key].put(o.bytes).wait().is_ok();
        let mut l = ledger.lock().expect("ledger");
        if ok {
            l.sent(o.kind).forwarded += 1;
        } else {
            l.sent(o.kind).put_errors += 1;
        }
    }
}
