//! The spans of an axis from the data it shows, in the data's own units.

use std::ops::Range;

/// Smallest and largest finite value, as `(lo, hi)` (`None` without finite values).
fn span(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    lo.is_finite().then_some((lo, hi))
}

/// The smallest and the largest finite value, padded by 5 % of their difference on each
/// side. A flat series (one value v) gets ±10 % of |v|, at least ±0.1; no finite value
/// gives 0..1.
pub fn padded_range(values: impl Iterator<Item = f64>) -> Range<f64> {
    let Some((lo, hi)) = span(values) else {
        return 0.0..1.0;
    };
    let pad = if hi > lo {
        (hi - lo) * 0.05
    } else {
        lo.abs().max(1.0) * 0.1
    };
    (lo - pad)..(hi + pad)
}

/// From 0 to `headroom` times the largest value (the largest taken as 1 without values):
/// counts and sizes that start at nothing, e.g. 1.1 leaves 10 % above the top.
pub fn from_zero(values: impl Iterator<Item = f64>, headroom: f64) -> Range<f64> {
    let top = values.fold(None, |m: Option<f64>, v| Some(m.map_or(v, |m| m.max(v))));
    0.0..top.unwrap_or(1.0) * headroom
}

/// Bounds of a log axis over the positive finite `values`: a factor 1.25 beyond the
/// smallest and the largest (no such value gives 1..10).
pub fn log_bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    match span(values.filter(|v| *v > 0.0)) {
        Some((lo, hi)) => (lo / 1.25, hi * 1.25),
        None => (1.0, 10.0),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_padded_range_adds_five_percent_and_copes_with_flat_and_empty_data() {
        assert_eq!(padded_range([0.0, 10.0].into_iter()), -0.5..10.5);
        assert_eq!(
            padded_range([f64::NAN, 2.0, f64::INFINITY, 4.0].into_iter()),
            1.9..4.1
        );
        assert_eq!(padded_range([5.0].into_iter()), 4.5..5.5);
        assert_eq!(padded_range([0.0, 0.0].into_iter()), -0.1..0.1);
        assert_eq!(padded_range([f64::NAN].into_iter()), 0.0..1.0);
        assert_eq!(padded_range(std::iter::empty()), 0.0..1.0);
    }

    #[test]
    fn ranges_from_zero_and_log_bounds() {
        assert_eq!(from_zero([3.0, 10.0, 7.0].into_iter(), 1.5), 0.0..15.0);
        assert_eq!(from_zero(std::iter::empty(), 1.2), 0.0..1.2);
        assert_eq!(
            log_bounds([0.0, -1.0, 10.0, 100.0].into_iter()),
            (8.0, 125.0)
        );
        assert_eq!(log_bounds([0.0, f64::NAN].into_iter()), (1.0, 10.0));
    }
}
