//! Local shared memory → Zenoh: the samples this host's processes publish, for the others.
//!
//! One thread ([`take_local`]) owns an iceoryx2 node and sleeps on the `sensor_event` and
//! `command_event` listeners of the services it sends (a WaitSet, woken by the publisher's
//! notification: no polling period on the loop's path); setpoints and stats, which have no
//! event, are drained on every wake-up and at least every [`SLOW_POLL`]. With
//! [`BridgeWake::Busy`] it does not sleep: it looks at its queues again and again,
//! yielding the CPU between looks, which saves the wake-up per sample at the price of a
//! core. The same thread
//! puts each sample on Zenoh at once, in an [`Envelope`] stamped with the time it was
//! taken (congestion control `Block`, priority `RealTime`, express): no second thread and
//! no wake-up of ours between the loop and the network.
//!
//! **The bounded queue** is the bridge's own subscriber queue on each local service
//! (`--queue` samples for sensor and command, iceoryx2's safe overflow: a full queue drops
//! its oldest sample). The loop's processes never wait for the bridge: a link slower than
//! the loop blocks only this thread, in Zenoh's put, while the queue fills. Samples the
//! queue dropped meanwhile show as gaps in their publisher's sequence numbers when the
//! thread takes the next one, and are counted (`sent.<kind>.dropped_queue_full`; per
//! publisher for stats; setpoints, a few per run from several short-lived publishers, are
//! not gap-counted).

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use hil_common::clock::now_ns;
use hil_common::launchfile::{BridgeWake, Role};
use hil_common::samples::stats_source;
use hil_common::seq::{SeqEvent, SeqTracker};
use hil_common::services::{Depth, Qos, StackNames};
use hil_common::transport::{Transport, TransportError, Wake};
use zenoh::pubsub::Publisher;
use zenoh::qos::{CongestionControl, Priority};
use zenoh::{Session, Wait};

use crate::bridge_to_bridge::{Body, Envelope, Kind, encode};
use crate::keys::Keys;
use crate::ledger::Ledger;
use crate::plan::Plan;

/// Longest sleep of the local side: setpoints and stats are drained at least this often,
/// and a stop request is seen this late at most.
pub const SLOW_POLL: Duration = Duration::from_millis(20);

fn source_role(source: u32) -> Option<Role> {
    match source {
        stats_source::PLANT => Some(Role::Plant),
        stats_source::CONTROLLER => Some(Role::Controller),
        _ => None,
    }
}

/// Samples the local queue dropped before this one, seen from its sequence number.
fn dropped_before(tracker: &mut SeqTracker, seq: u64) -> u64 {
    match tracker.observe(seq) {
        SeqEvent::Gap { lost } => lost,
        SeqEvent::First { .. } | SeqEvent::Next | SeqEvent::Restart { .. } => 0,
    }
}

/// The Zenoh side of the export: one publisher per key, declared at its first sample.
struct Remote<'a> {
    session: &'a Session,
    host: &'a str,
    ledger: &'a Mutex<Ledger>,
    publishers: HashMap<String, Publisher<'static>>,
}

impl Remote<'_> {
    /// The publisher of `key`, declared at its first sample (`None`: Zenoh refused it).
    fn publisher(&mut self, key: &str) -> Option<&Publisher<'static>> {
        if !self.publishers.contains_key(key) {
            let declared = self
                .session
                .declare_publisher(key.to_string())
                .congestion_control(CongestionControl::Block)
                .priority(Priority::RealTime)
                .express(true)
                .wait();
            match declared {
                Ok(p) => {
                    self.publishers.insert(key.to_string(), p);
                }
                Err(e) => {
                    eprintln!("hil-bridge: cannot publish on {key}: {e}");
                    return None;
                }
            }
        }
        self.publishers.get(key)
    }

    /// Put one sample now; `dropped` samples of its kind were lost before it in the queue.
    fn put(&mut self, kind: Kind, key: String, body: Body, dropped: u64) {
        let bytes = encode(&Envelope::new(self.host, now_ns(), body));
        let ok = self
            .publisher(&key)
            .is_some_and(|p| p.put(bytes).wait().is_ok());
        let mut l = self.ledger.lock().expect("ledger");
        let c = l.sent(kind);
        c.dropped_queue_full += dropped;
        if ok {
            c.forwarded += 1;
        } else {
            c.put_errors += 1;
        }
    }
}

/// Take the samples of `plan.send` from local shared memory and put them on Zenoh until
/// `stop` is set; then drain once more and return. `queue`: the subscriber queue of the
/// sensor and command services, samples (the services must admit it). `wake`: sleep on
/// the events, or spin (see [`BridgeWake`]).
#[allow(clippy::too_many_arguments)]
pub fn take_local(
    names: &StackNames,
    host: &str,
    plan: &Plan,
    queue: usize,
    wake: BridgeWake,
    session: &Session,
    ledger: Arc<Mutex<Ledger>>,
    stop: Arc<AtomicBool>,
) -> Result<(), TransportError> {
    let keys = Keys::new(names.stack());
    let t = Transport::open(names, "bridge-out")?;
    let sensor = plan
        .sends(Kind::Sensor)
        .then(|| {
            t.sensor_receiver_queued(Depth {
                queue,
                history: Qos::SENSOR.history_size,
            })
        })
        .transpose()?;
    let command = plan
        .sends(Kind::Command)
        .then(|| {
            t.command_receiver_queued(Depth {
                queue,
                history: Qos::COMMAND.history_size,
            })
        })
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
    let mut remote = Remote {
        session,
        host,
        ledger: &ledger,
        publishers: HashMap::new(),
    };
    let (mut s_seq, mut c_seq) = (SeqTracker::new(), SeqTracker::new());
    let mut stats_seq: HashMap<Role, SeqTracker> = HashMap::new();
    let (mut s_buf, mut c_buf, mut p_buf, mut st_buf) =
        (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    loop {
        let last = stop.load(Ordering::Relaxed);
        if let Some(r) = &sensor {
            s_buf.clear();
            r.drain_into(&mut s_buf)?;
            for s in &s_buf {
                let dropped = dropped_before(&mut s_seq, s.seq);
                remote.put(
                    Kind::Sensor,
                    keys.samples(Kind::Sensor, None),
                    Body::Sensor(*s),
                    dropped,
                );
            }
        }
        if let Some(r) = &command {
            c_buf.clear();
            r.drain_into(&mut c_buf)?;
            for c in &c_buf {
                let dropped = dropped_before(&mut c_seq, c.seq);
                remote.put(
                    Kind::Command,
                    keys.samples(Kind::Command, None),
                    Body::Command(*c),
                    dropped,
                );
            }
        }
        if let Some(r) = &setpoint {
            p_buf.clear();
            r.drain_into(&mut p_buf)?;
            for p in &p_buf {
                remote.put(
                    Kind::Setpoint,
                    keys.samples(Kind::Setpoint, None),
                    Body::Setpoint(*p),
                    0,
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
                    let dropped = dropped_before(stats_seq.entry(role).or_default(), s.seq);
                    remote.put(
                        Kind::Stats,
                        keys.samples(Kind::Stats, Some(role)),
                        Body::Stats(*s),
                        dropped,
                    );
                }
            }
        }
        if last {
            return Ok(());
        }
        let taken = s_buf.len() + c_buf.len() + p_buf.len() + st_buf.len();
        match wake {
            BridgeWake::Event => match armed.wait(SLOW_POLL)? {
                Wake::Events(_) | Wake::Timeout | Wake::Interrupted => {}
            },
            // Consume the notifications that came with the samples (so that the
            // publishers' events never pile up), then spin: give the CPU to whoever else
            // is runnable, and look again.
            BridgeWake::Busy if taken > 0 => {
                for l in &listeners {
                    l.drain()?;
                }
            }
            BridgeWake::Busy => std::thread::yield_now(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gaps_in_a_publishers_sequence_are_the_samples_the_queue_dropped() {
        let mut t = SeqTracker::new();
        // The history a new subscriber gets starts anywhere: nothing dropped.
        assert_eq!(dropped_before(&mut t, 40), 0);
        assert_eq!(dropped_before(&mut t, 41), 0);
        // The queue overflowed while Zenoh blocked: 42..=46 were overwritten.
        assert_eq!(dropped_before(&mut t, 47), 5);
        // A restarted publisher starts again at 0: nothing dropped.
        assert_eq!(dropped_before(&mut t, 0), 0);
        assert_eq!(dropped_before(&mut t, 2), 1);
    }
}
