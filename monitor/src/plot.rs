//! SVG plots of a run, from recorded data only (also used by the offline simulator).
//!
//! - [`plot_trajectory`]: y and y_r against t, and u against t below (like the paper's
//!   Fig 3);
//! - [`plot_latency`]: latency distributions as percentile curves (HDR style, x in "nines")
//!   and as normalized histograms.
//!
//! Legends go under their axes ([`crate::legend`]), never over the data; colours come from
//! [`crate::palette`].
//!
//! Text goes into the SVG as `<text>` elements; plotters built without its `ttf`/`ab_glyph`
//! features only estimates label widths, so no font file or fontconfig is needed.

use crate::legend::{self, Entry, Mark};
use crate::palette;
use hil_common::histogram::{Bin, LatencyHistogram, Unit};
use hil_common::trajectory::TrajectoryRow;
use plotters::prelude::*;
use std::error::Error;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// Size of every plot without its legends, pixels (each legend strip adds its height).
pub const SIZE: (u32, u32) = (1000, 720);

/// A plot that could not be drawn or written.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {message}")]
pub struct PlotError {
    /// The SVG file.
    pub path: PathBuf,
    /// What plotters or the OS said.
    pub message: String,
    /// The OS error, when writing the file failed (a full disk, a removed directory).
    pub os_error: Option<std::io::Error>,
}

/// Draw into memory with `draw`, then write the SVG to `path` in one go (so that a failed
/// write is an OS error the caller can tell apart, e.g. a full disk).
fn render(
    path: &Path,
    draw: impl FnOnce(&mut String) -> Result<(), Box<dyn Error>>,
) -> Result<(), PlotError> {
    let mut svg = String::new();
    draw(&mut svg).map_err(|e| PlotError {
        path: path.to_path_buf(),
        message: e.to_string(),
        os_error: None,
    })?;
    std::fs::write(path, svg).map_err(|e| PlotError {
        path: path.to_path_buf(),
        message: e.to_string(),
        os_error: Some(e),
    })
}

/// Smallest and largest finite value, padded by 5 % (a flat or empty series gets ±1).
fn padded_range(values: impl Iterator<Item = f64>) -> Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return 0.0..1.0;
    }
    let pad = if hi > lo {
        (hi - lo) * 0.05
    } else {
        lo.abs().max(1.0) * 0.1
    };
    (lo - pad)..(hi + pad)
}

/// Bounds of a log axis over positive `values`: a factor 1.25 beyond the smallest and the
/// largest (values <= 0 are drawn at the lower bound; no values gives 1..10).
fn log_bounds(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !lo.is_finite() {
        return (1.0, 10.0);
    }
    (lo / 1.25, hi * 1.25)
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

/// Points of a series with non-finite values left out.
fn finite(points: impl Iterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    points
        .filter(|(x, y)| x.is_finite() && y.is_finite())
        .collect()
}

/// Left edge of a chart's plot within its area, px: the margin and the y label area (the
/// legend under it starts there).
const PLOT_LEFT_PX: u32 = 12 + 64;

/// Draw `trajectory.svg`: y(k) and y_r(k) against t (top), u(k) against t (bottom), each
/// with its legend under its axes.
///
/// `rows` in order of k (empty gives empty axes); `title` heads the figure.
pub fn plot_trajectory(rows: &[TrajectoryRow], path: &Path, title: &str) -> Result<(), PlotError> {
    render(path, |svg| draw_trajectory(rows, svg, title))
}

fn draw_trajectory(
    rows: &[TrajectoryRow],
    svg: &mut String,
    title: &str,
) -> Result<(), Box<dyn Error>> {
    let out_legend = [
        Entry::new("y_r (reference)", palette::RED, Mark::Line),
        Entry::new("y (output)", palette::BLUE, Mark::Line),
    ];
    let in_legend = [Entry::new("u (control)", palette::GREEN, Mark::Line)];
    let strip = |e: &[Entry]| legend::layout(e, SIZE.0 - PLOT_LEFT_PX).2;
    let (out_strip, in_strip) = (strip(&out_legend), strip(&in_legend));
    let root =
        SVGBackend::with_string(svg, (SIZE.0, SIZE.1 + out_strip + in_strip)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let (top, bottom) = root.split_vertically((SIZE.1 - 40) * 3 / 5 + out_strip);
    let (top, top_legend) = legend::split(&top, &out_legend, PLOT_LEFT_PX);
    let (bottom, bottom_legend) = legend::split(&bottom, &in_legend, PLOT_LEFT_PX);

    let t_range = match (rows.first(), rows.last()) {
        (Some(a), Some(b)) if b.t > a.t => a.t..b.t,
        (Some(a), _) => a.t..a.t + 1.0,
        _ => 0.0..1.0,
    };

    let y_range = padded_range(rows.iter().flat_map(|r| [r.y, r.y_r]));
    let mut out = ChartBuilder::on(&top)
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .caption("output", ("sans-serif", 16))
        .build_cartesian_2d(t_range.clone(), y_range)?;
    out.configure_mesh()
        .x_desc("t (s)")
        .y_desc("y")
        .x_label_formatter(&axis_label)
        .y_label_formatter(&axis_label)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    out.draw_series(LineSeries::new(
        finite(rows.iter().map(|r| (r.t, r.y_r))),
        palette::RED.stroke_width(1),
    ))?;
    out.draw_series(LineSeries::new(
        finite(rows.iter().map(|r| (r.t, r.y))),
        palette::BLUE.stroke_width(2),
    ))?;
    legend::draw(&top_legend, &out_legend)?;

    let u_range = padded_range(rows.iter().map(|r| r.u));
    let mut inp = ChartBuilder::on(&bottom)
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .caption("control", ("sans-serif", 16))
        .build_cartesian_2d(t_range, u_range)?;
    inp.configure_mesh()
        .x_desc("t (s)")
        .y_desc("u")
        .x_label_formatter(&axis_label)
        .y_label_formatter(&axis_label)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    inp.draw_series(LineSeries::new(
        finite(rows.iter().map(|r| (r.t, r.u))),
        palette::GREEN.stroke_width(2),
    ))?;
    legend::draw(&bottom_legend, &in_legend)?;
    root.present()?;
    Ok(())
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
}

/// x of a quantile on a "nines" axis: −log10(1 − q), the last point (q = 1) placed at
/// log10(2·count).
fn nines(q: f64, count: u64) -> f64 {
    let floor = 0.5 / count.max(1) as f64;
    -(1.0 - q).max(floor).log10()
}

/// Axis label of a "nines" position: 0 → 0%, 1 → 90%, 2 → 99%, 3 → 99.9%.
fn percentile_label(x: f64) -> String {
    let p = 100.0 * (1.0 - 10f64.powf(-x));
    let digits = (x - 2.0).ceil().clamp(0.0, 6.0) as usize;
    format!("{p:.digits$}%")
}

/// Draw `latency.svg`: percentile curves of every series (top, the legend under their
/// axes) and their histograms as densities, fraction of values per decade (bottom, same
/// colours); both latency axes are logarithmic. Series without values are listed in the
/// legend as "no data".
pub fn plot_latency(series: &[LatencySeries], path: &Path, title: &str) -> Result<(), PlotError> {
    render(path, |svg| draw_latency(series, svg, title))
}

fn draw_latency(
    series: &[LatencySeries],
    svg: &mut String,
    title: &str,
) -> Result<(), Box<dyn Error>> {
    let color = |i: usize| palette::PALETTE[i % palette::PALETTE.len()];
    let entries: Vec<Entry> = series
        .iter()
        .enumerate()
        .map(|(i, s)| {
            let label = if s.count == 0 {
                format!("{} (no data)", s.label)
            } else {
                format!("{} (n = {})", s.label, s.count)
            };
            Entry::new(label, color(i), Mark::Line)
        })
        .collect();
    let strip = legend::layout(&entries, SIZE.0 - PLOT_LEFT_PX).2;
    let root = SVGBackend::with_string(svg, (SIZE.0, SIZE.1 + strip)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let (top, bottom) = root.split_vertically((SIZE.1 - 40) / 2 + strip);
    let (top, top_legend) = legend::split(&top, &entries, PLOT_LEFT_PX + 6);
    let unit = series.first().map_or(Unit::Us, |s| s.unit);

    let max_nines = series
        .iter()
        .filter(|s| s.count > 0)
        .map(|s| nines(1.0, s.count))
        .fold(1.0, f64::max)
        .ceil();
    // Log scale: tails are often orders of magnitude above the median.
    let (v_lo, v_hi) = log_bounds(series.iter().flat_map(|s| s.curve.iter().map(|p| p.1)));
    let mut pc = ChartBuilder::on(&top)
        .margin(12)
        .margin_right(48)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .caption("percentiles", ("sans-serif", 16))
        .build_cartesian_2d(0.0..max_nines, (v_lo..v_hi).log_scale())?;
    pc.configure_mesh()
        .x_desc("percentile")
        .y_desc(format!("latency ({})", unit.symbol()))
        .x_labels(max_nines as usize + 1)
        .x_label_formatter(&|x| percentile_label(*x))
        .y_label_formatter(&axis_label)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    for (i, s) in series.iter().enumerate() {
        pc.draw_series(LineSeries::new(
            finite(
                s.curve
                    .iter()
                    .map(|&(q, v)| (nines(q, s.count), v.max(v_lo))),
            ),
            color(i).stroke_width(2),
        ))?;
    }
    legend::draw(&top_legend, &entries)?;

    let (x_lo, x_hi) = log_bounds(
        series
            .iter()
            .flat_map(|s| s.bins.iter().flat_map(|b| [b.lo, b.hi])),
    );
    // Density per decade (fraction of values / decades spanned by the bin), so that series
    // binned over different ranges compare: the area under each outline (in decades) is 1.
    let frac = |s: &LatencySeries, b: &Bin| {
        b.count as f64 / s.count.max(1) as f64 / (b.hi / b.lo).log10().max(f64::MIN_POSITIVE)
    };
    let f_max = series
        .iter()
        .flat_map(|s| s.bins.iter().map(move |b| frac(s, b)))
        .fold(0.0, f64::max);
    let mut hc = ChartBuilder::on(&bottom)
        .margin(12)
        .margin_right(48)
        .x_label_area_size(36)
        .y_label_area_size(70)
        .caption("histogram (log scale)", ("sans-serif", 16))
        .build_cartesian_2d((x_lo..x_hi).log_scale(), 0.0..(f_max * 1.1).max(1e-6))?;
    hc.configure_mesh()
        .x_desc(format!("latency ({})", unit.symbol()))
        .y_desc("fraction of values per decade")
        .x_label_formatter(&axis_label)
        .y_label_formatter(&axis_label)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    for (i, s) in series.iter().enumerate() {
        // A step outline: up at each bin's lower edge, across, down at its upper edge.
        let mut pts = Vec::with_capacity(s.bins.len() * 2 + 2);
        if let Some(first) = s.bins.first() {
            pts.push((first.lo, 0.0));
        }
        for b in &s.bins {
            pts.push((b.lo, frac(s, b)));
            pts.push((b.hi, frac(s, b)));
        }
        if let Some(last) = s.bins.last() {
            pts.push((last.hi, 0.0));
        }
        hc.draw_series(LineSeries::new(
            finite(pts.into_iter()),
            color(i).stroke_width(2),
        ))?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
