//! A figure: a title over panels stacked top to bottom, each with its legend strip under
//! its axes, drawn as one SVG document (in memory, then written in one go).

use std::path::{Path, PathBuf};

use plotters::prelude::*;

use super::legend::{self, Entry};
use super::panel::Panel;

/// Size of a figure of the run without its legends, px (each legend strip adds its height).
pub const SIZE: (u32, u32) = (1000, 720);

/// The space around and beside every panel's plot, and its grid; the same for all the
/// panels of a figure.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Frame {
    /// Margin on every side of a panel, px.
    pub margin_px: u32,
    /// A wider right margin, px (a "nines" axis's last label), instead of `margin_px`.
    pub margin_right_px: Option<u32>,
    /// Height of the x axis's labels and description, px.
    pub x_label_px: u32,
    /// Width of the y axis's labels and description, px.
    pub y_label_px: u32,
    /// Font size of a panel's caption, plotters' units.
    pub caption_font: u32,
    /// Whether plotters' light grid lines are drawn between the labelled ones.
    pub grid: bool,
}

impl Frame {
    /// The run's and the paper's figures: `trajectory.svg`, `hil paper`'s.
    pub const RUN: Frame = Frame {
        margin_px: 12,
        margin_right_px: None,
        x_label_px: 36,
        y_label_px: 64,
        caption_font: 16,
        grid: false,
    };

    /// Left edge of a panel's plot within its area, px: the margin and the y label area
    /// (the legend under it starts there).
    pub fn plot_left_px(&self) -> u32 {
        self.margin_px + self.y_label_px
    }
}

/// How the height left for the axes is shared among the panels.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Split {
    /// Every panel the same height.
    Equal,
    /// The first panel's axes this high, px; the others share the rest.
    First(u32),
}

/// A figure to draw.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Figure<'a> {
    /// The title on top and its font size (plotters' units), if any.
    pub title: Option<(&'a str, u32)>,
    /// Width and height without the legend strips, px.
    pub size: (u32, u32),
    /// The frame of every panel.
    pub frame: Frame,
    /// The panels' heights.
    pub split: Split,
    /// The panels, top to bottom.
    pub panels: &'a [Panel],
}

/// A figure that could not be drawn.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw the figure \"{title}\": {message}")]
pub struct DrawError {
    /// The figure's title (empty without one).
    pub title: String,
    /// What plotters said.
    pub message: String,
}

/// A figure that could not be drawn or written.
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

impl Figure<'_> {
    /// The figure as an SVG document.
    pub fn svg(&self) -> Result<String, DrawError> {
        let mut svg = String::new();
        self.draw_into(&mut svg).map_err(|e| DrawError {
            title: self.title.map_or_else(String::new, |t| t.0.to_string()),
            message: e.to_string(),
        })?;
        Ok(svg)
    }

    /// Draw the figure in memory, then write it to `path` in one go (so that a failed
    /// write is an OS error the caller can tell apart, e.g. a full disk).
    pub fn write(&self, path: &Path) -> Result<(), PlotError> {
        let svg = self.svg().map_err(|e| PlotError {
            path: path.to_path_buf(),
            message: e.message,
            os_error: None,
        })?;
        std::fs::write(path, svg).map_err(|e| PlotError {
            path: path.to_path_buf(),
            message: e.to_string(),
            os_error: Some(e),
        })
    }

    /// The y of the breaks between the panels' areas, px from the top of the area under
    /// the title (`height` px): each panel's axes and its legend strip.
    fn breaks(&self, height: u32, strips: &[u32]) -> Vec<i32> {
        let n = self.panels.len().max(1) as u32;
        let free = height.saturating_sub(strips.iter().sum::<u32>());
        let axes = |i: usize| match self.split {
            Split::Equal => free / n,
            Split::First(first) if i == 0 => first,
            Split::First(first) => free.saturating_sub(first) / (n - 1).max(1),
        };
        let mut breaks = Vec::new();
        let mut y = 0;
        for (i, s) in strips.iter().enumerate() {
            y += axes(i) + s;
            breaks.push(y as i32);
        }
        breaks.pop();
        breaks
    }

    fn draw_into(&self, svg: &mut String) -> Result<(), Box<dyn std::error::Error>> {
        let legends: Vec<Vec<Entry>> = self.panels.iter().map(Panel::entries).collect();
        let width = self.size.0;
        let left = self.frame.plot_left_px();
        let strips: Vec<u32> = legends
            .iter()
            .map(|l| legend::layout(l, width - left).2)
            .collect();
        let height = self.size.1 + strips.iter().sum::<u32>();
        let root = SVGBackend::with_string(svg, (width, height)).into_drawing_area();
        root.fill(&WHITE)?;
        let root = match self.title {
            Some((text, font)) => root.titled(text, ("sans-serif", font))?,
            None => root,
        };
        let breaks = self.breaks(root.dim_in_pixel().1, &strips);
        let areas = root.split_by_breakpoints([] as [i32; 0], breaks);
        for ((area, panel), entries) in areas.iter().zip(self.panels).zip(&legends) {
            panel.draw(area, entries, &self.frame)?;
        }
        root.present()?;
        Ok(())
    }
}
