//! The trajectory record shared by the offline simulator and the live monitor.
//!
//! One row per sample k: `t,y_r,y,u,du`. Floats are written with Rust's shortest
//! round-trip formatting, so two files are equal as text exactly when the runs were
//! bit-identical.

use serde::{Deserialize, Serialize};
use std::io::{self, Write};

/// Header line of `trajectory.csv`.
pub const HEADER: &str = "t,y_r,y,u,du";

/// One sample of a closed-loop run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TrajectoryRow {
    /// Time k·Ts, seconds.
    pub t: f64,
    /// Reference y_r(k), units of y.
    pub y_r: f64,
    /// Measured output y(k).
    pub y: f64,
    /// Control u(k) computed at tick k.
    pub u: f64,
    /// Increment Δu(k) = u(k) − u(k−1).
    pub du: f64,
}

impl TrajectoryRow {
    /// Write as one CSV line (no header).
    pub fn write_csv<W: Write>(&self, w: &mut W) -> io::Result<()> {
        writeln!(
            w,
            "{},{},{},{},{}",
            self.t, self.y_r, self.y, self.u, self.du
        )
    }
}

/// Write a whole trajectory with its header.
pub fn write_csv<W: Write>(w: &mut W, rows: &[TrajectoryRow]) -> io::Result<()> {
    writeln!(w, "{HEADER}")?;
    for r in rows {
        r.write_csv(w)?;
    }
    Ok(())
}

/// Parse a trajectory written by [`write_csv`]; the error names the line.
pub fn read_csv(text: &str) -> Result<Vec<TrajectoryRow>, String> {
    let mut lines = text.lines();
    match lines.next() {
        Some(h) if h.trim() == HEADER => {}
        other => {
            return Err(format!(
                "line 1: expected header `{HEADER}`, found {other:?}"
            ));
        }
    }
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        if line.trim().is_empty() {
            continue;
        }
        let v: Result<Vec<f64>, _> = line.split(',').map(|s| s.trim().parse::<f64>()).collect();
        match v {
            Ok(v) if v.len() == 5 => rows.push(TrajectoryRow {
                t: v[0],
                y_r: v[1],
                y: v[2],
                u: v[3],
                du: v[4],
            }),
            _ => {
                return Err(format!(
                    "line {}: expected 5 numbers, found `{line}`",
                    i + 2
                ));
            }
        }
    }
    Ok(rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_bit_for_bit() {
        let rows = vec![TrajectoryRow {
            t: 0.3,
            y_r: 1.0,
            y: 0.1 + 0.2,
            u: -1e-17,
            du: 1.0 / 3.0,
        }];
        let mut buf = Vec::new();
        write_csv(&mut buf, &rows).unwrap();
        let back = read_csv(std::str::from_utf8(&buf).unwrap()).unwrap();
        assert_eq!(back[0].y.to_bits(), (0.1f64 + 0.2).to_bits());
        assert_eq!(back, rows);
    }
}
