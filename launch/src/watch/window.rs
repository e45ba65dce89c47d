//! Sliding-window latency percentiles: one HDR histogram per second of wall-clock time,
//! merged over the last N seconds, beside one histogram since the start of the watch.

use std::collections::VecDeque;

use hdrhistogram::Histogram;
use hil_common::histogram::{DEFAULT_MAX_NS, SIGFIG, Summary, Unit};
use serde::Serialize;

/// Width of one slot of the window, ns.
pub const SLOT_NS: u64 = 1_000_000_000;

/// Percentiles of one latency over the window and since the start, µs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct WindowedSummary {
    /// Over the last `window_s` seconds.
    pub window: Summary,
    /// Since the watch started.
    pub total: Summary,
}

/// One latency, recorded in ns, kept per second for a sliding window.
#[derive(Debug, Clone)]
pub struct SlidingHistogram {
    window_slots: usize,
    slots: VecDeque<(u64, Histogram<u64>)>,
    total: Histogram<u64>,
}

fn histogram() -> Histogram<u64> {
    Histogram::new_with_bounds(1, DEFAULT_MAX_NS, SIGFIG).expect("valid histogram bounds")
}

impl SlidingHistogram {
    /// A histogram whose window covers the last `window_s` seconds (at least 1).
    pub fn new(window_s: u32) -> Self {
        Self {
            window_slots: window_s.max(1) as usize,
            slots: VecDeque::new(),
            total: histogram(),
        }
    }

    /// Record `value_ns` seen at wall-clock time `now_ns`; values above the histogram's
    /// range are recorded as its maximum.
    pub fn record(&mut self, now_ns: u64, value_ns: u64) {
        let v = value_ns.clamp(1, DEFAULT_MAX_NS);
        let slot = now_ns / SLOT_NS;
        if self.slots.back().is_none_or(|(s, _)| *s != slot) {
            self.slots.push_back((slot, histogram()));
        }
        if let Some((_, h)) = self.slots.back_mut() {
            h.saturating_record(v);
        }
        self.total.saturating_record(v);
        self.expire(now_ns);
    }

    fn expire(&mut self, now_ns: u64) {
        let oldest = (now_ns / SLOT_NS).saturating_sub(self.window_slots as u64 - 1);
        while self.slots.front().is_some_and(|(s, _)| *s < oldest) {
            self.slots.pop_front();
        }
    }

    /// Percentiles in µs over the window ending at `now_ns`, and since the start.
    pub fn summary(&mut self, now_ns: u64) -> WindowedSummary {
        self.expire(now_ns);
        let mut w = histogram();
        for (_, h) in &self.slots {
            w.add(h).expect("histograms of equal bounds merge");
        }
        WindowedSummary {
            window: Summary::from_histogram(&w, Unit::Us),
            total: Summary::from_histogram(&self.total, Unit::Us),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_window_forgets_old_seconds_and_the_total_does_not() {
        let mut h = SlidingHistogram::new(2);
        for i in 0..100 {
            h.record(SLOT_NS * 10 + i, 1_000_000); // 1 ms at t = 10 s
        }
        for i in 0..100 {
            h.record(SLOT_NS * 11 + i, 2_000); // 2 µs at t = 11 s
        }
        let s = h.summary(SLOT_NS * 11 + 500);
        assert_eq!(s.window.count, 200);
        assert_eq!(s.total.count, 200);
        assert!((s.window.max - 1000.0).abs() < 1.0, "{:?}", s.window);
        // At t = 12 s the 10 s slot is out of a 2 s window.
        let s = h.summary(SLOT_NS * 12);
        assert_eq!(s.window.count, 100);
        assert!((s.window.max - 2.0).abs() < 0.01, "{:?}", s.window);
        assert_eq!(s.total.count, 200);
        assert!((s.total.p99 - 1000.0).abs() < 1.0);
        // Long after, the window is empty.
        assert_eq!(h.summary(SLOT_NS * 100).window.count, 0);
    }
}
