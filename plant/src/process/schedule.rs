//! When ticks are due: t_k = t_0 + k·T on the loop's clock, an origin that the `slip`
//! overrun policy moves, and the accounting of host stalls.

use hil_common::scenario::OverrunPolicy;
use serde::Serialize;

/// How the plant keeps time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Timing {
    /// Absolute deadlines on the clock.
    Clocked(Clocked),
    /// No clock: tick k+1 as soon as the command of tick k arrived; give up after
    /// `timeout_ns` without one.
    Lockstep {
        /// Longest wait for a command, ns.
        timeout_ns: u64,
    },
}

/// The parameters of a clocked run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Clocked {
    /// Period T, ns.
    pub period_ns: u64,
    /// Guard before each tick, ns: a command must be in by t_{k+1} − guard.
    pub guard_ns: u64,
    /// Sleep until this long before a tick, then spin to it, ns (0: sleep to the tick).
    pub spin_ns: u64,
    /// Time from the start of the loop to tick 0, ns.
    pub lead_ns: u64,
    /// What to do after a stall.
    pub overrun: OverrunPolicy,
}

impl Clocked {
    /// A wait that returns this much later than asked is a host stall, ns: half a period.
    pub fn stall_threshold_ns(&self) -> u64 {
        (self.period_ns / 2).max(1)
    }
}

impl std::fmt::Display for Timing {
    /// `period 1000 µs, guard 100 µs, overrun slip` or `lockstep`.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Timing::Clocked(c) => write!(
                f,
                "period {} µs, guard {} µs, overrun {}",
                c.period_ns / 1_000,
                c.guard_ns / 1_000,
                c.overrun.as_str()
            ),
            Timing::Lockstep { .. } => write!(f, "lockstep"),
        }
    }
}

/// Time from the start of the clock to tick 0, ns: one period, at least 50 ms (the
/// subscribers' first attach to the sensor publisher) and at most 1 s.
pub fn start_lead_ns(period_ns: u64) -> u64 {
    period_ns.clamp(50_000_000, hil_common::clock::NS_PER_S)
}

/// Due times t_k = origin + k·T, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Schedule {
    origin_ns: u64,
    period_ns: u64,
}

impl Schedule {
    /// Tick 0 due at `origin_ns`, period `period_ns` (ns).
    pub fn new(origin_ns: u64, period_ns: u64) -> Self {
        Self {
            origin_ns,
            period_ns,
        }
    }

    /// Due time of tick `k`, ns.
    pub fn due_ns(&self, k: u64) -> u64 {
        self.origin_ns + k * self.period_ns
    }

    /// Period T, ns.
    pub fn period_ns(&self) -> u64 {
        self.period_ns
    }

    /// Move every later due time by `by_ns` (the `slip` policy after a stall).
    pub fn slip(&mut self, by_ns: u64) {
        self.origin_ns += by_ns;
    }
}

/// Host stalls seen by the plant (`report.json` `host_stalls`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct Stalls {
    /// Stalls: waits that returned at least the threshold later than asked.
    pub count: u64,
    /// Longest stall, ns.
    pub longest_ns: u64,
    /// Sum of the stalls, ns.
    pub total_ns: u64,
}

impl Stalls {
    /// Count a stall of `ns`.
    pub fn record(&mut self, ns: u64) {
        self.count += 1;
        self.longest_ns = self.longest_ns.max(ns);
        self.total_ns += ns;
    }
}

/// How late a wait returned, ns: `woke` minus the later of the instant asked for and the
/// instant the wait began (a wait for a time already past is not late by that past).
pub fn overshoot_ns(asked_ns: u64, began_ns: u64, woke_ns: u64) -> u64 {
    woke_ns.saturating_sub(asked_ns.max(began_ns))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn due_times_and_slip() {
        let mut s = Schedule::new(1_000, 100);
        assert_eq!(s.due_ns(3), 1_300);
        s.slip(50);
        assert_eq!(s.due_ns(3), 1_350);
    }

    #[test]
    fn a_wait_for_a_past_instant_is_not_late_by_the_past() {
        assert_eq!(overshoot_ns(100, 50, 130), 30);
        // Catching up: asked for 100 at 500, woke at 501: 1 ns late, not 401.
        assert_eq!(overshoot_ns(100, 500, 501), 1);
        assert_eq!(overshoot_ns(100, 50, 90), 0);
    }

    #[test]
    fn stalls_accumulate() {
        let mut st = Stalls::default();
        st.record(10);
        st.record(30);
        assert_eq!(
            st,
            Stalls {
                count: 2,
                longest_ns: 30,
                total_ns: 40
            }
        );
    }
}
