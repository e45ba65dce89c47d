//! Latency histograms: HDR histograms that never panic, and their percentile summaries.
//!
//! Every latency of the stack is recorded in **nanoseconds** into a [`LatencyHistogram`]
//! (3 significant digits, so a percentile is within 0.1 % of the true value). Values above
//! the configured maximum are recorded as the maximum and counted as saturated; negative
//! differences of time stamps (a clock step, a command that arrived after its deadline when
//! the margin is measured) are recorded as 0 and counted as below zero. Exact min, max and
//! mean are kept beside the histogram, so they are not rounded to a bucket.
//!
//! A [`Summary`] is the serializable digest (p50, p90, p99, p99.9, max, count, mean) in the
//! [`Unit`] asked for: ns as recorded, or µs as f64.

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

/// Significant decimal digits of every latency histogram.
pub const SIGFIG: u8 = 3;

/// Default highest trackable value, ns (60 s: far above any sane latency at a 0.3 s period).
pub const DEFAULT_MAX_NS: u64 = 60_000_000_000;

/// The unit a [`Summary`] is expressed in (the histogram itself is always in ns).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Unit {
    /// Nanoseconds, as recorded.
    Ns,
    /// Microseconds (recorded ns / 1000).
    Us,
}

impl Unit {
    /// Recorded nanoseconds per unit.
    pub fn ns_per_unit(self) -> f64 {
        match self {
            Unit::Ns => 1.0,
            Unit::Us => 1_000.0,
        }
    }

    /// Convert a value in ns to this unit.
    pub fn from_ns(self, ns: f64) -> f64 {
        ns / self.ns_per_unit()
    }

    /// Short symbol for tables and axis labels.
    pub fn symbol(self) -> &'static str {
        match self {
            Unit::Ns => "ns",
            Unit::Us => "µs",
        }
    }
}

/// Percentile digest of one histogram, in one [`Unit`].
///
/// With `count == 0` nothing was recorded and every value is 0.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// 99.9th percentile.
    pub p999: f64,
    /// Largest value.
    pub max: f64,
    /// Number of values.
    pub count: u64,
    /// Arithmetic mean.
    pub mean: f64,
}

impl Summary {
    /// Digest of a histogram recorded in ns, converted to `unit`.
    ///
    /// Percentiles and max are hdrhistogram's (the highest value equivalent to the bucket,
    /// i.e. within 10^-SIGFIG of the true value); the mean is hdrhistogram's bucket mean.
    pub fn from_histogram(h: &Histogram<u64>, unit: Unit) -> Self {
        if h.is_empty() {
            return Self::empty();
        }
        let q = |q: f64| unit.from_ns(h.value_at_quantile(q) as f64);
        Self {
            p50: q(0.50),
            p90: q(0.90),
            p99: q(0.99),
            p999: q(0.999),
            max: unit.from_ns(h.max() as f64),
            count: h.len(),
            mean: unit.from_ns(h.mean()),
        }
    }

    /// The digest of no values at all.
    pub fn empty() -> Self {
        Self {
            p50: 0.0,
            p90: 0.0,
            p99: 0.0,
            p999: 0.0,
            max: 0.0,
            count: 0,
            mean: 0.0,
        }
    }
}

/// One bin of a linear histogram for plotting, in a [`Unit`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bin {
    /// Lower edge (inclusive).
    pub lo: f64,
    /// Upper edge (exclusive).
    pub hi: f64,
    /// Values in the bin.
    pub count: u64,
}

/// An HDR histogram of ns values that saturates instead of failing.
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    hist: Histogram<u64>,
    max_ns: u64,
    saturated: u64,
    below_zero: u64,
    /// Exact extremes and sum of the raw (unclamped) values, ns.
    min_raw: i64,
    max_raw: i64,
    sum_raw: i128,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self::new(DEFAULT_MAX_NS)
    }
}

impl LatencyHistogram {
    /// A histogram tracking 0..=`max_ns` ns at [`SIGFIG`] digits (`max_ns` is raised to at
    /// least 2, the smallest range hdrhistogram accepts).
    pub fn new(max_ns: u64) -> Self {
        let max_ns = max_ns.max(2);
        let hist = Histogram::new_with_bounds(1, max_ns, SIGFIG)
            .expect("bounds 1..max>=2 with 3 significant digits are always valid");
        Self {
            hist,
            max_ns,
            saturated: 0,
            below_zero: 0,
            min_raw: i64::MAX,
            max_raw: i64::MIN,
            sum_raw: 0,
        }
    }

    /// Record a duration, ns. Values above the maximum are recorded as the maximum and
    /// counted in [`Self::saturated`].
    pub fn record(&mut self, ns: u64) {
        self.record_signed(i64::try_from(ns).unwrap_or(i64::MAX));
    }

    /// Record a difference of two time stamps, ns. Negative values are recorded as 0 and
    /// counted in [`Self::below_zero`]; values above the maximum as the maximum.
    pub fn record_signed(&mut self, ns: i64) {
        self.min_raw = self.min_raw.min(ns);
        self.max_raw = self.max_raw.max(ns);
        self.sum_raw += i128::from(ns);
        let v = if ns < 0 {
            self.below_zero += 1;
            0
        } else if ns as u64 > self.max_ns {
            self.saturated += 1;
            self.max_ns
        } else {
            ns as u64
        };
        // Cannot fail: v is within [0, max_ns] and the histogram tracks that range.
        self.hist.saturating_record(v);
    }

    /// Record `later − earlier` of two CLOCK_MONOTONIC time stamps, ns.
    pub fn record_between(&mut self, earlier_ns: u64, later_ns: u64) {
        self.record_signed(diff_ns(earlier_ns, later_ns));
    }

    /// Number of values recorded.
    pub fn count(&self) -> u64 {
        self.hist.len()
    }

    /// Values above the maximum (recorded as the maximum).
    pub fn saturated(&self) -> u64 {
        self.saturated
    }

    /// Negative values (recorded as 0).
    pub fn below_zero(&self) -> u64 {
        self.below_zero
    }

    /// Highest trackable value, ns.
    pub fn max_trackable_ns(&self) -> u64 {
        self.max_ns
    }

    /// Smallest raw value, ns (`None` if empty).
    pub fn min_ns(&self) -> Option<i64> {
        (self.count() > 0).then_some(self.min_raw)
    }

    /// Largest raw value, ns (`None` if empty).
    pub fn max_ns(&self) -> Option<i64> {
        (self.count() > 0).then_some(self.max_raw)
    }

    /// The underlying histogram (ns, clamped values).
    pub fn histogram(&self) -> &Histogram<u64> {
        &self.hist
    }

    /// Percentile digest in `unit`; max and mean are the exact raw values (not bucketed).
    pub fn summary(&self, unit: Unit) -> Summary {
        let mut s = Summary::from_histogram(&self.hist, unit);
        if self.count() > 0 {
            s.max = unit.from_ns(self.max_raw as f64);
            s.mean = unit.from_ns(self.sum_raw as f64 / self.count() as f64);
        }
        s
    }

    /// The percentile curve `(quantile, value in unit)`, from the first to the last recorded
    /// value, with `ticks_per_half` points per halving of the remaining tail (hdrhistogram's
    /// quantile iteration; 5 gives a smooth curve to p99.99 of a few dozen points).
    pub fn percentile_curve(&self, unit: Unit, ticks_per_half: u32) -> Vec<(f64, f64)> {
        if self.hist.is_empty() {
            return Vec::new();
        }
        self.hist
            .iter_quantiles(ticks_per_half.max(1))
            .map(|v| {
                (
                    v.quantile_iterated_to(),
                    unit.from_ns(v.value_iterated_to() as f64),
                )
            })
            .collect()
    }

    /// A linear histogram of `bins` equal bins from the smallest recorded value to the value
    /// at quantile `upto` (1.0: the largest), in `unit`; values above it are left out, so a
    /// long tail does not squash the body. Empty if nothing was recorded.
    pub fn bins(&self, unit: Unit, bins: usize, upto: f64) -> Vec<Bin> {
        if self.hist.is_empty() || bins == 0 {
            return Vec::new();
        }
        let lo = self.hist.lowest_equivalent(self.hist.min());
        let top = self.hist.value_at_quantile(upto.clamp(0.0, 1.0));
        let hi = self.hist.highest_equivalent(top).max(lo + 1);
        let width = (hi - lo).div_ceil(bins as u64).max(1);
        let mut out: Vec<Bin> = (0..bins as u64)
            .map(|i| Bin {
                lo: unit.from_ns((lo + i * width) as f64),
                hi: unit.from_ns((lo + (i + 1) * width) as f64),
                count: 0,
            })
            .collect();
        for v in self.hist.iter_recorded() {
            let value = v.value_iterated_to();
            if value > hi {
                continue;
            }
            let i = (value.saturating_sub(lo) / width) as usize;
            out[i.min(bins - 1)].count += v.count_at_value();
        }
        out
    }

    /// A histogram of `bins` log-spaced bins from the smallest to the largest recorded value
    /// (values below 1 ns go to the first bin), in `unit`: each bin spans the same ratio, so
    /// the body and a tail orders of magnitude away both show. Empty if nothing was recorded.
    pub fn log_bins(&self, unit: Unit, bins: usize) -> Vec<Bin> {
        if self.hist.is_empty() || bins == 0 {
            return Vec::new();
        }
        let lo = self.hist.lowest_equivalent(self.hist.min()).max(1) as f64;
        let hi = (self.hist.highest_equivalent(self.hist.max()) as f64).max(lo * 2.0);
        let step = (hi / lo).ln() / bins as f64;
        let edge = |i: usize| lo * (step * i as f64).exp();
        let mut out: Vec<Bin> = (0..bins)
            .map(|i| Bin {
                lo: unit.from_ns(edge(i)),
                hi: unit.from_ns(edge(i + 1)),
                count: 0,
            })
            .collect();
        for v in self.hist.iter_recorded() {
            let x = (v.value_iterated_to() as f64).max(lo);
            let i = ((x / lo).ln() / step).floor().max(0.0) as usize;
            out[i.min(bins - 1)].count += v.count_at_value();
        }
        out
    }

    /// Merge another histogram into this one (same or smaller range: larger values saturate).
    pub fn merge(&mut self, other: &LatencyHistogram) {
        for v in other.hist.iter_recorded() {
            let value = v.value_iterated_to().min(self.max_ns);
            self.hist.saturating_record_n(value, v.count_at_value());
        }
        self.saturated += other.saturated;
        self.below_zero += other.below_zero;
        if other.count() > 0 {
            self.min_raw = self.min_raw.min(other.min_raw);
            self.max_raw = self.max_raw.max(other.max_raw);
        }
        self.sum_raw += other.sum_raw;
    }
}

/// `later − earlier` in ns as a signed value (saturating at the i64 range).
pub fn diff_ns(earlier_ns: u64, later_ns: u64) -> i64 {
    let d = i128::from(later_ns) - i128::from(earlier_ns);
    d.clamp(i128::from(i64::MIN), i128::from(i64::MAX)) as i64
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_known_distribution() {
        let mut h = LatencyHistogram::new(10_000_000);
        // 1..=1000 µs in ns.
        for i in 1..=1000u64 {
            h.record(i * 1000);
        }
        let s = h.summary(Unit::Us);
        assert_eq!(s.count, 1000);
        let close = |a: f64, b: f64| (a - b).abs() <= b * 1e-3 + 1e-9;
        assert!(close(s.p50, 500.0), "{s:?}");
        assert!(close(s.p90, 900.0), "{s:?}");
        assert!(close(s.p99, 990.0), "{s:?}");
        assert!(close(s.p999, 999.0), "{s:?}");
        assert_eq!(s.max, 1000.0);
        assert_eq!(s.mean, 500.5);
        let ns = h.summary(Unit::Ns);
        assert!(close(ns.p50, 500_000.0));
    }

    #[test]
    fn out_of_range_values_saturate_and_are_counted() {
        let mut h = LatencyHistogram::new(1_000);
        h.record(10);
        h.record(5_000);
        h.record(u64::MAX);
        h.record_signed(-7);
        assert_eq!(h.count(), 4);
        assert_eq!(h.saturated(), 2);
        assert_eq!(h.below_zero(), 1);
        assert_eq!(h.min_ns(), Some(-7));
        assert_eq!(h.max_ns(), Some(i64::MAX));
        let s = h.summary(Unit::Ns);
        // The clamped values sit at the top of the range.
        assert!(s.p99 >= 1_000.0 && s.p99 <= 1_001.0, "{s:?}");
    }

    #[test]
    fn empty_histogram_has_an_empty_summary() {
        let h = LatencyHistogram::default();
        assert_eq!(h.summary(Unit::Us), Summary::empty());
        assert!(h.percentile_curve(Unit::Us, 5).is_empty());
        assert!(h.bins(Unit::Us, 10, 1.0).is_empty());
        assert_eq!(h.min_ns(), None);
    }

    #[test]
    fn differences_of_time_stamps_are_signed() {
        assert_eq!(diff_ns(10, 4), -6);
        assert_eq!(diff_ns(4, 10), 6);
        assert_eq!(diff_ns(0, u64::MAX), i64::MAX);
        let mut h = LatencyHistogram::new(100);
        h.record_between(50, 20);
        assert_eq!(h.below_zero(), 1);
    }

    #[test]
    fn bins_hold_every_value_and_curve_is_monotone() {
        let mut h = LatencyHistogram::new(1_000_000);
        for v in [100, 100, 200, 300, 900] {
            h.record(v);
        }
        let bins = h.bins(Unit::Ns, 4, 1.0);
        assert_eq!(bins.len(), 4);
        assert_eq!(bins.iter().map(|b| b.count).sum::<u64>(), 5);
        assert_eq!(bins[0].count, 3, "{bins:?}");
        // Up to the median (200): the tail 300 and 900 is left out.
        let body = h.bins(Unit::Ns, 2, 0.5);
        assert_eq!(body.iter().map(|b| b.count).sum::<u64>(), 3, "{body:?}");
        assert!(body[1].hi <= 201.0, "{body:?}");
        // Log bins over 100..900: equal ratios, every value counted, 900 in the last bin.
        let lb = h.log_bins(Unit::Ns, 3);
        assert_eq!(lb.iter().map(|b| b.count).sum::<u64>(), 5);
        let r0 = lb[0].hi / lb[0].lo;
        assert!(lb.iter().all(|b| (b.hi / b.lo - r0).abs() < 1e-9), "{lb:?}");
        assert_eq!((lb[0].count, lb[2].count), (3, 1), "{lb:?}");
        assert!(h.log_bins(Unit::Ns, 0).is_empty());
        let curve = h.percentile_curve(Unit::Ns, 5);
        assert!(
            curve
                .windows(2)
                .all(|w| w[0].0 <= w[1].0 && w[0].1 <= w[1].1)
        );
        assert_eq!(curve.last().unwrap().1, 900.0);
    }

    #[test]
    fn merge_adds_counts() {
        let mut a = LatencyHistogram::new(1_000);
        let mut b = LatencyHistogram::new(1_000);
        a.record(10);
        b.record(20);
        b.record(2_000);
        a.merge(&b);
        assert_eq!(a.count(), 3);
        assert_eq!(a.saturated(), 1);
        assert_eq!(a.max_ns(), Some(2_000));
    }

    #[test]
    fn summary_round_trips_through_json() {
        let mut h = LatencyHistogram::new(1_000_000);
        h.record(1234);
        let s = h.summary(Unit::Us);
        let back: Summary = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
    }
}
