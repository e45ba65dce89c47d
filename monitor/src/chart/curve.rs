//! One named series of a panel, how it is drawn, and its parts within a band of y.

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
    /// Index into the palette ([`super::palette::PALETTE`], wrapping; curves of the same
    /// law share a colour across panels).
    pub color: usize,
    /// A line's stroke width or a marker's radius, px.
    pub width: u32,
}

impl Curve {
    /// A curve from its parts, [`Curve::width`] the style's own: lines 2 px, dashed lines
    /// 1 px, markers of radius 5 px.
    pub fn new(
        label: impl Into<String>,
        points: Vec<(f64, f64)>,
        style: Style,
        color: usize,
    ) -> Self {
        let width = match style {
            Style::Line => 2,
            Style::Dashed => 1,
            Style::Marker => 5,
        };
        Self {
            label: label.into(),
            points,
            style,
            color,
            width,
        }
    }

    /// The same curve `width` px wide (a line's stroke, a marker's radius).
    pub fn with_width(self, width: u32) -> Self {
        Self { width, ..self }
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;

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

    #[test]
    fn the_width_is_the_styles_unless_set() {
        let c = |s| Curve::new("c", vec![], s, 0);
        assert_eq!(
            [
                c(Style::Line).width,
                c(Style::Dashed).width,
                c(Style::Marker).width
            ],
            [2, 1, 5]
        );
        assert_eq!(c(Style::Line).with_width(1).width, 1);
    }
}
