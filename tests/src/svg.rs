//! Reading the SVG figures the binaries write (plotters' SVG: one element per line, plain
//! attributes): where their legends are and what data they would hide.
//!
//! A legend's frame is the only `<rect>` of a figure with `fill="none"` and a black stroke
//! (`hil_monitor::chart::legend`, and plotters' own series labels before it); data are the points
//! of polylines of 3 points or more and the centres of circles of radius 5 or more (a
//! legend's own samples are 2-point lines and 4 px dots).

/// An axis-aligned rectangle, px.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Frame {
    /// Left edge.
    pub x: f64,
    /// Top edge.
    pub y: f64,
    /// Width.
    pub w: f64,
    /// Height.
    pub h: f64,
}

impl Frame {
    fn contains(&self, (x, y): (f64, f64)) -> bool {
        x > self.x && x < self.x + self.w && y > self.y && y < self.y + self.h
    }
}

/// The value of attribute `name` in the element text `tag`.
fn attr<'a>(tag: &'a str, name: &str) -> Option<&'a str> {
    let key = format!(" {name}=\"");
    let from = tag.find(&key)? + key.len();
    let len = tag[from..].find('"')?;
    Some(&tag[from..from + len])
}

fn num(tag: &str, name: &str) -> Option<f64> {
    attr(tag, name)?.parse().ok()
}

/// Every element `<name …>` of `svg`, as its text up to the closing `>`.
fn elements<'a>(svg: &'a str, name: &str) -> Vec<&'a str> {
    let open = format!("<{name} ");
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find(&open) {
        let tail = &rest[i..];
        let end = tail.find('>').map_or(tail.len(), |j| j + 1);
        out.push(&tail[..end]);
        rest = &tail[end..];
    }
    out
}

/// The legends' frames of `svg`.
pub fn legend_frames(svg: &str) -> Vec<Frame> {
    elements(svg, "rect")
        .into_iter()
        .filter(|t| attr(t, "fill") == Some("none") && attr(t, "stroke") == Some("#000000"))
        .filter_map(|t| {
            Some(Frame {
                x: num(t, "x")?,
                y: num(t, "y")?,
                w: num(t, "width")?,
                h: num(t, "height")?,
            })
        })
        .collect()
}

/// The data points of `svg`: polyline vertices (3 points or more) and circle centres
/// (radius 5 or more).
pub fn data_points(svg: &str) -> Vec<(f64, f64)> {
    let mut out = Vec::new();
    for t in elements(svg, "polyline") {
        let pts: Vec<(f64, f64)> = attr(t, "points")
            .unwrap_or("")
            .split_whitespace()
            .filter_map(|p| {
                let (x, y) = p.split_once(',')?;
                Some((x.parse().ok()?, y.parse().ok()?))
            })
            .collect();
        if pts.len() >= 3 {
            out.extend(pts);
        }
    }
    for t in elements(svg, "circle") {
        if let (Some(x), Some(y), Some(r)) = (num(t, "cx"), num(t, "cy"), num(t, "r"))
            && r >= 5.0
        {
            out.push((x, y));
        }
    }
    out
}

/// The data points of `svg` that a legend covers, with the frame covering each (empty
/// when every legend is clear of the data).
pub fn covered_points(svg: &str) -> Vec<((f64, f64), Frame)> {
    let frames = legend_frames(svg);
    data_points(svg)
        .into_iter()
        .filter_map(|p| frames.iter().find(|f| f.contains(p)).map(|f| (p, *f)))
        .collect()
}

/// The text of every `<text>` element of `svg`, trimmed (titles, labels, legend entries).
pub fn texts(svg: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = svg;
    while let Some(i) = rest.find("<text ") {
        let tail = &rest[i..];
        let Some(open_end) = tail.find('>') else {
            break;
        };
        let body = &tail[open_end + 1..];
        let close = body.find("</text>").unwrap_or(body.len());
        out.push(body[..close].trim().to_string());
        rest = &body[close..];
    }
    out
}
