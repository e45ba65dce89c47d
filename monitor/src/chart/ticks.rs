//! The labels of an axis's ticks, and the "nines" axis of percentile curves.

/// How an axis labels its ticks.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Ticks {
    /// plotters' choice of ticks, labelled by [`axis_label`].
    #[default]
    Numbers,
    /// A "nines" axis ([`nines`]): `count` ticks labelled by [`percentile_label`].
    Nines(usize),
}

/// An axis tick label: integers without a decimal point (`100`, not `100.0`), other values
/// with at most 6 decimals and no trailing zeros (`0.5`, `2.25`).
pub fn axis_label(v: &f64) -> String {
    let r = (v * 1e6).round() / 1e6;
    if r == r.trunc() && r.abs() < 1e15 {
        format!("{}", r as i64)
    } else {
        format!("{r}")
    }
}

/// x of a quantile on a "nines" axis: −log10(1 − q), the last point (q = 1) placed at
/// log10(2·count).
pub fn nines(q: f64, count: u64) -> f64 {
    let floor = 0.5 / count.max(1) as f64;
    -(1.0 - q).max(floor).log10()
}

/// Axis label of a "nines" position: 0 → 0%, 1 → 90%, 2 → 99%, 3 → 99.9%.
pub fn percentile_label(x: f64) -> String {
    let p = 100.0 * (1.0 - 10f64.powf(-x));
    let digits = (x - 2.0).ceil().clamp(0.0, 6.0) as usize;
    format!("{p:.digits$}%")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nines_axis() {
        assert_eq!(nines(0.0, 10), 0.0);
        assert!((nines(0.99, 1000) - 2.0).abs() < 1e-12);
        assert!((nines(1.0, 1000) - 2000f64.log10()).abs() < 1e-12);
        assert_eq!(axis_label(&100.0), "100");
        assert_eq!(axis_label(&-4.0), "-4");
        assert_eq!(axis_label(&0.5), "0.5");
        assert_eq!(axis_label(&(0.1 + 0.2)), "0.3");
        assert_eq!(percentile_label(0.0), "0%");
        assert_eq!(percentile_label(1.0), "90%");
        assert_eq!(percentile_label(2.0), "99%");
        assert_eq!(percentile_label(3.0), "99.9%");
    }
}
