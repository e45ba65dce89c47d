//! SVG plots of a run, from recorded data only (also used by the offline simulator), as
//! figures of [`crate::chart`]:
//!
//! - [`plot_trajectory`]: y and y_r against t, and u against t below (like the paper's
//!   Fig 3);
//! - [`plot_latency`]: latency distributions as percentile curves (HDR style, x in "nines")
//!   and as normalized histograms.
//!
//! Legends go under their axes ([`crate::chart::legend`]), never over the data; colours
//! come from [`crate::chart::palette`].

use crate::chart::thin::thin;
use crate::chart::ticks::nines;
use crate::chart::{Axis, Curve, Figure, Frame, Panel, Split, Style, Ticks};
use crate::chart::{log_bounds, padded_range};
use hil_common::histogram::{Bin, LatencyHistogram, Unit};
use hil_common::trajectory::TrajectoryRow;
use std::path::Path;

pub use crate::chart::{PlotError, SIZE};

/// Palette index of y ([`crate::chart::palette::BLUE`]).
const BLUE: usize = 0;
/// Palette index of y_r ([`crate::chart::palette::RED`]).
const RED: usize = 1;
/// Palette index of u ([`crate::chart::palette::GREEN`]).
const GREEN: usize = 2;

/// Draw `trajectory.svg`: y(k) and y_r(k) against t (top), u(k) against t (bottom), each
/// with its legend under its axes.
///
/// `rows` in order of k (empty gives empty axes); `title` heads the figure.
pub fn plot_trajectory(rows: &[TrajectoryRow], path: &Path, title: &str) -> Result<(), PlotError> {
    let (t0, t1) = match (rows.first(), rows.last()) {
        (Some(a), Some(b)) if b.t > a.t => (a.t, b.t),
        (Some(a), _) => (a.t, a.t + 1.0),
        _ => (0.0, 1.0),
    };
    let axis = |r: std::ops::Range<f64>| Axis::Linear(r.start, r.end);
    // A long run keeps, per pixel column, the points that column shows (`chart::thin`):
    // the same picture, without a million points in the curves and the SVG.
    let curve = |label: &str, color, value: fn(&TrajectoryRow) -> f64| {
        let points = thin(
            rows.iter().map(|r| (r.t, value(r))),
            (t0, t1),
            SIZE.0 as usize,
        );
        Curve::new(label, points, Style::Line, color)
    };
    let panels = [
        Panel {
            caption: "output".into(),
            x_desc: "t (s)".into(),
            y_desc: "y".into(),
            curves: vec![
                curve("y_r (reference)", RED, |r| r.y_r).with_width(1),
                curve("y (output)", BLUE, |r| r.y),
            ],
            x_axis: Axis::Linear(t0, t1),
            y_axis: axis(padded_range(rows.iter().flat_map(|r| [r.y, r.y_r]))),
            ..Panel::default()
        },
        Panel {
            caption: "control".into(),
            x_desc: "t (s)".into(),
            y_desc: "u".into(),
            curves: vec![curve("u (control)", GREEN, |r| r.u)],
            x_axis: Axis::Linear(t0, t1),
            y_axis: axis(padded_range(rows.iter().map(|r| r.u))),
            ..Panel::default()
        },
    ];
    Figure {
        title: Some((title, 22)),
        size: SIZE,
        frame: Frame::RUN,
        split: Split::First((SIZE.1 - 40) * 3 / 5),
        panels: &panels,
    }
    .write(path)
}

/// One latency distribution to plot.
#[derive(Debug, Clone, PartialEq)]
pub struct LatencySeries {
    /// Legend text.
    pub label: String,
    /// Unit of the values.
    pub unit: Unit,
    /// Number of values behind the curve.
    pub count: u64,
    /// `(quantile, value)` from the first to the last recorded value.
    pub curve: Vec<(f64, f64)>,
    /// Log-spaced bins from the smallest to the largest value.
    pub bins: Vec<Bin>,
}

impl LatencySeries {
    /// From a histogram: its percentile curve and `bins` log-spaced bins, in `unit`.
    pub fn from_histogram(label: &str, h: &LatencyHistogram, unit: Unit, bins: usize) -> Self {
        Self {
            label: label.to_string(),
            unit,
            count: h.count(),
            curve: h.percentile_curve(unit, 5),
            bins: h.log_bins(unit, bins),
        }
    }

    /// Density per decade of a bin (fraction of values / decades spanned by the bin), so
    /// that series binned over different ranges compare: the area under each outline (in
    /// decades) is 1.
    fn density(&self, b: &Bin) -> f64 {
        b.count as f64 / self.count.max(1) as f64 / (b.hi / b.lo).log10().max(f64::MIN_POSITIVE)
    }

    /// The histogram as a step outline: up at each bin's lower edge, across, down at its
    /// upper edge.
    fn outline(&self) -> Vec<(f64, f64)> {
        let mut pts = Vec::with_capacity(self.bins.len() * 2 + 2);
        if let Some(first) = self.bins.first() {
            pts.push((first.lo, 0.0));
        }
        for b in &self.bins {
            pts.push((b.lo, self.density(b)));
            pts.push((b.hi, self.density(b)));
        }
        if let Some(last) = self.bins.last() {
            pts.push((last.hi, 0.0));
        }
        pts
    }
}

/// The frame of `latency.svg`: wider y labels, room on the right for the last percentile.
const LATENCY_FRAME: Frame = Frame {
    margin_right_px: Some(48),
    y_label_px: 70,
    ..Frame::RUN
};

/// Draw `latency.svg`: percentile curves of every series (top, the legend under their
/// axes) and their histograms as densities, fraction of values per decade (bottom, same
/// colours); both latency axes are logarithmic. Series without values are listed in the
/// legend as "no data".
pub fn plot_latency(series: &[LatencySeries], path: &Path, title: &str) -> Result<(), PlotError> {
    let unit = series.first().map_or(Unit::Us, |s| s.unit);
    let max_nines = series
        .iter()
        .filter(|s| s.count > 0)
        .map(|s| nines(1.0, s.count))
        .fold(1.0, f64::max)
        .ceil();
    // Log scale: tails are often orders of magnitude above the median.
    let (v_lo, v_hi) = log_bounds(series.iter().flat_map(|s| s.curve.iter().map(|p| p.1)));
    let percentiles = series
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let label = if s.count == 0 {
                format!("{} (no data)", s.label)
            } else {
                format!("{} (n = {})", s.label, s.count)
            };
            let points = s.curve.iter();
            let points = points.map(|&(q, v)| (nines(q, s.count), v.max(v_lo)));
            Curve::new(label, points.collect(), Style::Line, i)
        })
        .collect();
    let (x_lo, x_hi) = log_bounds(
        series
            .iter()
            .flat_map(|s| s.bins.iter().flat_map(|b| [b.lo, b.hi])),
    );
    let f_max = series
        .iter()
        .flat_map(|s| s.bins.iter().map(move |b| s.density(b)))
        .fold(0.0, f64::max);
    let histograms = series
        .iter()
        .enumerate()
        .map(|(i, s)| Curve::new(&s.label, s.outline(), Style::Line, i))
        .collect();
    let latency = format!("latency ({})", unit.symbol());
    let panels = [
        Panel {
            caption: "percentiles".into(),
            x_desc: "percentile".into(),
            y_desc: latency.clone(),
            curves: percentiles,
            x_axis: Axis::Linear(0.0, max_nines),
            y_axis: Axis::Log(v_lo, v_hi),
            x_ticks: Ticks::Nines(max_nines as usize + 1),
            ..Panel::default()
        },
        Panel {
            caption: "histogram (log scale)".into(),
            x_desc: latency,
            y_desc: "fraction of values per decade".into(),
            curves: histograms,
            x_axis: Axis::Log(x_lo, x_hi),
            y_axis: Axis::Linear(0.0, (f_max * 1.1).max(1e-6)),
            legend: false,
            ..Panel::default()
        },
    ];
    Figure {
        title: Some((title, 22)),
        size: SIZE,
        frame: LATENCY_FRAME,
        split: Split::First((SIZE.1 - 40) / 2),
        panels: &panels,
    }
    .write(path)
}
#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn tmp(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("hil-monitor-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir.join(name)
    }

    #[test]
    fn trajectory_svg_has_curves_and_labels() {
        let rows: Vec<TrajectoryRow> = (0..200)
            .map(|k| {
                let t = k as f64 * 0.3;
                TrajectoryRow {
                    t,
                    y_r: if k < 100 { 1.0 } else { 3.0 },
                    y: (t / 5.0).sin(),
                    u: (t / 7.0).cos(),
                    du: 0.0,
                }
            })
            .collect();
        let p = tmp("trajectory.svg");
        plot_trajectory(&rows, &p, "fig3: UHPC").unwrap();
        let svg = std::fs::read_to_string(&p).unwrap();
        assert!(svg.contains("<svg"));
        assert!(svg.matches("<polyline").count() >= 3, "three curves");
        assert!(svg.contains("fig3: UHPC") && svg.contains("t (s)"));
        assert!(svg.contains("y_r (reference)"));
        assert!(svg.len() > 10_000, "{} bytes", svg.len());
    }

    #[test]
    fn empty_and_flat_trajectories_still_draw() {
        let p = tmp("empty.svg");
        plot_trajectory(&[], &p, "nothing").unwrap();
        assert!(std::fs::read_to_string(&p).unwrap().contains("<svg"));
        let flat = [TrajectoryRow {
            t: 0.0,
            y_r: 1.0,
            y: 1.0,
            u: f64::NAN,
            du: 0.0,
        }];
        plot_trajectory(&flat, &p, "flat").unwrap();
        assert!(std::fs::read_to_string(&p).unwrap().contains("<svg"));
    }

    #[test]
    fn latency_svg_has_both_distributions() {
        let mut a = LatencyHistogram::default();
        let mut b = LatencyHistogram::default();
        for i in 0..1000u64 {
            a.record(20_000 + (i * 37) % 15_000);
            b.record(50_000 + (i * 53) % 30_000);
        }
        let series = [
            LatencySeries::from_histogram("sensor to command", &a, Unit::Us, 40),
            LatencySeries::from_histogram("tick lateness", &b, Unit::Us, 40),
            LatencySeries::from_histogram("empty", &LatencyHistogram::default(), Unit::Us, 40),
        ];
        let p = tmp("latency.svg");
        plot_latency(&series, &p, "latency").unwrap();
        let svg = std::fs::read_to_string(&p).unwrap();
        assert!(svg.contains("<svg"));
        assert!(
            svg.matches("<polyline").count() >= 4,
            "two curves, two histograms"
        );
        assert!(svg.contains("sensor to command (n = 1000)"));
        assert!(svg.contains("empty (no data)"));
        assert!(svg.contains("99%") && svg.contains("µs"));
    }
}
