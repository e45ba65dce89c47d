//! Samples that arrive twice: dropped before they are published again.
//!
//! A bridge that restarts (killed and started again by its host's `hil run`) subscribes
//! anew to its host's services, and iceoryx2 hands a new subscriber the service's history
//! (the sensor service keeps the last 16 samples, for a restarted controller's bumpless
//! re-entry). The restarted bridge exports them again, so the bridges of the other hosts
//! receive samples they already published locally. Published twice, they would look to a
//! local subscriber like a publisher that restarted, and the controller would answer a tick
//! twice. A sample is identified by its publisher's sequence number and its own time stamp
//! (`t_pub_ns`, `t_send_ns` or `t_ns`, CLOCK_MONOTONIC of the host that wrote it): a
//! restarted *publisher* starts its sequence again but at a later time, so its samples are
//! never taken for repeats.
//!
//! ```
//! use hil_bridge::repeats::Repeats;
//!
//! let mut r = Repeats::default();
//! assert!(r.first_time((7, 1_000)));
//! assert!(!r.first_time((7, 1_000)), "the same sample again");
//! assert!(r.first_time((0, 2_000)), "a restarted publisher's first sample");
//! ```

use std::collections::VecDeque;

use crate::bridge_to_bridge::Body;

/// How many identities of each kind are remembered: more than the deepest history a
/// service keeps (16), so that a whole history replayed is recognised.
pub const REMEMBERED: usize = 64;

/// The identities of the last [`REMEMBERED`] samples of one kind.
#[derive(Debug, Default)]
pub struct Repeats {
    seen: VecDeque<(u64, u64)>,
}

impl Repeats {
    /// Whether `id` (sequence number, time stamp in ns) is new; it is remembered either way.
    pub fn first_time(&mut self, id: (u64, u64)) -> bool {
        if self.seen.contains(&id) {
            return false;
        }
        if self.seen.len() == REMEMBERED {
            self.seen.pop_front();
        }
        self.seen.push_back(id);
        true
    }
}

/// A sample's identity: its publisher's sequence number and the time stamp it was sent with.
pub fn identity(body: &Body) -> (u64, u64) {
    match body {
        Body::Sensor(s) => (s.seq, s.t_pub_ns),
        Body::Command(c) => (c.seq, c.t_send_ns),
        Body::Setpoint(s) => (s.seq, s.t_ns),
        Body::Stats(s) => (s.seq, s.t_ns),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_replayed_history_is_recognised_and_new_samples_pass() {
        let mut r = Repeats::default();
        for seq in 0..100u64 {
            assert!(r.first_time((seq, 1_000 + seq)));
        }
        // The last 16 again (a history handed to a new subscriber): all repeats.
        for seq in 84..100u64 {
            assert!(!r.first_time((seq, 1_000 + seq)), "seq {seq}");
        }
        assert!(r.first_time((100, 1_100)));
    }

    #[test]
    fn only_the_last_remembered_are_kept() {
        let mut r = Repeats::default();
        for seq in 0..(REMEMBERED as u64 + 1) {
            assert!(r.first_time((seq, seq)));
        }
        assert!(
            r.first_time((0, 0)),
            "forgotten: the oldest of REMEMBERED + 1"
        );
        assert_eq!(r.seen.len(), REMEMBERED);
    }
}
