//! The samples a restarted monitor receives again: the history of the services, which
//! `hil_common::services::monitor_history` sizes to cover a restart, starts with samples
//! that the killed monitor had recorded already.
//!
//! While a resumed monitor reads `samples.bin` back, it keeps the identity of the last
//! [`KEPT`] sensor samples, commands and stats of the record; a sample that arrives with an
//! identity among them is one of those and is dropped (and counted), so `samples.bin` goes
//! on without a duplicate and without a gap. A sample's identity is its kind, its
//! publisher (the stats' source), its sequence number and the time its publisher stamped
//! on it: a restarted publisher numbers from 0 again, but never at the same time.
//!
//! ```
//! use hil_monitor::already_recorded::AlreadyRecorded;
//! use hil_monitor::{Record, Sample};
//! use hil_common::samples::SensorSample;
//!
//! let sample = |seq| Record {
//!     t_recv_ns: 0,
//!     sample: Sample::Sensor(SensorSample { seq, t_pub_ns: 1_000 + seq, ..Default::default() }),
//! };
//! let mut seen = AlreadyRecorded::default();
//! seen.note(&sample(7));
//! assert!(seen.take(&sample(7)), "delivered again by the history");
//! assert!(!seen.take(&sample(8)), "new");
//! ```

use std::collections::{HashSet, VecDeque};

use crate::record::{Record, Sample};

/// Identities kept per kind: the longest history a service can have
/// (`hil_common::services::MAX_MONITOR_QUEUE`).
pub const KEPT: usize = hil_common::services::MAX_MONITOR_QUEUE;

/// Kind, publisher, sequence number, publish time (ns).
type Identity = (u8, u32, u64, u64);

fn identity(r: &Record) -> Option<Identity> {
    Some(match &r.sample {
        Sample::Sensor(s) => (0, 0, s.seq, s.t_pub_ns),
        Sample::Command(c) => (1, 0, c.seq, c.t_send_ns),
        Sample::Stats(s) => (2, s.source, s.seq, s.t_ns),
        // Setpoints have no history.
        Sample::Setpoint(_) => return None,
    })
}

/// The identities of the record's last samples of each kind (see the module doc).
#[derive(Debug, Default)]
pub struct AlreadyRecorded {
    /// While reading the record back: the last [`KEPT`] of each kind, oldest first.
    tail: [VecDeque<Identity>; 3],
    /// Once reading is over: all of them, removed as they come again.
    set: HashSet<Identity>,
}

impl AlreadyRecorded {
    /// Note a record read back from `samples.bin`.
    pub fn note(&mut self, r: &Record) {
        if let Some(id) = identity(r) {
            let tail = &mut self.tail[id.0 as usize];
            if tail.len() == KEPT {
                tail.pop_front();
            }
            tail.push_back(id);
        }
    }

    /// Whether a received `r` is one of the record's (and so a duplicate to drop).
    pub fn take(&mut self, r: &Record) -> bool {
        if self.tail.iter().any(|t| !t.is_empty()) {
            self.set
                .extend(self.tail.iter_mut().flat_map(|t| t.drain(..)));
        }
        if self.set.is_empty() {
            return false;
        }
        identity(r).is_some_and(|id| self.set.remove(&id))
    }
}
