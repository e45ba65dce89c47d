//! Legends beside the data, never over it: a strip under a chart's x axis in which the
//! entries flow left to right and wrap, each a short sample of its mark (line, dashed line,
//! dot) and its label.
//!
//! plotters' own series labels sit inside the plotting area, where they hide whatever runs
//! under them (a peak, a marker, a diverging trace). Every figure of the project
//! (`trajectory.svg`, `latency.svg`, `hil paper`'s figures, `soak.svg`, `fit.svg`) is a
//! [`super::Figure`] whose panels take their area apart with [`split`] and draw the entries
//! with [`draw`] instead.
//!
//! A legend's frame is the figure's only `<rect>` drawn with a black stroke and no fill,
//! so a reader of the SVG (and the tests) can tell where the legends are.

use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// How an entry's sample is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mark {
    /// A solid line.
    Line,
    /// A dashed line.
    Dashed,
    /// A filled circle (markers, operating points).
    Dot,
}

/// One entry of a legend.
#[derive(Debug, Clone, PartialEq)]
pub struct Entry {
    /// The text.
    pub label: String,
    /// The series' colour.
    pub color: RGBColor,
    /// How the series is drawn.
    pub mark: Mark,
}

impl Entry {
    /// An entry from its parts.
    pub fn new(label: impl Into<String>, color: RGBColor, mark: Mark) -> Self {
        Self {
            label: label.into(),
            color,
            mark,
        }
    }
}

/// Font size of the labels, plotters' units (the SVG says `font-size` 13/1.24 px).
pub const FONT_SIZE: u32 = 13;
/// Height of one row of entries, px.
pub const ROW_PX: u32 = 16;
/// Space between the frame and the entries, px.
const PAD_PX: i32 = 5;
/// Length of an entry's sample, px.
const SAMPLE_PX: i32 = 24;
/// Space between the sample and its label, px.
const SAMPLE_GAP_PX: i32 = 6;
/// Space between two entries of a row, px.
const ENTRY_GAP_PX: i32 = 18;

/// Estimated width of `label`, px. An SVG carries no measured text width, so this is an
/// estimate for a sans-serif font, on the wide side: 0.55 em per character.
fn label_px(label: &str) -> i32 {
    let em = FONT_SIZE as f64 / 1.24;
    (label.chars().count() as f64 * em * 0.55).ceil() as i32
}

/// Width of one entry, sample and label, px.
fn entry_px(e: &Entry) -> i32 {
    SAMPLE_PX + SAMPLE_GAP_PX + label_px(&e.label)
}

/// Where each entry goes in a strip `width` px wide (its top left corner, px from the
/// strip's), the frame's width and the strip's height, px (0 without entries). An entry
/// wider than the strip gets a row of its own.
pub fn layout(entries: &[Entry], width: u32) -> (Vec<(i32, i32)>, i32, u32) {
    if entries.is_empty() {
        return (Vec::new(), 0, 0);
    }
    let right = width as i32 - PAD_PX;
    let (mut x, mut row, mut widest) = (PAD_PX, 0, 0);
    let mut at = Vec::with_capacity(entries.len());
    for e in entries {
        let w = entry_px(e);
        if x > PAD_PX && x + w > right {
            x = PAD_PX;
            row += 1;
        }
        at.push((x, PAD_PX + row * ROW_PX as i32));
        widest = widest.max(x + w);
        x += w + ENTRY_GAP_PX;
    }
    let frame = (widest + PAD_PX).min(width as i32);
    (at, frame, (row as u32 + 1) * ROW_PX + 2 * PAD_PX as u32 + 2)
}

/// `area` split into the chart (above) and the legend strip under it; the strip leaves
/// `left` px free on its left (the chart's y label area, so that the legend starts under
/// the plot).
pub fn split<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    entries: &[Entry],
    left: u32,
) -> (DrawingArea<DB, Shift>, DrawingArea<DB, Shift>) {
    let (w, h) = area.dim_in_pixel();
    let (_, _, strip) = layout(entries, w.saturating_sub(left));
    let (chart, below) = area.split_vertically(h.saturating_sub(strip));
    (chart, below.margin(0, 0, left, 0))
}

/// Draw `entries` into a strip made by [`split`] with the same entries.
pub fn draw<DB: DrawingBackend>(
    strip: &DrawingArea<DB, Shift>,
    entries: &[Entry],
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (w, _) = strip.dim_in_pixel();
    let (at, frame, height) = layout(entries, w);
    if entries.is_empty() {
        return Ok(());
    }
    strip.draw(&Rectangle::new(
        [(0, 0), (frame, height as i32 - 2)],
        BLACK.stroke_width(1),
    ))?;
    let font = ("sans-serif", FONT_SIZE)
        .into_font()
        .color(&BLACK)
        .pos(Pos::new(HPos::Left, VPos::Center));
    for (e, (x, y)) in entries.iter().zip(at) {
        let mid = y + ROW_PX as i32 / 2;
        let ends = vec![(x, mid), (x + SAMPLE_PX, mid)];
        match e.mark {
            Mark::Line => strip.draw(&PathElement::new(ends, e.color.stroke_width(2)))?,
            Mark::Dashed => {
                strip.draw(&DashedPathElement::new(ends, 6, 3, e.color.stroke_width(1)))?
            }
            Mark::Dot => strip.draw(&Circle::new((x + SAMPLE_PX / 2, mid), 4, e.color.filled()))?,
        }
        strip.draw(&Text::new(
            e.label.as_str(),
            (x + SAMPLE_PX + SAMPLE_GAP_PX, mid),
            font.clone(),
        ))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn entry(label: &str) -> Entry {
        Entry::new(label, BLACK, Mark::Line)
    }

    #[test]
    fn entries_flow_and_wrap_inside_the_strip() {
        let long = "x".repeat(50);
        let entries = [
            entry("a"),
            entry("b"),
            entry(&long),
            entry(&long),
            entry("c"),
        ];
        let (at, frame, height) = layout(&entries, 400);
        // "a" and "b" share the first row; each long label takes a row; "c" follows the
        // second long one.
        assert_eq!(at[0].1, at[1].1);
        assert!(at[1].0 > at[0].0);
        assert!(at[2].1 > at[1].1 && at[3].1 > at[2].1);
        assert_eq!(at[4].1, at[3].1);
        assert_eq!(height, 3 * ROW_PX + 2 * PAD_PX as u32 + 2);
        for (e, (x, _)) in entries.iter().zip(&at) {
            assert!(x + entry_px(e) <= frame && frame <= 400, "{}", e.label);
        }
        assert_eq!(layout(&[], 400), (Vec::new(), 0, 0));
    }
}
