//! SVG figures of `hil paper` made of named curves: stacked panels sharing nothing but the
//! title, each with its own axes, series and legend (the frequency responses of Fig 6, the
//! overlaid trajectories of Figs 7-11, the static curve, the identification fit).
//!
//! Each panel's legend is a strip under its axes ([`hil_monitor::legend`]), never over the
//! data; the figure grows by the strips' heights. Every curve's label is written into the
//! SVG as a `<text>` element of the legend, so a reader (and the tests) find the series by
//! name. A panel may fix its y axis ([`Panel::y_bounds`]): the parts of a curve beyond it
//! are cut at the axis, and its legend says how far the curve goes.

use std::ops::Range;

use hil_monitor::legend::{self, Entry, Mark};
use hil_monitor::plot::{SIZE, axis_label};
use plotters::prelude::*;

/// How a curve is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A solid line.
    Line,
    /// A dashed line (a secondary quantity, e.g. the paper's convention).
    Dashed,
    /// Filled circles at the points (peaks, operating points).
    Marker,
}

/// One named series of a panel.
#[derive(Debug, Clone, PartialEq)]
pub struct Curve {
    /// Legend text.
    pub label: String,
    /// (x, y) in the panel's units; non-finite points are left out.
    pub points: Vec<(f64, f64)>,
    /// Line, dashed or markers.
    pub style: Style,
    /// Index into the palette (curves of the same law share a colour across panels).
    pub color: usize,
}

impl Curve {
    /// A curve from its parts.
    pub fn new(
        label: impl Into<String>,
        points: Vec<(f64, f64)>,
        style: Style,
        color: usize,
    ) -> Self {
        Self {
            label: label.into(),
            points,
            style,
            color,
        }
    }
}

/// One panel: axes, captions and curves.
#[derive(Debug, Clone, PartialEq)]
pub struct Panel {
    /// Caption above the axes.
    pub caption: String,
    /// x axis description (with its unit).
    pub x_desc: String,
    /// y axis description (with its unit).
    pub y_desc: String,
    /// The curves, drawn in order (later ones on top).
    pub curves: Vec<Curve>,
    /// The y axis, units of y: `None` spans every curve; `Some((lo, hi))` cuts the curves
    /// at lo and hi (a diverging run that would flatten all the others).
    pub y_bounds: Option<(f64, f64)>,
}

/// A figure that could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw the figure \"{title}\": {message}")]
pub struct DrawError {
    /// The figure's title.
    pub title: String,
    /// What plotters said.
    pub message: String,
}

/// The colours, by [`Curve::color`] (wrapping): the project's palette.
pub use hil_monitor::palette::PALETTE;

/// Left edge of a panel's plot within its area, px: the margin and the y label area (the
/// legend under it starts there).
const PLOT_LEFT_PX: u32 = 12 + 64;

/// The parts of the polyline `points` with y within `lo..=hi`: cut where it leaves the band
/// (the crossing interpolated), a new part where it comes back.
pub fn clip(points: &[(f64, f64)], lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let inside = |y: f64| (lo..=hi).contains(&y);
    let mut parts: Vec<Vec<(f64, f64)>> = Vec::new();
    if let [only] = points {
        if inside(only.1) {
            parts.push(vec![*only]);
        }
        return parts;
    }
    // Whether the last part ends at the start of the next segment.
    let mut open = false;
    for w in points.windows(2) {
        let ((x0, y0), (x1, y1)) = (w[0], w[1]);
        let dy = y1 - y0;
        let (t0, t1) = if dy == 0.0 {
            if inside(y0) { (0.0, 1.0) } else { (1.0, 0.0) }
        } else {
            let (ta, tb) = ((lo - y0) / dy, (hi - y0) / dy);
            (ta.min(tb).max(0.0), ta.max(tb).min(1.0))
        };
        if t0 > t1 {
            open = false;
            continue;
        }
        let at = |t: f64| (x0 + t * (x1 - x0), (y0 + t * dy).clamp(lo, hi));
        match parts.last_mut() {
            Some(part) if open && t0 == 0.0 => part.push(at(t1)),
            _ => parts.push(vec![at(t0), at(t1)]),
        }
        open = t1 == 1.0;
    }
    parts
}

/// The legend entry of a curve: its label, and how far it goes beyond `bounds` when it
/// does.
fn entry(c: &Curve, bounds: Option<(f64, f64)>) -> Entry {
    let color = PALETTE[c.color % PALETTE.len()];
    let mark = match c.style {
        Style::Line => Mark::Line,
        Style::Dashed => Mark::Dashed,
        Style::Marker => Mark::Dot,
    };
    let ys = || c.points.iter().map(|p| p.1).filter(|y| y.is_finite());
    let (min, max) = (
        ys().fold(f64::INFINITY, f64::min),
        ys().fold(f64::NEG_INFINITY, f64::max),
    );
    let label = match bounds {
        Some((lo, hi)) if min < lo || max > hi => format!(
            "{}, cut at the axis (spans {} to {})",
            c.label,
            axis_label(&((min * 10.0).round() / 10.0)),
            axis_label(&((max * 10.0).round() / 10.0))
        ),
        _ => c.label.clone(),
    };
    Entry::new(label, color, mark)
}

/// Smallest and largest finite value, padded by 5 % (a flat or empty series gets ±10 %, or
/// 0..1).
fn padded(values: impl Iterator<Item = f64>) -> Range<f64> {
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

/// The figure as an SVG document: `title` on top, the panels stacked with equal heights.
pub fn draw(title: &str, panels: &[Panel]) -> Result<String, DrawError> {
    let mut svg = String::new();
    draw_into(&mut svg, title, panels).map_err(|e| DrawError {
        title: title.to_string(),
        message: e.to_string(),
    })?;
    Ok(svg)
}

fn draw_into(
    svg: &mut String,
    title: &str,
    panels: &[Panel],
) -> Result<(), Box<dyn std::error::Error>> {
    let base = if panels.len() > 1 {
        SIZE.1
    } else {
        SIZE.1 * 2 / 3
    };
    let legends: Vec<Vec<Entry>> = panels
        .iter()
        .map(|p| p.curves.iter().map(|c| entry(c, p.y_bounds)).collect())
        .collect();
    let strips: Vec<u32> = legends
        .iter()
        .map(|l| legend::layout(l, SIZE.0 - PLOT_LEFT_PX).2)
        .collect();
    let height = base + strips.iter().sum::<u32>();
    let root = SVGBackend::with_string(svg, (SIZE.0, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    // Every panel the same height for its axes, plus its own legend strip.
    let axes = (root.dim_in_pixel().1 - strips.iter().sum::<u32>()) / panels.len().max(1) as u32;
    let mut breaks = Vec::new();
    let mut y = 0;
    for s in &strips {
        y += axes + s;
        breaks.push(y as i32);
    }
    breaks.pop();
    let areas = root.split_by_breakpoints([] as [i32; 0], breaks);
    for ((area, panel), entries) in areas.iter().zip(panels).zip(&legends) {
        let (area, strip) = legend::split(area, entries, PLOT_LEFT_PX);
        let pts = || panel.curves.iter().flat_map(|c| c.points.iter());
        let x = padded(pts().map(|p| p.0));
        let y = match panel.y_bounds {
            Some((lo, hi)) => lo..hi,
            None => padded(pts().map(|p| p.1)),
        };
        let (lo, hi) = (y.start, y.end);
        let mut chart = ChartBuilder::on(&area)
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(64)
            .caption(&panel.caption, ("sans-serif", 16))
            .build_cartesian_2d(x, y)?;
        chart
            .configure_mesh()
            .x_desc(panel.x_desc.as_str())
            .y_desc(panel.y_desc.as_str())
            .x_label_formatter(&axis_label)
            .y_label_formatter(&axis_label)
            .light_line_style(WHITE.mix(0.0))
            .draw()?;
        for c in &panel.curves {
            let color = PALETTE[c.color % PALETTE.len()];
            let points: Vec<(f64, f64)> = c
                .points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            match c.style {
                Style::Line => {
                    for part in clip(&points, lo, hi) {
                        chart.draw_series(LineSeries::new(part, color.stroke_width(2)))?;
                    }
                }
                Style::Dashed => {
                    for part in clip(&points, lo, hi) {
                        chart.draw_series(DashedLineSeries::new(
                            part,
                            6,
                            4,
                            color.stroke_width(1),
                        ))?;
                    }
                }
                Style::Marker => {
                    chart.draw_series(
                        points
                            .into_iter()
                            .filter(|p| (lo..=hi).contains(&p.1))
                            .map(|p| Circle::new(p, 5, color.filled())),
                    )?;
                }
            }
        }
        legend::draw(&strip, entries)?;
    }
    root.present()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_curve_is_named_in_the_svg() {
        let panels = [
            Panel {
                caption: "top".into(),
                x_desc: "x".into(),
                y_desc: "y".into(),
                y_bounds: None,
                curves: vec![
                    Curve::new("a line", vec![(0.0, 1.0), (1.0, 2.0)], Style::Line, 0),
                    Curve::new(
                        "a dash",
                        vec![(0.0, 2.0), (1.0, f64::NAN)],
                        Style::Dashed,
                        1,
                    ),
                ],
            },
            Panel {
                caption: "bottom".into(),
                x_desc: "x".into(),
                y_desc: "y".into(),
                y_bounds: Some((0.0, 3.5)),
                curves: vec![
                    Curve::new("a peak", vec![(0.5, 3.0)], Style::Marker, 2),
                    Curve::new(
                        "a blow-up",
                        vec![(0.0, 1.0), (1.0, 40.0), (2.0, 1.0)],
                        Style::Line,
                        0,
                    ),
                ],
            },
        ];
        let svg = draw("title", &panels).unwrap();
        for s in ["a line", "a dash", "a peak", "title", "top", "bottom"] {
            assert!(svg.contains(s), "{s}");
        }
        assert!(svg.contains("<circle"), "the legend's dot");
        assert!(
            svg.contains("a blow-up, cut at the axis (spans 1 to 40)"),
            "a curve cut at the axis says so"
        );
        assert!(draw("empty", &[]).unwrap().contains("<svg"));
    }

    #[test]
    fn curves_are_cut_where_they_leave_the_axis() {
        let near = |a: &[Vec<(f64, f64)>], b: &[&[(f64, f64)]]| {
            a.len() == b.len()
                && a.iter().zip(b).all(|(p, q)| {
                    p.len() == q.len()
                        && p.iter()
                            .zip(q.iter())
                            .all(|(u, v)| (u.0 - v.0).abs() < 1e-12 && (u.1 - v.1).abs() < 1e-12)
                })
        };
        // Out at 2 -> 10, back at 10 -> 0: two parts, the crossings interpolated.
        let parts = clip(
            &[(0.0, 0.0), (1.0, 2.0), (2.0, 10.0), (3.0, 0.0)],
            -1.0,
            4.0,
        );
        assert!(
            near(
                &parts,
                &[
                    &[(0.0, 0.0), (1.0, 2.0), (1.25, 4.0)],
                    &[(2.6, 4.0), (3.0, 0.0)]
                ]
            ),
            "{parts:?}"
        );
        // Wholly inside: one part, the same points; wholly outside: none.
        let inside = [(0.0, 1.0), (1.0, 1.0), (2.0, -1.0)];
        assert_eq!(clip(&inside, -1.0, 1.0), vec![inside.to_vec()]);
        assert!(clip(&[(0.0, 5.0), (1.0, 6.0)], -1.0, 1.0).is_empty());
        assert_eq!(clip(&[(0.0, 0.5)], 0.0, 1.0), vec![vec![(0.0, 0.5)]]);
        // A segment through the whole band, from above to below.
        let through = clip(&[(0.0, 3.0), (1.0, -3.0)], -1.0, 1.0);
        assert!(
            near(&through, &[&[(1.0 / 3.0, 1.0), (2.0 / 3.0, -1.0)]]),
            "{through:?}"
        );
    }
}
