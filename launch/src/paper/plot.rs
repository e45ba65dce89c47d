//! SVG figures of `hil paper` made of named curves: stacked panels sharing nothing but the
//! title, each with its own axes, series and legend (the frequency responses of Fig 6, the
//! overlaid trajectories of Figs 7-11, the static curve, the identification fit), drawn by
//! [`hil_monitor::chart`] like every figure of the project.
//!
//! Each panel's legend is a strip under its axes ([`hil_monitor::chart::legend`]), never
//! over the data; the figure grows by the strips' heights. Every curve's label is written
//! into the SVG as a `<text>` element of the legend, so a reader (and the tests) find the
//! series by name. A panel may fix its y axis ([`Panel::y_bounds`]): the parts of a curve
//! beyond it are cut at the axis, and its legend says how far the curve goes.

use hil_monitor::chart::{Figure, Frame, SIZE, Split};

pub use hil_monitor::chart::{Curve, DrawError, Panel, Style};

/// The figure as an SVG document: `title` on top, the panels stacked with equal heights
/// (720 px for several panels, 480 px for one, plus the legends).
pub fn draw(title: &str, panels: &[Panel]) -> Result<String, DrawError> {
    let height = if panels.len() > 1 {
        SIZE.1
    } else {
        SIZE.1 * 2 / 3
    };
    Figure {
        title: Some((title, 22)),
        size: (SIZE.0, height),
        frame: Frame::RUN,
        split: Split::Equal,
        panels,
    }
    .svg()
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
                ..Panel::default()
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
                ..Panel::default()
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
}
