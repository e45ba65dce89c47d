//! The one plotting module of the project: every SVG figure (`trajectory.svg`,
//! `latency.svg`, `soak.svg`, `fit.svg`, `hil paper`'s figures) is a [`Figure`] of
//! [`Panel`]s of [`Curve`]s.
//!
//! - [`range`]: the spans of the axes from the data (padded, from zero, logarithmic);
//! - [`ticks`]: tick labels, and the "nines" axis of percentile curves;
//! - [`curve`]: a named series, its style, and its parts within a band ([`clip`]);
//! - [`thin`]: a long series thinned to the points its pixel columns show;
//! - [`panel`]: one panel's axes, curves and legend strip;
//! - [`figure`]: a title over stacked panels, drawn into one SVG document and written in
//!   one go;
//! - [`legend`]: the legends, in a strip under the axes, never over the data;
//! - [`palette`]: the colours.
//!
//! Text goes into the SVG as `<text>` elements; plotters built without its `ttf`/`ab_glyph`
//! features only estimates label widths, so no font file or fontconfig is needed.

pub mod curve;
pub mod figure;
pub mod legend;
pub mod palette;
pub mod panel;
pub mod range;
pub mod thin;
pub mod ticks;

pub use curve::{Curve, Style, clip};
pub use figure::{DrawError, Figure, Frame, PlotError, SIZE, Split};
pub use palette::PALETTE;
pub use panel::{Axis, Panel};
pub use range::{from_zero, log_bounds, padded_range};
pub use ticks::{Ticks, axis_label};

#[cfg(test)]
mod tests;
