//! The clock offset between two hosts, from NTP-style four-timestamp exchanges.
//!
//! A bridge asks a peer for its time a few times a second: `t1` (local clock) when the
//! question leaves, `t2` and `t3` (the peer's clock) when the peer received it and
//! answered, `t4` (local) when the answer arrived. With symmetric paths,
//!
//! ```text
//! offset = ((t2 − t1) + (t3 − t4)) / 2     (peer clock − local clock)
//! delay  = (t4 − t1) − (t3 − t2)            (round trip spent on the network)
//! ```
//!
//! and the true offset lies within ±delay/2 of the estimate whatever the asymmetry (RFC
//! 5905, section 8). [`OffsetEstimator`] keeps the last [`WINDOW`] exchanges and uses the
//! one with the smallest delay (the least queueing, the tightest bound): its offset and
//! delay/2 as the uncertainty. The clocks are CLOCK_MONOTONIC of each host, so the offset
//! is large (time since each host booted) and drifts slowly; the window follows the drift.

use std::collections::VecDeque;

/// Exchanges kept by an [`OffsetEstimator`].
pub const WINDOW: usize = 16;

/// One four-timestamp exchange, ns: `t1`, `t4` on the local clock, `t2`, `t3` on the peer's.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Exchange {
    /// Question sent (local).
    pub t1: u64,
    /// Question received (peer).
    pub t2: u64,
    /// Answer sent (peer).
    pub t3: u64,
    /// Answer received (local).
    pub t4: u64,
}

impl Exchange {
    /// Peer clock − local clock, ns (the offset formula of the module docs).
    pub fn offset_ns(&self) -> i64 {
        let a = self.t2 as i128 - self.t1 as i128;
        let b = self.t3 as i128 - self.t4 as i128;
        ((a + b) / 2) as i64
    }

    /// Round trip minus the peer's processing time, ns (never negative).
    pub fn delay_ns(&self) -> u64 {
        let rtt = self.t4.saturating_sub(self.t1);
        let peer = self.t3.saturating_sub(self.t2);
        rtt.saturating_sub(peer)
    }
}

/// The current estimate of a peer's clock offset.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Offset {
    /// Peer clock − local clock, ns: a peer stamp `t` is `t − offset_ns` on the local clock.
    pub offset_ns: i64,
    /// The true offset is within ±this of `offset_ns`, ns (half the best delay).
    pub uncertainty_ns: u64,
    /// Exchanges made so far.
    pub exchanges: u64,
}

impl Offset {
    /// A peer stamp converted to the local clock, ns.
    pub fn to_local(&self, peer_ns: u64) -> i128 {
        peer_ns as i128 - self.offset_ns as i128
    }
}

/// Minimum-delay filter over the last [`WINDOW`] exchanges with one peer.
#[derive(Debug, Default, Clone)]
pub struct OffsetEstimator {
    window: VecDeque<Exchange>,
    exchanges: u64,
}

impl OffsetEstimator {
    /// Take one exchange (an exchange whose answer came before its question is dropped).
    pub fn add(&mut self, x: Exchange) {
        if x.t4 < x.t1 || x.t3 < x.t2 {
            return;
        }
        if self.window.len() == WINDOW {
            self.window.pop_front();
        }
        self.window.push_back(x);
        self.exchanges += 1;
    }

    /// The estimate, once there was an exchange.
    pub fn estimate(&self) -> Option<Offset> {
        let best = self.window.iter().min_by_key(|x| x.delay_ns())?;
        Some(Offset {
            offset_ns: best.offset_ns(),
            uncertainty_ns: best.delay_ns().div_ceil(2),
            exchanges: self.exchanges,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An exchange with a peer whose clock is `offset` ahead, `up`/`down` ns of path and
    /// `busy` ns of processing.
    fn x(t1: u64, offset: i64, up: u64, busy: u64, down: u64) -> Exchange {
        let t2 = (t1 as i64 + up as i64 + offset) as u64;
        let t3 = t2 + busy;
        let t4 = (t3 as i64 - offset) as u64 + down;
        Exchange { t1, t2, t3, t4 }
    }

    #[test]
    fn symmetric_paths_give_the_offset_exactly() {
        let e = x(1_000_000, 5_000_000_000, 40_000, 3_000, 40_000);
        assert_eq!(e.offset_ns(), 5_000_000_000);
        assert_eq!(e.delay_ns(), 80_000);
        let behind = x(9_000_000_000, -8_000_000_000, 10, 1, 10);
        assert_eq!(behind.offset_ns(), -8_000_000_000);
    }

    #[test]
    fn the_true_offset_is_within_the_stated_uncertainty_and_the_best_exchange_wins() {
        let mut est = OffsetEstimator::default();
        let truth = 123_456_789i64;
        // Asymmetric, queued exchanges, and one quiet one.
        for (i, (up, down)) in [
            (900_000, 50_000),
            (30_000, 700_000),
            (20_000, 25_000),
            (400_000, 400_000),
        ]
        .into_iter()
        .enumerate()
        {
            est.add(x(1_000_000 * (i as u64 + 1), truth, up, 5_000, down));
        }
        let o = est.estimate().unwrap();
        assert_eq!(o.exchanges, 4);
        assert_eq!(o.uncertainty_ns, 22_500);
        assert!(
            (o.offset_ns - truth).unsigned_abs() <= o.uncertainty_ns,
            "{o:?}"
        );
        assert_eq!(
            o.to_local(truth as u64 + 10),
            10 + (truth - o.offset_ns) as i128
        );
    }

    #[test]
    fn the_window_forgets_old_exchanges_and_refuses_impossible_ones() {
        let mut est = OffsetEstimator::default();
        assert_eq!(est.estimate(), None);
        est.add(x(1, 1_000, 1, 1, 1)); // the best, then pushed out by WINDOW others
        for i in 0..WINDOW as u64 {
            est.add(x(1_000 + i, 2_000, 50, 1, 50));
        }
        assert_eq!(est.estimate().unwrap().offset_ns, 2_000);
        est.add(Exchange {
            t1: 10,
            t2: 5,
            t3: 6,
            t4: 9,
        });
        assert_eq!(est.estimate().unwrap().exchanges, WINDOW as u64 + 1);
    }
}
