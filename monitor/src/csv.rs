//! `trajectory.csv`, written row by row as ticks complete.
//!
//! Same format as the offline simulator's ([`hil_common::trajectory`]): header
//! `t,y_r,y,u,du`, one row per tick in order of k, floats in shortest round-trip form.
//! Rows go through a buffer that the monitor flushes after every batch of samples, so a
//! killed run keeps every row up to its last batch.

use hil_common::trajectory::{HEADER, TrajectoryRow};
use std::fs::File;
use std::io::{self, BufWriter, Write};
use std::path::Path;

/// A trajectory file being written.
#[derive(Debug)]
pub struct TrajectoryCsv<W: Write> {
    w: W,
    rows: u64,
}

impl TrajectoryCsv<BufWriter<File>> {
    /// Create (truncate) `path` and write the header.
    pub fn create(path: &Path) -> io::Result<Self> {
        Self::new(BufWriter::new(File::create(path)?))
    }
}

impl<W: Write> TrajectoryCsv<W> {
    /// Start a trajectory on `w` (writes the header line).
    pub fn new(mut w: W) -> io::Result<Self> {
        writeln!(w, "{HEADER}")?;
        Ok(Self { w, rows: 0 })
    }

    /// Append one row (the caller keeps rows in order of k).
    pub fn push(&mut self, row: &TrajectoryRow) -> io::Result<()> {
        row.write_csv(&mut self.w)?;
        self.rows += 1;
        Ok(())
    }

    /// Rows written so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// Push buffered rows to the file.
    pub fn flush(&mut self) -> io::Result<()> {
        self.w.flush()
    }

    /// Flush and give back the stream.
    pub fn into_inner(mut self) -> io::Result<W> {
        self.w.flush()?;
        Ok(self.w)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hil_common::trajectory::read_csv;

    #[test]
    fn rows_written_one_by_one_read_back_as_a_trajectory() {
        let rows: Vec<TrajectoryRow> = (0..3)
            .map(|k| TrajectoryRow {
                t: k as f64 * 0.3,
                y_r: 1.0,
                y: 0.1 * k as f64,
                u: -(k as f64) / 7.0,
                du: 0.5,
            })
            .collect();
        let mut csv = TrajectoryCsv::new(Vec::new()).unwrap();
        for r in &rows {
            csv.push(r).unwrap();
        }
        assert_eq!(csv.rows(), 3);
        let text = String::from_utf8(csv.into_inner().unwrap()).unwrap();
        assert!(text.starts_with("t,y_r,y,u,du\n"));
        assert_eq!(read_csv(&text).unwrap(), rows);
    }
}
