//! The trajectory record shared by the offline simulator and the live monitor.
//!
//! One row per sample k: `t,y_r,y,u,du`. Floats are written with Rust's shortest
//! round-trip digits ([`Num`]): positional for 1e-4 <= |v| < 1e16, with an exponent
//! otherwise (`1.36e-188`, not 190 zeros and digits), so two files are equal as text
//! exactly when the runs were bit-identical.

use serde::{Deserialize, Serialize};
use std::fmt;
use std::io::{self, Write};

/// One number of `trajectory.csv`: the shortest digits that read back to the same bits,
/// positional for 1e-4 <= |v| < 1e16 (`0.3`, `-2.5`, `300`), with an exponent outside it
/// (`1.36e-188`, `5e-324`, `2.5e16`; Python's `repr` and Rust's `{:?}` switch at the same
/// magnitudes); `0`, `-0`, `NaN`, `inf`, `-inf` as they are.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Num(pub f64);

impl fmt::Display for Num {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let a = self.0.abs();
        if a == 0.0 || !a.is_finite() || (1e-4..1e16).contains(&a) {
            write!(f, "{}", self.0)
        } else {
            write!(f, "{:e}", self.0)
        }
    }
}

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
            Num(self.t),
            Num(self.y_r),
            Num(self.y),
            Num(self.u),
            Num(self.du)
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

    #[test]
    fn tiny_and_huge_numbers_are_written_with_an_exponent() {
        let row = TrajectoryRow {
            t: 300.0,
            y_r: 1e16,
            y: 0.0001,
            u: -1e-17,
            du: 1.36e-188,
        };
        let mut buf = Vec::new();
        row.write_csv(&mut buf).unwrap();
        let line = String::from_utf8(buf).unwrap();
        assert_eq!(line, "300,1e16,0.0001,-1e-17,1.36e-188\n");
        for (v, text) in [
            (0.3, "0.3"),
            (0.1 + 0.2, "0.30000000000000004"),
            (-2.5, "-2.5"),
            (9.999e15, "9999000000000000"),
            (0.00009, "9e-5"),
            (5e-324, "5e-324"),
            (f64::MAX, "1.7976931348623157e308"),
            (-0.0, "-0"),
            (f64::NAN, "NaN"),
            (f64::NEG_INFINITY, "-inf"),
        ] {
            let written = Num(v).to_string();
            assert_eq!(written, text);
            let back: f64 = written.parse().unwrap();
            assert!(back.to_bits() == v.to_bits() || v.is_nan() && back.is_nan());
        }
    }
}
