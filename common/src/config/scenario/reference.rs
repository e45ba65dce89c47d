//! The reference schedule and the time convention of a scenario.
//!
//! Timing convention (the one of `docs/timing.md`): an event time `t` (seconds) takes
//! effect at the first sample `k` with `k·Ts >= t` ([`tick_of`]); sample `k` is at time
//! `k·Ts` seconds ([`sample_time`]). A `[reference]` table lists steps in seconds and units
//! of y; [`ReferenceSchedule`] is the same schedule in ticks.

use serde::{Deserialize, Serialize};

/// The first sample index `k` with `k·ts >= t` (both in seconds).
///
/// A relative tolerance of 1e-9 of a period absorbs the round-off of `t / ts`
/// (so that 150 s at 0.3 s is k = 500, not 501).
pub fn tick_of(t: f64, ts: f64) -> u64 {
    if t <= 0.0 {
        return 0;
    }
    (t / ts - 1e-9).ceil().max(0.0) as u64
}

/// Time of sample k for period `ts`, seconds: k·Ts rounded to the nanosecond (so that
/// 814 · 0.3 is 244.2, not 244.20000000000002). Every `t` column uses it.
pub fn sample_time(k: u64, ts: f64) -> f64 {
    (k as f64 * ts * 1e9).round() / 1e9
}

/// A step of the reference: from time `t` (s) on, y_r = `value`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Step {
    /// Time the step takes effect, seconds.
    pub t: f64,
    /// Reference value from then on (units of y).
    pub value: f64,
}

/// Piecewise-constant reference schedule.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReferenceSpec {
    /// Steps in increasing time; the first applies from t = 0 whatever its time.
    pub steps: Vec<Step>,
}

impl Default for ReferenceSpec {
    /// The project's standard sequence: 1.0 on [0, 150) s, 3.0 on [150, 400) s, 5.0 after.
    fn default() -> Self {
        Self {
            steps: vec![
                Step { t: 0.0, value: 1.0 },
                Step {
                    t: 150.0,
                    value: 3.0,
                },
                Step {
                    t: 400.0,
                    value: 5.0,
                },
            ],
        }
    }
}

/// The reference y_r(k) for every integer k (preview-capable: the schedule is known).
///
/// Before the start it equals y_r(0); beyond the last step it holds the last value.
#[derive(Debug, Clone, PartialEq)]
pub struct ReferenceSchedule {
    /// (first tick, value), ticks strictly increasing, first tick 0.
    steps: Vec<(u64, f64)>,
}

impl ReferenceSchedule {
    /// Build from a validated spec and the period (s).
    pub fn new(spec: &ReferenceSpec, ts: f64) -> Self {
        let mut steps: Vec<(u64, f64)> = Vec::with_capacity(spec.steps.len());
        for (i, s) in spec.steps.iter().enumerate() {
            let k = if i == 0 { 0 } else { tick_of(s.t, ts) };
            match steps.last_mut() {
                Some(last) if last.0 == k => last.1 = s.value,
                _ => steps.push((k, s.value)),
            }
        }
        if steps.is_empty() {
            steps.push((0, 0.0));
        }
        Self { steps }
    }

    /// A schedule that is constant at `value`.
    pub fn constant(value: f64) -> Self {
        Self {
            steps: vec![(0, value)],
        }
    }

    /// The tick of the first step after tick `k` (none: no later step).
    pub fn next_step_after(&self, k: u64) -> Option<u64> {
        self.steps.iter().map(|&(t, _)| t).find(|&t| t > k)
    }

    /// y_r(k); k < 0 gives y_r(0).
    pub fn at(&self, k: i64) -> f64 {
        if k <= 0 {
            return self.steps[0].1;
        }
        let k = k as u64;
        let idx = self.steps.partition_point(|&(t, _)| t <= k);
        self.steps[idx - 1].1
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_next_step_after_a_tick() {
        let s = ReferenceSchedule::new(&ReferenceSpec::default(), 0.3);
        assert_eq!(s.next_step_after(0), Some(500));
        assert_eq!(s.next_step_after(500), Some(1334));
        assert_eq!(s.next_step_after(1334), None);
    }

    #[test]
    fn event_times_map_to_the_first_sample_at_or_after() {
        assert_eq!(tick_of(150.0, 0.3), 500);
        assert_eq!(tick_of(244.0, 0.3), 814);
        assert_eq!(tick_of(400.0, 0.3), 1334);
        assert_eq!(tick_of(0.0, 0.3), 0);
        assert_eq!(tick_of(0.3, 0.3), 1);
        assert_eq!(tick_of(0.31, 0.3), 2);
    }

    #[test]
    fn reference_holds_before_and_after_the_schedule() {
        let r = ReferenceSchedule::new(&ReferenceSpec::default(), 0.3);
        assert_eq!(r.at(-5), 1.0);
        assert_eq!(r.at(499), 1.0);
        assert_eq!(r.at(500), 3.0);
        assert_eq!(r.at(1333), 3.0);
        assert_eq!(r.at(1334), 5.0);
        assert_eq!(r.at(1_000_000), 5.0);
    }
}
