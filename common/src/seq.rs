//! Lost-sample accounting from publisher sequence numbers.
//!
//! Every publisher numbers its samples 0, 1, 2, ... iceoryx2 delivers the samples of one
//! publisher in order and never twice, so for one service (and one publisher role):
//! - `seq == last + 1` is the normal case;
//! - `seq > last + 1` is a gap of `seq − last − 1` lost samples;
//! - `seq <= last` can only be a new publisher: the process restarted and counts from 0 again.
//!   A step back to a value above 0 means the new publisher's first samples were lost too;
//!   they are counted in `missed_at_start`, not as a gap.

use serde::{Deserialize, Serialize};

/// What one sequence number told.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeqEvent {
    /// First sample of this service; `missed` samples (seq 0..missed) came before it.
    First {
        /// Samples the publisher sent before the first one seen.
        missed: u64,
    },
    /// The expected next sample.
    Next,
    /// `lost` samples are missing before this one.
    Gap {
        /// Samples missing between the previous one and this one.
        lost: u64,
    },
    /// A new publisher (seq went back); `missed` of its first samples were not seen.
    Restart {
        /// Samples the new publisher sent before the first one seen.
        missed: u64,
    },
}

/// Per-service counters, in samples.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ServiceCounts {
    /// Samples received.
    pub received: u64,
    /// Samples missing in sequence-number gaps.
    pub lost: u64,
    /// Samples a publisher sent before the first one this monitor saw (the monitor started
    /// late, or a restarted publisher's first samples were lost).
    pub missed_at_start: u64,
    /// Publisher restarts (the sequence number went back).
    pub restarts: u64,
}

/// Most gaps kept as ranges per service; later gaps are counted only
/// ([`LostRanges::more`]), so memory stays bounded over any run.
pub const MAX_LOST_RANGES: usize = 1000;

/// The sequence numbers lost in gaps, as inclusive ranges `[first, last]` in order
/// (`report.json` `lost_ranges.<service>`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LostRanges {
    /// The first [`MAX_LOST_RANGES`] gaps.
    pub ranges: Vec<[u64; 2]>,
    /// Gaps beyond those (their samples are in `lost` all the same).
    pub more: u64,
}

/// Sequence tracking of one service.
#[derive(Debug, Clone, Default)]
pub struct SeqTracker {
    last: Option<u64>,
    counts: ServiceCounts,
    lost: LostRanges,
}

impl SeqTracker {
    /// A tracker that has seen nothing.
    pub fn new() -> Self {
        Self::default()
    }

    /// Account for the sample numbered `seq`. Any `seq` is accepted (a sample can carry
    /// anything): the counters saturate at `u64::MAX` instead of overflowing.
    pub fn observe(&mut self, seq: u64) -> SeqEvent {
        self.counts.received = self.counts.received.saturating_add(1);
        let ev = match self.last {
            None => {
                self.counts.missed_at_start = self.counts.missed_at_start.saturating_add(seq);
                SeqEvent::First { missed: seq }
            }
            Some(last) if seq == last.wrapping_add(1) => SeqEvent::Next,
            Some(last) if seq > last => {
                let lost = seq - last - 1;
                self.counts.lost = self.counts.lost.saturating_add(lost);
                if self.lost.ranges.len() < MAX_LOST_RANGES {
                    self.lost.ranges.push([last + 1, seq - 1]);
                } else {
                    self.lost.more = self.lost.more.saturating_add(1);
                }
                SeqEvent::Gap { lost }
            }
            Some(_) => {
                self.counts.restarts = self.counts.restarts.saturating_add(1);
                self.counts.missed_at_start = self.counts.missed_at_start.saturating_add(seq);
                SeqEvent::Restart { missed: seq }
            }
        };
        self.last = Some(seq);
        ev
    }

    /// Counters so far.
    pub fn counts(&self) -> ServiceCounts {
        self.counts
    }

    /// The gaps so far, as sequence-number ranges.
    pub fn lost_ranges(&self) -> &LostRanges {
        &self.lost
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn in_order_gaps_and_restarts() {
        let mut t = SeqTracker::new();
        assert_eq!(t.observe(0), SeqEvent::First { missed: 0 });
        assert_eq!(t.observe(1), SeqEvent::Next);
        assert_eq!(t.observe(4), SeqEvent::Gap { lost: 2 });
        assert_eq!(t.observe(5), SeqEvent::Next);
        // Publisher restart: back to 0 is not a gap.
        assert_eq!(t.observe(0), SeqEvent::Restart { missed: 0 });
        assert_eq!(t.observe(1), SeqEvent::Next);
        // A restart whose first two samples were lost.
        assert_eq!(t.observe(2), SeqEvent::Next);
        assert_eq!(t.observe(1), SeqEvent::Restart { missed: 1 });
        let c = t.counts();
        assert_eq!(t.lost_ranges().ranges, [[2, 3]]);
        assert_eq!(c.received, 8);
        assert_eq!(c.lost, 2);
        assert_eq!(c.restarts, 2);
        assert_eq!(c.missed_at_start, 1);
    }

    #[test]
    fn gaps_are_kept_as_ranges_up_to_the_bound() {
        let mut t = SeqTracker::new();
        let mut seq = 0;
        for _ in 0..MAX_LOST_RANGES + 5 {
            t.observe(seq);
            seq += 3; // two lost each time
        }
        let r = t.lost_ranges();
        assert_eq!(r.ranges.len(), MAX_LOST_RANGES);
        assert_eq!(r.ranges[0], [1, 2]);
        assert_eq!(r.more, 4);
        assert_eq!(t.counts().lost, 2 * (MAX_LOST_RANGES as u64 + 4));
    }

    #[test]
    fn a_late_start_is_not_a_gap() {
        let mut t = SeqTracker::new();
        assert_eq!(t.observe(7), SeqEvent::First { missed: 7 });
        assert_eq!(t.observe(8), SeqEvent::Next);
        assert_eq!(t.counts().lost, 0);
        assert_eq!(t.counts().missed_at_start, 7);
    }

    #[test]
    fn any_sequence_numbers_saturate_the_counters_never_overflow() {
        // Found by the `received` fuzz target: a publisher's seqs are whatever it writes.
        let mut t = SeqTracker::new();
        t.observe(u64::MAX - 1);
        assert_eq!(t.observe(3), SeqEvent::Restart { missed: 3 });
        t.observe(u64::MAX);
        t.observe(0);
        t.observe(u64::MAX);
        let c = t.counts();
        assert_eq!(c.missed_at_start, u64::MAX);
        assert_eq!(c.lost, u64::MAX);
        assert_eq!(c.received, 5);
    }

    #[test]
    fn a_restart_after_a_single_sample() {
        let mut t = SeqTracker::new();
        t.observe(0);
        assert_eq!(t.observe(0), SeqEvent::Restart { missed: 0 });
        assert_eq!(t.counts().restarts, 1);
    }
}
