//! A figure of several panels: its parts, its legends and its errors.

use super::*;

fn panel(caption: &str, curves: Vec<Curve>) -> Panel {
    Panel {
        caption: caption.into(),
        x_desc: "x (s)".into(),
        y_desc: "y".into(),
        curves,
        ..Panel::default()
    }
}

#[test]
fn every_panel_has_its_caption_curves_and_legend() {
    let line = |label: &str, color| {
        let points = (1..50).map(|k| (k as f64, (k * k) as f64)).collect();
        Curve::new(label, points, Style::Line, color)
    };
    let panels = [
        panel("linear", vec![line("first", 0), line("second", 1)]),
        Panel {
            x_axis: Axis::Log(1.0, 100.0),
            y_axis: Axis::Log(1.0, 10_000.0),
            x_ticks: Ticks::Nines(3),
            legend: false,
            ..panel("logarithmic", vec![line("unnamed", 2)])
        },
    ];
    let svg = Figure {
        title: Some(("the title", 20)),
        size: (800, 600),
        frame: Frame {
            grid: true,
            ..Frame::RUN
        },
        split: Split::First(200),
        panels: &panels,
    }
    .svg()
    .unwrap();
    for s in [
        "the title",
        "linear",
        "logarithmic",
        "first",
        "second",
        "x (s)",
        "90%",
    ] {
        assert!(svg.contains(s), "{s}");
    }
    assert!(
        !svg.contains("unnamed"),
        "a panel without its legend names no curve"
    );
    assert_eq!(
        svg.matches("fill=\"none\" stroke=\"#000000\"").count(),
        1,
        "one legend"
    );
    assert!(svg.matches("<polyline").count() >= 3, "three curves");
}

#[test]
fn a_figure_that_cannot_be_written_says_where() {
    let e = Figure {
        title: None,
        size: SIZE,
        frame: Frame::RUN,
        split: Split::Equal,
        panels: &[panel("p", vec![])],
    }
    .write(std::path::Path::new("/nonexistent-dir/f.svg"))
    .unwrap_err();
    assert!(e.os_error.is_some());
    assert!(
        e.to_string()
            .starts_with("cannot draw /nonexistent-dir/f.svg: "),
        "{e}"
    );
}
