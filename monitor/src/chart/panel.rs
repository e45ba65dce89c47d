//! One panel of a figure: a caption, two axes, curves, and the legend strip under them.

use std::error::Error;

use plotters::coord::Shift;
use plotters::coord::ranged1d::{AsRangedCoord, ValueFormatter};
use plotters::prelude::*;

use super::curve::{Curve, Style, clip};
use super::figure::Frame;
use super::legend::{self, Entry, Mark};
use super::palette::PALETTE;
use super::range::padded_range;
use super::ticks::{Ticks, axis_label, percentile_label};

/// The span and the scale of an axis, in the units of its data.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub enum Axis {
    /// Linear, over every finite value of the curves ([`padded_range`]).
    #[default]
    Padded,
    /// Linear, from the first value to the second.
    Linear(f64, f64),
    /// Logarithmic, from the first value to the second (both > 0).
    Log(f64, f64),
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
    /// The y axis, units of y: `None` spans [`Panel::y_axis`]; `Some((lo, hi))` cuts the
    /// curves at lo and hi (a diverging run that would flatten all the others), and their
    /// legend says how far they go.
    pub y_bounds: Option<(f64, f64)>,
    /// The x axis.
    pub x_axis: Axis,
    /// The y axis without [`Panel::y_bounds`].
    pub y_axis: Axis,
    /// The ticks of the x axis (the y axis's are [`Ticks::Numbers`]).
    pub x_ticks: Ticks,
    /// Whether the curves are named in a strip under the axes (a panel under another one
    /// with the same colours may leave it out).
    pub legend: bool,
}

impl Default for Panel {
    fn default() -> Self {
        Self {
            caption: String::new(),
            x_desc: String::new(),
            y_desc: String::new(),
            curves: Vec::new(),
            y_bounds: None,
            x_axis: Axis::Padded,
            y_axis: Axis::Padded,
            x_ticks: Ticks::Numbers,
            legend: true,
        }
    }
}

/// The colour of a curve: its palette entry (wrapping).
fn color(c: &Curve) -> RGBColor {
    PALETTE[c.color % PALETTE.len()]
}

/// The legend entry of a curve: its label, and how far it goes beyond `bounds` when it
/// does.
fn entry(c: &Curve, bounds: Option<(f64, f64)>) -> Entry {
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
    Entry::new(label, color(c), mark)
}

impl Panel {
    /// The entries of the legend strip under the axes (none without [`Panel::legend`]).
    pub fn entries(&self) -> Vec<Entry> {
        if !self.legend {
            return Vec::new();
        }
        self.curves
            .iter()
            .map(|c| entry(c, self.y_bounds))
            .collect()
    }

    /// An axis's span over the curves' values `of` each point.
    fn linear(&self, axis: Axis, of: fn(&(f64, f64)) -> f64) -> Axis {
        match axis {
            Axis::Padded => {
                let r = padded_range(self.curves.iter().flat_map(|c| c.points.iter().map(of)));
                Axis::Linear(r.start, r.end)
            }
            other => other,
        }
    }

    /// Draw the panel into `area`, its legend strip (made by [`legend::split`] with
    /// `entries`) under the axes.
    pub(super) fn draw(
        &self,
        area: &DrawingArea<SVGBackend<'_>, Shift>,
        entries: &[Entry],
        frame: &Frame,
    ) -> Result<(), Box<dyn Error>> {
        let (area, strip) = legend::split(area, entries, frame.plot_left_px());
        let x = self.linear(self.x_axis, |p| p.0);
        let y = match self.y_bounds {
            Some((lo, hi)) => Axis::Linear(lo, hi),
            None => self.linear(self.y_axis, |p| p.1),
        };
        match (x, y) {
            (Axis::Log(a, b), Axis::Log(c, d)) => {
                self.plot(&area, frame, (a..b).log_scale(), (c..d).log_scale())
            }
            (Axis::Log(a, b), Axis::Linear(c, d)) => {
                self.plot(&area, frame, (a..b).log_scale(), c..d)
            }
            (Axis::Linear(a, b), Axis::Log(c, d)) => {
                self.plot(&area, frame, a..b, (c..d).log_scale())
            }
            (Axis::Linear(a, b), Axis::Linear(c, d)) => self.plot(&area, frame, a..b, c..d),
            _ => unreachable!("linear() resolves Axis::Padded"),
        }?;
        legend::draw(&strip, entries)?;
        Ok(())
    }

    /// The axes with their mesh, then the curves.
    fn plot<X, Y>(
        &self,
        area: &DrawingArea<SVGBackend<'_>, Shift>,
        frame: &Frame,
        x: X,
        y: Y,
    ) -> Result<(), Box<dyn Error>>
    where
        X: AsRangedCoord<Value = f64>,
        Y: AsRangedCoord<Value = f64>,
        X::CoordDescType: ValueFormatter<f64>,
        Y::CoordDescType: ValueFormatter<f64>,
    {
        let mut builder = ChartBuilder::on(area);
        builder
            .margin(frame.margin_px)
            .x_label_area_size(frame.x_label_px)
            .y_label_area_size(frame.y_label_px)
            .caption(&self.caption, ("sans-serif", frame.caption_font));
        if let Some(right) = frame.margin_right_px {
            builder.margin_right(right);
        }
        let mut chart = builder.build_cartesian_2d(x, y)?;
        let x_label = |v: &f64| match self.x_ticks {
            Ticks::Numbers => axis_label(v),
            Ticks::Nines(_) => percentile_label(*v),
        };
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(self.x_desc.as_str())
            .y_desc(self.y_desc.as_str())
            .x_label_formatter(&x_label)
            .y_label_formatter(&axis_label);
        if let Ticks::Nines(count) = self.x_ticks {
            mesh.x_labels(count);
        }
        if !frame.grid {
            mesh.light_line_style(WHITE.mix(0.0));
        }
        mesh.draw()?;
        let within = |y: f64| self.y_bounds.is_none_or(|(lo, hi)| (lo..=hi).contains(&y));
        for c in &self.curves {
            let points: Vec<(f64, f64)> = c
                .points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite())
                .collect();
            let parts = || match self.y_bounds {
                Some((lo, hi)) => clip(&points, lo, hi),
                None => vec![points.clone()],
            };
            let style = color(c).stroke_width(c.width);
            match c.style {
                Style::Line => {
                    for part in parts() {
                        chart.draw_series(LineSeries::new(part, style))?;
                    }
                }
                Style::Dashed => {
                    for part in parts() {
                        chart.draw_series(DashedLineSeries::new(part, 6, 4, style))?;
                    }
                }
                Style::Marker => {
                    let dot = color(c).filled();
                    chart.draw_series(
                        points
                            .iter()
                            .filter(|p| within(p.1))
                            .map(|&p| Circle::new(p, c.width, dot)),
                    )?;
                }
            }
        }
        Ok(())
    }
}
