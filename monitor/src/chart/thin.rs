//! Thinning a long polyline to what a plot can show: of the points that fall into one pixel
//! column, only the first, the lowest, the highest and the last are kept (the "M4"
//! aggregation), in their order. A line drawn through them covers the same pixels of each
//! column as the line through all of them, so a run of a million samples draws the same
//! picture from a few thousand points, and neither the curve nor the SVG holds a million.
//!
//! ```
//! use hil_monitor::chart::thin::thin;
//!
//! // 100,000 points of a sine over 0..10 s, for a plot 1,000 px wide.
//! let n = 100_000;
//! let points = (0..n).map(|i| {
//!     let t = 10.0 * i as f64 / n as f64;
//!     (t, t.sin())
//! });
//! let kept = thin(points, (0.0, 10.0), 1_000);
//! assert!(kept.len() <= 4_000);
//! // The extremes are kept.
//! let top = kept.iter().map(|p| p.1).fold(f64::MIN, f64::max);
//! assert!((top - 1.0).abs() < 1e-6);
//! ```

/// The points of `points` (x in `x_range`, in any order but usually increasing) that a
/// plot `columns` pixels wide needs: all of them when there are at most 4 × `columns`
/// (the figure is then exactly what it was without thinning), otherwise the first, lowest,
/// highest and last point of each run of consecutive points in one column. Points with a
/// non-finite coordinate are left out, as the panels leave them out when they draw.
pub fn thin(
    points: impl IntoIterator<Item = (f64, f64)>,
    x_range: (f64, f64),
    columns: usize,
) -> Vec<(f64, f64)> {
    let mut all: Vec<(f64, f64)> = Vec::new();
    let columns = columns.max(1);
    let limit = 4 * columns;
    let mut iter = points
        .into_iter()
        .filter(|(x, y)| x.is_finite() && y.is_finite());
    // Up to the limit, keep everything; past it, thin what was kept and go on thinning.
    for p in iter.by_ref() {
        all.push(p);
        if all.len() > limit {
            break;
        }
    }
    if all.len() <= limit {
        return all;
    }
    let mut m4 = M4::new(x_range, columns);
    for p in all.into_iter().chain(iter) {
        m4.push(p);
    }
    m4.finish()
}

/// The running aggregation of one column at a time.
struct M4 {
    x0: f64,
    scale: f64,
    columns: usize,
    out: Vec<(f64, f64)>,
    /// The column being gathered, with its first, lowest, highest and last point (and the
    /// order in which each came, to emit them in order).
    current: Option<Column>,
}

#[derive(Clone, Copy)]
struct Column {
    index: usize,
    first: (usize, (f64, f64)),
    low: (usize, (f64, f64)),
    high: (usize, (f64, f64)),
    last: (usize, (f64, f64)),
    seen: usize,
}

impl M4 {
    fn new((x0, x1): (f64, f64), columns: usize) -> Self {
        let span = x1 - x0;
        Self {
            x0,
            scale: if span > 0.0 && span.is_finite() {
                columns as f64 / span
            } else {
                0.0
            },
            columns,
            out: Vec::with_capacity(4 * columns),
            current: None,
        }
    }

    fn column_of(&self, x: f64) -> usize {
        let c = ((x - self.x0) * self.scale).floor();
        if c <= 0.0 {
            0
        } else {
            (c as usize).min(self.columns - 1)
        }
    }

    fn push(&mut self, p: (f64, f64)) {
        let index = self.column_of(p.0);
        match &mut self.current {
            Some(c) if c.index == index => {
                let n = c.seen;
                c.seen += 1;
                if p.1 < c.low.1.1 {
                    c.low = (n, p);
                }
                if p.1 > c.high.1.1 {
                    c.high = (n, p);
                }
                c.last = (n, p);
            }
            _ => {
                self.flush();
                self.current = Some(Column {
                    index,
                    first: (0, p),
                    low: (0, p),
                    high: (0, p),
                    last: (0, p),
                    seen: 1,
                });
            }
        }
    }

    /// Emit the column in hand: its distinct kept points in the order they came.
    fn flush(&mut self) {
        if let Some(c) = self.current.take() {
            let mut kept = [c.first, c.low, c.high, c.last];
            kept.sort_by_key(|k| k.0);
            let mut last = None;
            for (n, p) in kept {
                if last != Some(n) {
                    self.out.push(p);
                    last = Some(n);
                }
            }
        }
    }

    fn finish(mut self) -> Vec<(f64, f64)> {
        self.flush();
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn short_series_are_kept_whole_but_for_non_finite_points() {
        let p = vec![
            (0.0, 1.0),
            (1.0, f64::NAN),
            (2.0, 3.0),
            (f64::INFINITY, 0.0),
        ];
        assert_eq!(thin(p, (0.0, 2.0), 10), vec![(0.0, 1.0), (2.0, 3.0)]);
        let p: Vec<_> = (0..40).map(|i| (f64::from(i), f64::from(i % 7))).collect();
        assert_eq!(
            thin(p.clone(), (0.0, 39.0), 10),
            p,
            "4 per column at most: all"
        );
    }

    #[test]
    fn each_column_keeps_its_first_lowest_highest_and_last_point_in_order() {
        // 10 columns over [0, 10), 1,000 points per column, a saw tooth with one spike each.
        let columns = 10;
        let per = 1_000;
        let points: Vec<(f64, f64)> = (0..columns * per)
            .map(|i| {
                let x = i as f64 / per as f64;
                let j = i % per;
                let y = if j == 500 { 100.0 + x } else { (j % 10) as f64 };
                (x, y)
            })
            .collect();
        let kept = thin(points.clone(), (0.0, 10.0), columns);
        assert!(kept.len() <= 4 * columns, "{}", kept.len());
        assert!(kept.windows(2).all(|w| w[0].0 <= w[1].0), "in order");
        for c in 0..columns {
            let of = |v: &[(f64, f64)]| -> Vec<(f64, f64)> {
                v.iter()
                    .copied()
                    .filter(|p| p.0 >= c as f64 && p.0 < (c + 1) as f64)
                    .collect()
            };
            let (all, k) = (of(&points), of(&kept));
            let lo = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(f64::MAX, f64::min);
            let hi = |v: &[(f64, f64)]| v.iter().map(|p| p.1).fold(f64::MIN, f64::max);
            assert_eq!((lo(&k), hi(&k)), (lo(&all), hi(&all)), "column {c}");
            assert_eq!(k.first(), all.first(), "column {c}");
            assert_eq!(k.last(), all.last(), "column {c}");
        }
        // The first and last point of the whole series are kept.
        assert_eq!(kept.first(), points.first());
        assert_eq!(kept.last(), points.last());
    }

    #[test]
    fn points_outside_the_range_go_to_the_edge_columns_and_a_flat_range_is_one_column() {
        let points: Vec<(f64, f64)> = (0..100)
            .map(|i| (f64::from(i) - 50.0, f64::from(i)))
            .collect();
        let kept = thin(points.clone(), (0.0, 10.0), 2);
        assert_eq!(kept.first(), points.first());
        assert_eq!(kept.last(), points.last());
        assert!(kept.len() <= 8);
        let kept = thin(points.clone(), (5.0, 5.0), 2);
        assert_eq!(
            kept,
            vec![points[0], points[99]],
            "one column: first = lowest, last = highest"
        );
    }
}
