//! The recorder: everything the monitor learns from the samples, without any I/O.
//!
//! It pairs sensor sample k with command k into trajectory row k (t = k·Ts rounded to the ns
//! as in every `t` column, y_r, u and Δu from the command, y from the sensor), keeps the
//! rows in order of k, feeds them to the live
//! [`IndexAccumulator`](hil_controller::indices::IndexAccumulator), and measures the loop:
//!
//! | histogram | value | when |
//! |---|---|---|
//! | sensor-to-command | `command.t_send_ns − sensor.t_pub_ns` of tick k | each complete row |
//! | control law | `command.compute_ns` | each command |
//! | tick lateness | `sensor.t_pub_ns − sensor.t_sched_ns` | each sensor sample, not in lockstep (`t_sched_ns = 0`) |
//! | command margin | `t_sched(k+1) − cmd_arrival_ns` from sensor sample k+1 | `t_sched_ns != 0`, `cmd_arrival_ns != 0`, no deadline miss |
//! | command latency at the plant | `cmd_arrival_ns(k+1) − t_pub(k)` | `cmd_arrival_ns != 0`, sample k seen, no deadline miss |
//!
//! All histograms hold ns; the report converts. A sensor sample flagged `DEADLINE_MISSED`
//! was produced with a held command, so its `cmd_arrival_ns` is not that of command k and is
//! left out of the margin and plant-latency histograms.
//!
//! Ticks whose row cannot complete (a lost sensor sample or command) are given up, and
//! counted in `incomplete_ticks`, as soon as a later row completes or when they are more than
//! `pending_ticks` (two subscriber queues) ticks behind the newest sample: iceoryx2 delivers each service in order,
//! so a later complete row means the missing half will not come.
//!
//! The parts: `latencies` (the histograms), `rows` (pairing, rows, plot rows, indices),
//! `counts` (quality bits and flags), `process_stats` (the peers' stats over restarts).

mod counts;
mod gaps;
mod latencies;
mod process_stats;
mod rows;

/// Ticks without a command because no controller ran ([`Recorder::not_produced`]).
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct NotProduced {
    /// How many ticks.
    pub ticks: u64,
    /// The first [`MAX_LOST_RANGES`](hil_common::seq::MAX_LOST_RANGES) outages, as tick
    /// ranges `[first, last]`.
    pub ranges: Vec<[u64; 2]>,
    /// Outages beyond those (their ticks are in `ticks` all the same).
    pub more: u64,
}

impl NotProduced {
    /// The ticks `first..end` (none when `end <= first`).
    fn add(&mut self, first: u64, end: u64) {
        if end <= first {
            return;
        }
        self.ticks += end - first;
        if self.ranges.len() < hil_common::seq::MAX_LOST_RANGES {
            self.ranges.push([first, end - 1]);
        } else {
            self.more += 1;
        }
    }
}

#[cfg(test)]
pub(crate) mod tests;

pub use counts::{LoopCounts, QualityCounts};
pub use gaps::{GapSummary, TripCauses};
pub use latencies::Latencies;
pub use process_stats::{ProcessStats, ProcessTotals, source_name};
pub use rows::PLOT_ROWS;

use crate::seq::{SeqEvent, SeqTracker, ServiceCounts};
use hil_common::histogram::DEFAULT_MAX_NS;
use hil_common::samples::{
    ActuatorCommand, SensorSample, Setpoint, Stats, command_flags, quality, sensor_flags,
    stats_source,
};
use hil_common::trajectory::TrajectoryRow;
use hil_controller::indices::{PerformanceIndices, PhiParams};
use rows::{Pairing, Trajectory};
use std::collections::BTreeMap;

/// What the recorder needs to know about the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecorderConfig {
    /// Sampling period Ts of the scenario, s (row k is at t = k·Ts, whatever the time scale).
    pub ts_s: f64,
    /// (λ, Ny, d) of the generalized output φ.
    pub phi: PhiParams,
    /// Highest latency the histograms track, ns (larger values saturate and are counted).
    pub max_latency_ns: u64,
    /// How far a half-complete tick may fall behind the newest sample before it is given
    /// up, ticks.
    pub pending_ticks: u64,
    /// Wall-clock period Ts / time scale, ns (None in lockstep): the wake-up gaps of the
    /// plant and the controller are measured against it.
    pub period_ns: Option<u64>,
}

impl RecorderConfig {
    /// The pending window for subscriber queues of `queue` samples (two queues' worth).
    pub fn with_queue(mut self, queue: usize) -> Self {
        self.pending_ticks = 2 * queue as u64;
        self
    }

    /// Period `ts_s` (s) and φ parameters as given by `hil_controller::phi_params`; default
    /// histogram range and pending window.
    pub fn new(ts_s: f64, phi: PhiParams) -> Self {
        Self {
            ts_s,
            phi,
            max_latency_ns: DEFAULT_MAX_NS,
            // The monitor drains the sensor and command queues one after the other, so one
            // stream can run ahead of the other by up to a whole subscriber queue; a shorter
            // window gave up ticks whose other half was still queued (seen in lockstep at
            // ~6 kHz). Two queues' worth bounds memory against a dead peer.
            pending_ticks: 2 * hil_common::services::Qos::SENSOR
                .subscriber_buffer
                .max(hil_common::services::Qos::COMMAND.subscriber_buffer)
                as u64,
            period_ns: None,
        }
    }

    /// The same, measuring wake-up gaps against a wall-clock period of `period_ns`.
    pub fn with_period_ns(self, period_ns: Option<u64>) -> Self {
        Self { period_ns, ..self }
    }
}

/// Pairs, counts and measures every sample of one run.
#[derive(Debug, Clone)]
pub struct Recorder {
    cfg: RecorderConfig,
    sensor_seq: SeqTracker,
    command_seq: SeqTracker,
    setpoint_seq: SeqTracker,
    stats_seq: BTreeMap<u32, SeqTracker>,
    pairing: Pairing,
    trajectory: Trajectory,
    latencies: Latencies,
    gaps: gaps::Gaps,
    prev_sensor: Option<SensorSample>,
    quality: QualityCounts,
    /// The flag counts (the pairing counts incomplete ticks and late samples).
    loops: LoopCounts,
    diverged_at_k: Option<u64>,
    /// The highest tick k of a sensor sample received.
    max_sensor_k: Option<u64>,
    /// The latest publication time of a sensor sample, ns of the plant's clock.
    last_sensor_pub_ns: Option<u64>,
    end_of_run_k: Option<u64>,
    max_command_k: Option<u64>,
    /// The tick of the last command received (`None` before the first).
    last_command_k: Option<u64>,
    /// Ticks no controller answered because the controller was down (see
    /// [`Recorder::not_produced`]).
    not_produced: NotProduced,
    processes: BTreeMap<u32, ProcessStats>,
    setpoints: Vec<Setpoint>,
    /// (k, y_r) of every command flagged `SETPOINT`: where a live setpoint took effect.
    setpoints_applied: Vec<(u64, f64)>,
    first_ns: Option<u64>,
    last_ns: Option<u64>,
}

impl Recorder {
    /// An empty recorder.
    pub fn new(cfg: RecorderConfig) -> Self {
        Self {
            cfg,
            sensor_seq: SeqTracker::new(),
            command_seq: SeqTracker::new(),
            setpoint_seq: SeqTracker::new(),
            stats_seq: BTreeMap::new(),
            pairing: Pairing::new(cfg.pending_ticks),
            trajectory: Trajectory::new(cfg.ts_s, cfg.phi),
            latencies: Latencies::new(cfg.max_latency_ns),
            gaps: gaps::Gaps::new(cfg.period_ns),
            prev_sensor: None,
            quality: QualityCounts::default(),
            loops: LoopCounts::default(),
            diverged_at_k: None,
            max_sensor_k: None,
            last_sensor_pub_ns: None,
            end_of_run_k: None,
            max_command_k: None,
            last_command_k: None,
            not_produced: NotProduced::default(),
            processes: BTreeMap::new(),
            setpoints: Vec::new(),
            setpoints_applied: Vec::new(),
            first_ns: None,
            last_ns: None,
        }
    }

    /// The configuration.
    pub fn config(&self) -> &RecorderConfig {
        &self.cfg
    }

    fn saw_time(&mut self, t_ns: u64) {
        if t_ns == 0 {
            return;
        }
        self.first_ns = Some(self.first_ns.map_or(t_ns, |f| f.min(t_ns)));
        self.last_ns = Some(self.last_ns.map_or(t_ns, |l| l.max(t_ns)));
    }

    /// Take a sensor sample y(k) from the plant.
    pub fn on_sensor(&mut self, s: &SensorSample) {
        self.sensor_seq.observe(s.seq);
        self.saw_time(s.t_pub_ns);
        self.quality.count(s);
        self.max_sensor_k = Some(self.max_sensor_k.map_or(s.k, |m| m.max(s.k)));
        self.last_sensor_pub_ns = Some(
            self.last_sensor_pub_ns
                .map_or(s.t_pub_ns, |m| m.max(s.t_pub_ns)),
        );
        if s.quality & quality::DIVERGED != 0 {
            self.diverged_at_k.get_or_insert(s.k);
        }
        self.loops.count_sensor(s);
        if s.flags & sensor_flags::END_OF_RUN != 0 {
            self.end_of_run_k = Some(s.k);
        }
        self.latencies.on_sensor(s, self.prev_sensor.as_ref());
        self.gaps.on_sensor(s);
        self.prev_sensor = Some(*s);
        if let Some(c) = self.pairing.sensor(s) {
            self.complete(s, &c);
        }
    }

    /// Take a command u(k) from the controller.
    pub fn on_command(&mut self, c: &ActuatorCommand) {
        if let (SeqEvent::Restart { .. }, Some(last)) =
            (self.command_seq.observe(c.seq), self.last_command_k)
        {
            // A new controller's first command: the ticks between the last one of the
            // controller before and this one were never answered.
            self.not_produced.add(last + 1, c.k);
        }
        self.last_command_k = Some(c.k);
        self.saw_time(c.t_send_ns);
        self.latencies.on_command(c);
        self.gaps.on_command(c);
        self.loops.count_command(c);
        self.max_command_k = Some(self.max_command_k.map_or(c.k, |m| m.max(c.k)));
        if c.flags & command_flags::SETPOINT != 0 {
            self.setpoints_applied.push((c.k, c.y_r));
        }
        if let Some(s) = self.pairing.command(c) {
            self.complete(&s, c);
        }
    }

    /// Take a setpoint change.
    pub fn on_setpoint(&mut self, sp: &Setpoint) {
        self.setpoint_seq.observe(sp.seq);
        self.setpoints.push(*sp);
    }

    /// Take a stats sample from the plant or the controller.
    pub fn on_stats(&mut self, st: &Stats) {
        let ev = self.stats_seq.entry(st.source).or_default().observe(st.seq);
        self.processes
            .entry(st.source)
            .or_insert_with(|| ProcessStats::new(st))
            .observe(st, matches!(ev, SeqEvent::Restart { .. }));
    }

    /// Row k from its two halves (the pairing has closed tick k).
    fn complete(&mut self, s: &SensorSample, c: &ActuatorCommand) {
        if self.trajectory.push(s, c) {
            self.latencies.on_row(s, c);
        }
    }

    /// Completed trajectory rows not yet taken, in order of k.
    pub fn rows(&self) -> &[TrajectoryRow] {
        self.trajectory.rows()
    }

    /// Take the completed rows (the writer streams them to `trajectory.csv`).
    pub fn take_rows(&mut self) -> Vec<TrajectoryRow> {
        self.trajectory.take_rows()
    }

    /// Room for `n` more completed rows before [`Recorder::take_rows`] (the offline
    /// simulator keeps every row of its run, and knows how many).
    pub fn reserve_rows(&mut self, n: usize) {
        self.trajectory.reserve_rows(n);
    }

    /// Rows completed over the whole run.
    pub fn completed_rows(&self) -> u64 {
        self.trajectory.completed()
    }

    /// A decimated copy of the trajectory for plots (every row up to [`PLOT_ROWS`]).
    pub fn plot_rows(&self) -> &[TrajectoryRow] {
        self.trajectory.plot_rows()
    }

    /// Performance indices over the rows so far.
    pub fn indices(&self) -> PerformanceIndices {
        self.trajectory.indices()
    }

    /// The latency histograms.
    pub fn latencies(&self) -> &Latencies {
        &self.latencies
    }

    /// Wake-up gaps of (plant, controller), measured from their time stamps.
    pub fn wake_gaps(&self) -> (GapSummary, GapSummary) {
        (self.gaps.plant(), self.gaps.controller())
    }

    /// The watchdog trips seen in the sensor flags, by the stall they coincide with.
    pub fn trip_causes(&self) -> TripCauses {
        self.gaps.trip_causes()
    }

    /// Counters of every service; stats are per source (`stats/plant`, `stats/controller`).
    pub fn services(&self) -> BTreeMap<String, ServiceCounts> {
        let mut m = BTreeMap::new();
        m.insert("sensor".to_string(), self.sensor_seq.counts());
        m.insert("command".to_string(), self.command_seq.counts());
        m.insert("setpoint".to_string(), self.setpoint_seq.counts());
        for (src, t) in &self.stats_seq {
            m.insert(format!("stats/{}", source_name(*src)), t.counts());
        }
        m
    }

    /// The sequence numbers lost in gaps, per service with any (named as in
    /// [`Self::services`]).
    pub fn lost_ranges(&self) -> BTreeMap<String, crate::seq::LostRanges> {
        let mut m = BTreeMap::new();
        let mut put = |name: String, t: &SeqTracker| {
            if t.counts().lost > 0 {
                m.insert(name, t.lost_ranges().clone());
            }
        };
        put("sensor".into(), &self.sensor_seq);
        put("command".into(), &self.command_seq);
        put("setpoint".into(), &self.setpoint_seq);
        for (src, t) in &self.stats_seq {
            put(format!("stats/{}", source_name(*src)), t);
        }
        m
    }

    /// The ticks whose command was never produced because the controller was down: between
    /// the last command of a controller and the first of the one `hil run` restarted (its
    /// sequence numbers start again from 0). Nothing was published for them, so they are
    /// not lost samples; the plant held its input through them (as deadline misses).
    pub fn not_produced(&self) -> &NotProduced {
        &self.not_produced
    }

    /// The latest publication time of a sensor sample (the plant's clock), ns.
    pub fn last_sensor_pub_ns(&self) -> Option<u64> {
        self.last_sensor_pub_ns
    }

    /// Samples lost in sequence gaps, summed over every service.
    pub fn lost_samples(&self) -> u64 {
        self.services().values().map(|c| c.lost).sum()
    }

    /// Sensor samples by quality.
    pub fn quality(&self) -> QualityCounts {
        self.quality
    }

    /// The ticks the plant ran as far as the sensor samples tell: the highest tick k
    /// received + 1 (ticks whose sample was lost or skipped included); 0 before any sample.
    pub fn ticks_seen(&self) -> u64 {
        self.max_sensor_k.map_or(0, |k| k + 1)
    }

    /// Loop events from the sample flags, and the ticks the pairing gave up or saw late.
    pub fn loop_counts(&self) -> LoopCounts {
        LoopCounts {
            incomplete_ticks: self.pairing.incomplete_ticks(),
            late_samples: self.pairing.late_samples(),
            ..self.loops
        }
    }

    /// The plant's and the controller's stats, by source.
    pub fn processes(&self) -> &BTreeMap<u32, ProcessStats> {
        &self.processes
    }

    /// Stats of one process, if it sent any.
    pub fn process(&self, source: u32) -> Option<&ProcessStats> {
        self.processes.get(&source)
    }

    /// Deadline misses: the plant's own count, or the number of flagged sensor samples if
    /// that is higher (the plant's last stats may predate the end of the run).
    pub fn deadline_misses(&self) -> u64 {
        let plant = self
            .process(stats_source::PLANT)
            .map_or(0, |p| p.totals.deadline_misses);
        plant.max(self.loops.deadline_missed_flags)
    }

    /// Stale commands discarded by the plant (its stats).
    pub fn stale_commands(&self) -> u64 {
        self.process(stats_source::PLANT)
            .map_or(0, |p| p.totals.stale_commands)
    }

    /// Inputs rejected by the plant and the controller (their stats).
    pub fn rejected_inputs(&self) -> u64 {
        self.processes
            .values()
            .map(|p| p.totals.rejected_inputs)
            .sum()
    }

    /// Time of the first sample flagged `DIVERGED`, s (k·Ts, as in the `t` column).
    pub fn diverged_at_s(&self) -> Option<f64> {
        self.diverged_at_k
            .map(|k| hil_common::scenario::sample_time(k, self.cfg.ts_s))
    }

    /// Setpoint changes received, in order.
    pub fn setpoints(&self) -> &[Setpoint] {
        &self.setpoints
    }

    /// (k, y_r) of each command that took a live setpoint into use, in order.
    pub fn setpoints_applied(&self) -> &[(u64, f64)] {
        &self.setpoints_applied
    }

    /// Tick of the `END_OF_RUN` sensor sample, once seen.
    pub fn end_of_run(&self) -> Option<u64> {
        self.end_of_run_k
    }

    /// The `END_OF_RUN` sensor sample and the command answering it have both been seen.
    pub fn run_complete(&self) -> bool {
        matches!((self.end_of_run_k, self.max_command_k), (Some(e), Some(c)) if c >= e)
    }

    /// A process sent stats but not yet its final stats sample.
    pub fn stats_pending(&self) -> bool {
        self.processes.values().any(|p| !p.final_seen)
    }

    /// Both the plant and the controller have sent their final stats sample.
    pub fn peers_finished(&self) -> bool {
        [stats_source::PLANT, stats_source::CONTROLLER]
            .iter()
            .all(|s| self.process(*s).is_some_and(|p| p.final_seen))
    }

    /// First and last sample time stamps seen (sensor publish, command send), CLOCK_MONOTONIC ns.
    pub fn time_span_ns(&self) -> Option<(u64, u64)> {
        self.first_ns.zip(self.last_ns)
    }
}
