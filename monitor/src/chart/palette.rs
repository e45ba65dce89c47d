//! The colours of every figure of the project: saturated enough to tell apart, dark enough
//! to read on white (no pure #00FF00 or #FFFF00), the same in `trajectory.svg`,
//! `latency.svg`, `hil paper`'s figures, `soak.svg` and `fit.svg`.

use plotters::style::RGBColor;

/// Blue: y, the first series.
pub const BLUE: RGBColor = RGBColor(0, 90, 200);
/// Red: y_r, the second series.
pub const RED: RGBColor = RGBColor(220, 50, 32);
/// Green: u, the third series.
pub const GREEN: RGBColor = RGBColor(0, 150, 70);
/// Purple: the fourth series.
pub const PURPLE: RGBColor = RGBColor(150, 60, 170);
/// Orange: the fifth series.
pub const ORANGE: RGBColor = RGBColor(230, 140, 0);
/// Black: references, measured data.
pub const INK: RGBColor = RGBColor(0, 0, 0);

/// The series colours in order (index modulo the length).
pub const PALETTE: [RGBColor; 6] = [BLUE, RED, GREEN, PURPLE, ORANGE, INK];
