//! SVG figures of `hil paper` made of named curves: stacked panels sharing nothing but the
//! title, each with its own axes, series and legend (the frequency responses of Fig 6, the
//! overlaid trajectories of Figs 7-11, the static curve, the identification fit).
//!
//! Every curve's label is written into the SVG as a `<text>` element of the legend, so a
//! reader (and the tests) find the series by name.

use std::ops::Range;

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

/// The colours, by [`Curve::color`] (wrapping).
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 90, 200),
    RGBColor(220, 50, 32),
    RGBColor(0, 150, 70),
    RGBColor(150, 60, 170),
    RGBColor(230, 140, 0),
    RGBColor(0, 0, 0),
];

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
    let height = if panels.len() > 1 {
        SIZE.1
    } else {
        SIZE.1 * 2 / 3
    };
    let root = SVGBackend::with_string(svg, (SIZE.0, height)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    for (area, panel) in root
        .split_evenly((panels.len().max(1), 1))
        .iter()
        .zip(panels)
    {
        let pts = || panel.curves.iter().flat_map(|c| c.points.iter());
        let x = padded(pts().map(|p| p.0));
        let y = padded(pts().map(|p| p.1));
        let mut chart = ChartBuilder::on(area)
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
            let legend = move |(x, y): (i32, i32)| {
                PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
            };
            match c.style {
                Style::Line => chart
                    .draw_series(LineSeries::new(points, color.stroke_width(2)))?
                    .label(c.label.as_str())
                    .legend(legend),
                Style::Dashed => chart
                    .draw_series(DashedLineSeries::new(points, 6, 4, color.stroke_width(1)))?
                    .label(c.label.as_str())
                    .legend(legend),
                Style::Marker => chart
                    .draw_series(
                        points
                            .into_iter()
                            .map(|p| Circle::new(p, 5, color.filled())),
                    )?
                    .label(c.label.as_str())
                    .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled())),
            };
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()?;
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
                curves: vec![Curve::new("a peak", vec![(0.5, 3.0)], Style::Marker, 2)],
            },
        ];
        let svg = draw("title", &panels).unwrap();
        for s in ["a line", "a dash", "a peak", "title", "top", "bottom"] {
            assert!(svg.contains(s), "{s}");
        }
        assert!(svg.contains("<circle"), "the marker");
        assert!(draw("empty", &[]).unwrap().contains("<svg"));
    }
}
