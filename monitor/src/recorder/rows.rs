//! Row assembly: sensor sample k and command k paired into trajectory row k, in order of k,
//! with the ticks that cannot complete given up; the rows kept for the writer and, decimated,
//! for the plots; the live performance indices over them.

use hil_common::samples::{ActuatorCommand, SensorSample, quality};
use hil_common::trajectory::TrajectoryRow;
use hil_controller::indices::{IndexAccumulator, PerformanceIndices, PhiParams};
use std::collections::BTreeMap;

/// Most rows kept for the plots; beyond, every other one is dropped and the stride doubled.
pub const PLOT_ROWS: usize = 20_000;

/// Pairs the two halves of each tick; counts the ticks given up and the samples that came
/// for a tick already written or given up.
#[derive(Debug, Clone)]
pub(super) struct Pairing {
    pending_sensors: BTreeMap<u64, SensorSample>,
    pending_commands: BTreeMap<u64, ActuatorCommand>,
    /// Rows for ticks below this are written or given up.
    next_k: u64,
    /// How far a half-complete tick may fall behind the newest sample, ticks.
    pending_ticks: u64,
    incomplete_ticks: u64,
    late_samples: u64,
}

impl Pairing {
    /// Nothing pending; give up a half-complete tick `pending_ticks` behind the newest.
    pub(super) fn new(pending_ticks: u64) -> Self {
        Self {
            pending_sensors: BTreeMap::new(),
            pending_commands: BTreeMap::new(),
            next_k: 0,
            pending_ticks,
            incomplete_ticks: 0,
            late_samples: 0,
        }
    }

    /// Sensor sample `s`: its command if it was waiting (tick `s.k` is then complete, and
    /// every earlier open tick given up), else `s` waits for it.
    pub(super) fn sensor(&mut self, s: &SensorSample) -> Option<ActuatorCommand> {
        let paired = if s.k < self.next_k {
            self.late_samples += 1;
            None
        } else if let Some(c) = self.pending_commands.remove(&s.k) {
            self.close(s.k);
            Some(c)
        } else {
            self.pending_sensors.insert(s.k, *s);
            None
        };
        self.give_up_behind(s.k);
        paired
    }

    /// Command `c`: the sensor sample of its tick if it was waiting, else `c` waits for it.
    pub(super) fn command(&mut self, c: &ActuatorCommand) -> Option<SensorSample> {
        let paired = if c.k < self.next_k {
            self.late_samples += 1;
            None
        } else if let Some(s) = self.pending_sensors.remove(&c.k) {
            self.close(c.k);
            Some(s)
        } else {
            self.pending_commands.insert(c.k, *c);
            None
        };
        self.give_up_behind(c.k);
        paired
    }

    /// Ticks given up (a half never came).
    pub(super) fn incomplete_ticks(&self) -> u64 {
        self.incomplete_ticks
    }

    /// Samples for a tick already written or given up.
    pub(super) fn late_samples(&self) -> u64 {
        self.late_samples
    }

    /// Sensor samples waiting for their command.
    #[cfg(test)]
    pub(super) fn pending_sensors(&self) -> usize {
        self.pending_sensors.len()
    }

    /// Tick `k` is complete: every earlier open tick is given up.
    fn close(&mut self, k: u64) {
        self.skip_to(k);
        self.next_k = k + 1;
    }

    /// Give up every tick below `k`.
    fn skip_to(&mut self, k: u64) {
        if k <= self.next_k {
            return;
        }
        self.incomplete_ticks += k - self.next_k;
        self.next_k = k;
        self.pending_sensors = self.pending_sensors.split_off(&k);
        self.pending_commands = self.pending_commands.split_off(&k);
    }

    /// Give up ticks more than `pending_ticks` behind the newest tick `k`.
    fn give_up_behind(&mut self, k: u64) {
        if let Some(limit) = k.checked_sub(self.pending_ticks) {
            self.skip_to(limit);
        }
    }
}

/// The completed rows: those not yet taken by the writer, every `plot_stride`-th one for the
/// plots, and the indices over all of them.
#[derive(Debug, Clone)]
pub(super) struct Trajectory {
    ts_s: f64,
    /// Completed rows not yet taken by the writer ([`Trajectory::take_rows`]).
    rows: Vec<TrajectoryRow>,
    /// Rows completed over the run.
    completed: u64,
    /// Every `plot_stride`-th row, at most [`PLOT_ROWS`] of them, for the plots: memory stays
    /// bounded over an hours-long soak while the CSV keeps every row.
    plot_rows: Vec<TrajectoryRow>,
    plot_stride: u64,
    indices: IndexAccumulator,
}

impl Trajectory {
    /// No rows yet; rows at t = k·`ts_s`, φ of the indices with `phi`.
    pub(super) fn new(ts_s: f64, phi: PhiParams) -> Self {
        Self {
            ts_s,
            rows: Vec::new(),
            completed: 0,
            plot_rows: Vec::new(),
            plot_stride: 1,
            indices: IndexAccumulator::new(phi),
        }
    }

    /// Row k from its two halves; `false` if there is none: the plant's last word after a
    /// divergence (its y is the last good one) gets no row, as the offline simulator writes
    /// none.
    pub(super) fn push(&mut self, s: &SensorSample, c: &ActuatorCommand) -> bool {
        if s.quality & quality::DIVERGED != 0 {
            return false;
        }
        let row = TrajectoryRow {
            t: hil_common::scenario::sample_time(s.k, self.ts_s),
            y_r: c.y_r,
            y: s.y,
            u: c.u,
            du: c.du,
        };
        self.indices.push(&row);
        self.rows.push(row);
        if self.completed.is_multiple_of(self.plot_stride) {
            self.plot_rows.push(row);
            if self.plot_rows.len() > PLOT_ROWS {
                let mut i = 0;
                self.plot_rows.retain(|_| {
                    i += 1;
                    i % 2 == 1
                });
                self.plot_stride *= 2;
            }
        }
        self.completed += 1;
        true
    }

    /// Completed rows not yet taken, in order of k.
    pub(super) fn rows(&self) -> &[TrajectoryRow] {
        &self.rows
    }

    /// Room for `n` more rows.
    pub(super) fn reserve_rows(&mut self, n: usize) {
        self.rows.reserve(n);
    }

    /// Take the completed rows.
    pub(super) fn take_rows(&mut self) -> Vec<TrajectoryRow> {
        std::mem::take(&mut self.rows)
    }

    /// Rows completed over the whole run.
    pub(super) fn completed(&self) -> u64 {
        self.completed
    }

    /// The decimated copy for the plots.
    pub(super) fn plot_rows(&self) -> &[TrajectoryRow] {
        &self.plot_rows
    }

    /// Performance indices over the rows so far.
    pub(super) fn indices(&self) -> PerformanceIndices {
        self.indices.finish()
    }
}
