//! Recorded commands against the commands of the controller under test, paired by tick k.
//!
//! Per sample, one row of `commands.csv` (written as pairs complete, so memory stays a few
//! rows whatever the record's length):
//!
//! ```text
//! k,y,y_r_recorded,y_r_new,u_recorded,u_new,u_diff
//! ```
//!
//! with `u_diff = u_new − u_recorded` (an empty cell where one side is missing: a sample
//! whose original command is not in the record, or a recorded command whose sensor sample
//! is not). In summary ([`Summary`]): the largest |u_diff| and its k, the RMS of u_diff over
//! the compared samples, how many differ by more than the tolerance and the first k that
//! does, how many are bit-for-bit identical, and the same count and first k for y_r.
//!
//! Floats are written with Rust's shortest round-trip form, so a cell read back is the
//! value compared. A NaN on one side only is a difference beyond any tolerance (counted in
//! [`Summary::non_finite`], left out of the max and the RMS); NaN on both sides is equal.

use std::collections::BTreeMap;
use std::io::{self, Write};

use hil_common::samples::{ActuatorCommand, SensorSample};

/// The comparison's header line.
pub const HEADER: &str = "k,y,y_r_recorded,y_r_new,u_recorded,u_new,u_diff";

/// The comparison in numbers (`comparison.json`'s `commands`).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct Summary {
    /// |u_diff| above this counts as a difference (units of u; 0: any difference).
    pub tolerance: f64,
    /// Samples with both a recorded and a new command.
    pub compared: u64,
    /// Of those, u equal bit for bit.
    pub identical: u64,
    /// Of those, |u_diff| > tolerance (or NaN on one side).
    pub beyond_tolerance: u64,
    /// The first k with |u_diff| > tolerance.
    pub first_k_beyond_tolerance: Option<u64>,
    /// The largest |u_diff| (0 when none differs).
    pub max_abs_u_diff: f64,
    /// Where it is.
    pub max_abs_u_diff_k: Option<u64>,
    /// √(mean of u_diff²) over the compared samples with finite u on both sides.
    pub rms_u_diff: f64,
    /// Compared samples where one u is NaN and the other not.
    pub non_finite: u64,
    /// Compared samples whose y_r differs (a reference the controller under test reads
    /// differently: another schedule, or a setpoint it took otherwise).
    pub y_r_differs: u64,
    /// The first k whose y_r differs.
    pub first_k_y_r_differs: Option<u64>,
    /// Samples answered whose original command is not in the record (lost by the monitor).
    pub no_recorded_command: u64,
    /// Recorded commands whose sensor sample is not in the record (never replayed).
    pub not_replayed: u64,
}

impl Summary {
    /// Every compared command within the tolerance.
    pub fn within_tolerance(&self) -> bool {
        self.beyond_tolerance == 0
    }
}

/// The comparison in progress, writing its rows to `out`.
#[derive(Debug)]
pub struct Comparison<W: Write> {
    out: W,
    sum: Summary,
    sum_sq: f64,
    finite: u64,
    recorded: BTreeMap<u64, ActuatorCommand>,
    answered: BTreeMap<u64, (SensorSample, ActuatorCommand)>,
}

impl<W: Write> Comparison<W> {
    /// A comparison with `tolerance` (units of u), the header written to `out`.
    pub fn new(mut out: W, tolerance: f64) -> io::Result<Self> {
        writeln!(out, "{HEADER}")?;
        Ok(Self {
            out,
            sum: Summary {
                tolerance,
                ..Default::default()
            },
            sum_sq: 0.0,
            finite: 0,
            recorded: BTreeMap::new(),
            answered: BTreeMap::new(),
        })
    }

    /// A command of the record.
    pub fn recorded(&mut self, c: &ActuatorCommand) -> io::Result<()> {
        // Both sides come in increasing k: an answer before this k will get no recorded
        // command any more.
        self.flush_answered_before(c.k)?;
        match self.answered.remove(&c.k) {
            Some((s, new)) => self.pair(&s, Some(c), Some(&new)),
            None => {
                self.recorded.insert(c.k, *c);
                Ok(())
            }
        }
    }

    /// The answer `new` of the controller under test to sensor sample `s`.
    pub fn answered(&mut self, s: &SensorSample, new: &ActuatorCommand) -> io::Result<()> {
        let early: Vec<u64> = self.recorded.range(..s.k).map(|(&k, _)| k).collect();
        for k in early {
            let c = self.recorded.remove(&k).expect("listed");
            self.sum.not_replayed += 1;
            self.row(k, None, Some(&c), None)?;
        }
        match self.recorded.remove(&s.k) {
            Some(c) => self.pair(s, Some(&c), Some(new)),
            None => {
                self.answered.insert(s.k, (*s, *new));
                Ok(())
            }
        }
    }

    fn flush_answered_before(&mut self, k: u64) -> io::Result<()> {
        let early: Vec<u64> = self.answered.range(..k).map(|(&j, _)| j).collect();
        for j in early {
            let (s, new) = self.answered.remove(&j).expect("listed");
            self.pair(&s, None, Some(&new))?;
        }
        Ok(())
    }

    /// One row, and its sample in the summary when both sides are there.
    fn pair(
        &mut self,
        s: &SensorSample,
        rec: Option<&ActuatorCommand>,
        new: Option<&ActuatorCommand>,
    ) -> io::Result<()> {
        match (rec, new) {
            (Some(r), Some(n)) => self.count(s.k, r, n),
            (None, Some(_)) => self.sum.no_recorded_command += 1,
            _ => {}
        }
        self.row(s.k, Some(s.y), rec, new)
    }

    fn count(&mut self, k: u64, r: &ActuatorCommand, n: &ActuatorCommand) {
        let s = &mut self.sum;
        s.compared += 1;
        if r.u.to_bits() == n.u.to_bits() || (r.u.is_nan() && n.u.is_nan()) {
            s.identical += 1;
        } else if r.u.is_nan() || n.u.is_nan() {
            s.non_finite += 1;
            s.beyond_tolerance += 1;
            s.first_k_beyond_tolerance.get_or_insert(k);
        } else {
            let d = n.u - r.u;
            self.sum_sq += d * d;
            if d.abs() > s.tolerance {
                s.beyond_tolerance += 1;
                s.first_k_beyond_tolerance.get_or_insert(k);
            }
            if d.abs() > s.max_abs_u_diff {
                s.max_abs_u_diff = d.abs();
                s.max_abs_u_diff_k = Some(k);
            }
        }
        if !(r.u.is_nan() || n.u.is_nan()) {
            self.finite += 1;
        }
        if r.y_r.to_bits() != n.y_r.to_bits() && !(r.y_r.is_nan() && n.y_r.is_nan()) {
            s.y_r_differs += 1;
            s.first_k_y_r_differs.get_or_insert(k);
        }
    }

    fn row(
        &mut self,
        k: u64,
        y: Option<f64>,
        rec: Option<&ActuatorCommand>,
        new: Option<&ActuatorCommand>,
    ) -> io::Result<()> {
        let cell = |v: Option<f64>| v.map_or(String::new(), |v| format!("{v:?}"));
        let diff = match (rec, new) {
            (Some(r), Some(n)) => Some(n.u - r.u),
            _ => None,
        };
        writeln!(
            self.out,
            "{k},{},{},{},{},{},{}",
            cell(y),
            cell(rec.map(|c| c.y_r)),
            cell(new.map(|c| c.y_r)),
            cell(rec.map(|c| c.u)),
            cell(new.map(|c| c.u)),
            cell(diff)
        )
    }

    /// Write the rows still waiting for their other side, flush, and return the summary.
    pub fn finish(mut self) -> io::Result<Summary> {
        for (s, new) in std::mem::take(&mut self.answered).into_values() {
            self.pair(&s, None, Some(&new))?;
        }
        for c in std::mem::take(&mut self.recorded).into_values() {
            self.sum.not_replayed += 1;
            self.row(c.k, None, Some(&c), None)?;
        }
        self.out.flush()?;
        let mut sum = self.sum;
        sum.rms_u_diff = if self.finite > 0 {
            (self.sum_sq / self.finite as f64).sqrt()
        } else {
            0.0
        };
        Ok(sum)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cmd(k: u64, u: f64) -> ActuatorCommand {
        ActuatorCommand {
            k,
            u,
            y_r: 1.0,
            ..Default::default()
        }
    }

    fn sensor(k: u64) -> SensorSample {
        SensorSample {
            k,
            seq: k,
            y: 0.5,
            ..Default::default()
        }
    }

    #[test]
    fn pairs_by_k_in_either_order_and_counts_what_is_missing() {
        let mut c = Comparison::new(Vec::new(), 0.01).unwrap();
        c.recorded(&cmd(0, 1.0)).unwrap();
        c.answered(&sensor(0), &cmd(0, 1.0)).unwrap(); // identical
        c.answered(&sensor(1), &cmd(1, 1.005)).unwrap(); // within the tolerance
        c.recorded(&cmd(1, 1.0)).unwrap();
        c.answered(&sensor(2), &cmd(2, 1.5)).unwrap(); // no recorded command for k = 2
        c.recorded(&cmd(3, 2.0)).unwrap(); // its sensor sample was lost
        c.answered(&sensor(4), &cmd(4, 1.0)).unwrap();
        c.recorded(&cmd(4, 3.0)).unwrap(); // beyond
        c.answered(&sensor(5), &cmd(5, f64::NAN)).unwrap();
        c.recorded(&cmd(5, 1.0)).unwrap(); // NaN on one side
        let s = c.finish().unwrap();
        assert_eq!((s.compared, s.identical), (4, 1));
        assert_eq!(
            (s.beyond_tolerance, s.first_k_beyond_tolerance),
            (2, Some(4))
        );
        assert_eq!((s.max_abs_u_diff, s.max_abs_u_diff_k), (2.0, Some(4)));
        assert_eq!(
            (s.no_recorded_command, s.not_replayed, s.non_finite),
            (1, 1, 1)
        );
        let rms = ((0.005f64 * 0.005 + 0.0 + 4.0) / 3.0).sqrt();
        assert!((s.rms_u_diff - rms).abs() < 1e-12, "{}", s.rms_u_diff);
        assert!(!s.within_tolerance());
    }

    #[test]
    fn rows_come_out_in_k_order_with_empty_cells_for_a_missing_side() {
        let mut buf = Vec::new();
        let mut c = Comparison::new(&mut buf, 0.0).unwrap();
        c.recorded(&cmd(0, 1.0)).unwrap();
        c.answered(&sensor(0), &cmd(0, 1.25)).unwrap();
        c.answered(&sensor(1), &cmd(1, 1.0)).unwrap();
        c.recorded(&cmd(2, 1.0)).unwrap();
        let s = c.finish().unwrap();
        let text = String::from_utf8(buf).unwrap();
        assert_eq!(
            text,
            format!("{HEADER}\n0,0.5,1.0,1.0,1.0,1.25,0.25\n1,0.5,,1.0,,1.0,\n2,,1.0,,1.0,,\n")
        );
        assert_eq!(
            (s.compared, s.beyond_tolerance, s.max_abs_u_diff),
            (1, 1, 0.25)
        );
    }
}
