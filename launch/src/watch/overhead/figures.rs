//! The figures of `hil bench watch`: one run's latencies from its `report.json`, and the
//! comparison of the runs with watchers against those without (pure, tested).

use serde::Serialize;

/// Whether a run had watchers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// No `hil top`, no metrics endpoint.
    Without,
    /// A `hil top` on a pty for the whole run and a 1 Hz scrape of the metrics endpoint.
    With,
}

impl Kind {
    /// `without` or `with`.
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::Without => "without",
            Kind::With => "with",
        }
    }
}

/// The runs in order: pair i is (without, with) for even i and (with, without) for odd i
/// (ABBA), so that a load that rises or falls over the bench falls on both kinds alike.
pub fn order(pairs: u32) -> Vec<Kind> {
    (0..pairs)
        .flat_map(|i| {
            if i % 2 == 0 {
                [Kind::Without, Kind::With]
            } else {
                [Kind::With, Kind::Without]
            }
        })
        .collect()
}

/// What one run's `report.json` says, µs and counts.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RunFigures {
    /// `latency.sensor_to_command_us.p50`.
    pub s2c_p50_us: f64,
    /// `latency.sensor_to_command_us.p99`.
    pub s2c_p99_us: f64,
    /// `latency.tick_lateness_us.p50`.
    pub lateness_p50_us: f64,
    /// `latency.tick_lateness_us.p99`.
    pub lateness_p99_us: f64,
    /// `samples`.
    pub samples: u64,
    /// `lost_samples`.
    pub lost_samples: u64,
    /// `deadline_misses`.
    pub deadline_misses: u64,
}

/// A `report.json` without a field this bench reads.
#[derive(Debug, thiserror::Error)]
#[error("report.json: field `{0}` is missing or not a number")]
pub struct MissingField(pub &'static str);

impl RunFigures {
    /// The figures of a parsed `report.json`.
    pub fn from_report(r: &serde_json::Value) -> Result<Self, MissingField> {
        let f = |ptr: &'static str| {
            r.pointer(ptr)
                .and_then(|v| v.as_f64())
                .ok_or(MissingField(ptr))
        };
        let u = |ptr: &'static str| {
            r.pointer(ptr)
                .and_then(|v| v.as_u64())
                .ok_or(MissingField(ptr))
        };
        Ok(Self {
            s2c_p50_us: f("/latency/sensor_to_command_us/p50")?,
            s2c_p99_us: f("/latency/sensor_to_command_us/p99")?,
            lateness_p50_us: f("/latency/tick_lateness_us/p50")?,
            lateness_p99_us: f("/latency/tick_lateness_us/p99")?,
            samples: u("/samples")?,
            lost_samples: u("/lost_samples")?,
            deadline_misses: u("/deadline_misses")?,
        })
    }

    /// The four compared figures, in [`FIGURES`] order.
    pub fn compared(&self) -> [f64; 4] {
        [
            self.s2c_p50_us,
            self.s2c_p99_us,
            self.lateness_p50_us,
            self.lateness_p99_us,
        ]
    }
}

/// Names of the compared figures.
pub const FIGURES: [&str; 4] = [
    "sensor→command p50",
    "sensor→command p99",
    "tick lateness p50",
    "tick lateness p99",
];

/// The median of `v` (the mean of the two middle values for an even count); NaN if empty.
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    match s.len() {
        0 => f64::NAN,
        n if n % 2 == 1 => s[n / 2],
        n => (s[n / 2 - 1] + s[n / 2]) / 2.0,
    }
}

/// One figure compared over the runs, µs.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Comparison {
    /// Which figure ([`FIGURES`]).
    pub figure: &'static str,
    /// Median over the runs without watchers.
    pub without_median: f64,
    /// Smallest and largest value without watchers.
    pub without_range: (f64, f64),
    /// Median over the runs with watchers.
    pub with_median: f64,
    /// Smallest and largest value with watchers.
    pub with_range: (f64, f64),
    /// `with_median - without_median`.
    pub difference: f64,
    /// Run-to-run spread without watchers: largest minus smallest.
    pub noise: f64,
    /// `|difference| <= noise`: no difference beyond run-to-run noise.
    pub within_noise: bool,
    /// Runs without watchers (with fewer than 2 there is no spread to judge by).
    pub without_runs: usize,
}

fn range(v: &[f64]) -> (f64, f64) {
    let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = v.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (lo, hi)
}

/// Every figure of the runs `with` watchers against those `without`.
pub fn compare(without: &[RunFigures], with: &[RunFigures]) -> Vec<Comparison> {
    (0..FIGURES.len())
        .map(|i| {
            let wo: Vec<f64> = without.iter().map(|r| r.compared()[i]).collect();
            let wi: Vec<f64> = with.iter().map(|r| r.compared()[i]).collect();
            let (without_median, with_median) = (median(&wo), median(&wi));
            let without_range = range(&wo);
            let noise = without_range.1 - without_range.0;
            let difference = with_median - without_median;
            Comparison {
                figure: FIGURES[i],
                without_median,
                without_range,
                with_median,
                with_range: range(&wi),
                difference,
                noise,
                within_noise: difference.abs() <= noise,
                without_runs: wo.len(),
            }
        })
        .collect()
}

/// The comparison as a text table, µs.
pub fn table(rows: &[Comparison]) -> String {
    let mut s = format!(
        "{:<20} {:>24} {:>24} {:>11} {:>11}  verdict\n",
        "µs", "without: median (range)", "with: median (range)", "difference", "noise"
    );
    for r in rows {
        let cell = |m: f64, (lo, hi): (f64, f64)| format!("{m:.1} ({lo:.1}–{hi:.1})");
        s += &format!(
            "{:<20} {:>24} {:>24} {:>+11.1} {:>11.1}  {}\n",
            r.figure,
            cell(r.without_median, r.without_range),
            cell(r.with_median, r.with_range),
            r.difference,
            r.noise,
            if r.without_runs < 2 {
                "no spread (one run without)"
            } else if r.within_noise {
                "within noise"
            } else if r.difference > 0.0 {
                "higher with watchers, beyond noise"
            } else {
                "lower with watchers, beyond noise"
            }
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(s2c_p50: f64, s2c_p99: f64) -> RunFigures {
        RunFigures {
            s2c_p50_us: s2c_p50,
            s2c_p99_us: s2c_p99,
            lateness_p50_us: 100.0,
            lateness_p99_us: 300.0,
            samples: 1000,
            lost_samples: 0,
            deadline_misses: 1,
        }
    }

    #[test]
    fn the_runs_alternate_abba() {
        use Kind::*;
        assert_eq!(order(3), [Without, With, With, Without, Without, With]);
        assert_eq!(order(0), []);
    }

    #[test]
    fn medians_ranges_and_the_verdict() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&[]).is_nan());
        let without = [run(100.0, 300.0), run(110.0, 500.0), run(105.0, 400.0)];
        let with = [run(108.0, 420.0), run(130.0, 900.0), run(109.0, 410.0)];
        let c = compare(&without, &with);
        assert_eq!(c.len(), 4);
        assert_eq!(c[0].figure, "sensor→command p50");
        assert_eq!(c[0].without_median, 105.0);
        assert_eq!(c[0].without_range, (100.0, 110.0));
        assert_eq!(c[0].with_median, 109.0);
        assert_eq!(c[0].difference, 4.0);
        assert_eq!(c[0].noise, 10.0);
        assert!(c[0].within_noise);
        assert_eq!(c[1].difference, 20.0);
        assert_eq!(c[1].noise, 200.0);
        // Identical lateness: no difference, no noise, within.
        assert_eq!((c[2].difference, c[2].noise), (0.0, 0.0));
        assert!(c[2].within_noise);
        let beyond = compare(&without, &[run(140.0, 400.0)]);
        assert!(!beyond[0].within_noise);
        let t = table(&c);
        assert!(
            t.contains("105.0 (100.0–110.0)") && t.contains("+4.0"),
            "{t}"
        );
    }

    #[test]
    fn figures_come_from_the_report_and_a_missing_one_is_named() {
        let r = serde_json::json!({
            "samples": 1000, "lost_samples": 0, "deadline_misses": 2,
            "latency": {
                "sensor_to_command_us": {"p50": 86.5, "p99": 296.7},
                "tick_lateness_us": {"p50": 70.0, "p99": 250.0}
            }
        });
        let f = RunFigures::from_report(&r).unwrap();
        assert_eq!(f.compared(), [86.5, 296.7, 70.0, 250.0]);
        assert_eq!((f.samples, f.deadline_misses), (1000, 2));
        let e = RunFigures::from_report(&serde_json::json!({"samples": 3})).unwrap_err();
        assert!(
            e.to_string().contains("/latency/sensor_to_command_us/p50"),
            "{e}"
        );
    }
}
