//! The recorder: everything the monitor learns from the samples, without any I/O.
//!
//! It pairs sensor sample k with command k into trajectory row k (t = k·Ts rounded to the ns
//! as in every `t` column, y_r, u and Δu from the command, y from the sensor), keeps the
//! rows in order of k, feeds them to the live [`IndexAccumulator`], and measures the loop:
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

use crate::seq::{SeqEvent, SeqTracker, ServiceCounts};
use hil_common::histogram::{DEFAULT_MAX_NS, LatencyHistogram};
use hil_common::samples::{
    ActuatorCommand, SensorSample, Setpoint, Stats, command_flags, quality, sensor_flags,
    stats_source,
};
use hil_common::trajectory::TrajectoryRow;

/// Most rows kept for the plots; beyond, every other one is dropped and the stride doubled.
pub const PLOT_ROWS: usize = 20_000;
use hil_controller::indices::{IndexAccumulator, PerformanceIndices, PhiParams};
use serde::{Deserialize, Serialize};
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
}

impl RecorderConfig {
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
        }
    }
}

/// The loop's latency histograms, all in ns.
#[derive(Debug, Clone)]
pub struct Latencies {
    /// `command.t_send_ns − sensor.t_pub_ns` of each complete tick.
    pub sensor_to_command: LatencyHistogram,
    /// `command.compute_ns` of each command.
    pub control_law: LatencyHistogram,
    /// `sensor.t_pub_ns − sensor.t_sched_ns` (not in lockstep).
    pub tick_lateness: LatencyHistogram,
    /// `t_sched(k+1) − cmd_arrival_ns`: how early command k reached the plant.
    pub command_margin: LatencyHistogram,
    /// `cmd_arrival_ns(k+1) − t_pub(k)`: sensor publish to command arrival, at the plant.
    pub command_latency: LatencyHistogram,
}

impl Latencies {
    fn new(max_ns: u64) -> Self {
        Self {
            sensor_to_command: LatencyHistogram::new(max_ns),
            control_law: LatencyHistogram::new(max_ns),
            tick_lateness: LatencyHistogram::new(max_ns),
            command_margin: LatencyHistogram::new(max_ns),
            command_latency: LatencyHistogram::new(max_ns),
        }
    }
}

/// Sensor samples by [`quality`] bit, in samples.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct QualityCounts {
    /// Samples with any quality bit set.
    pub bad: u64,
    /// `BAD_READ`.
    pub bad_read: u64,
    /// `OUT_OF_RANGE`.
    pub out_of_range: u64,
    /// `DIVERGED`.
    pub diverged: u64,
}

/// Loop events counted from the flags of the samples.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct LoopCounts {
    /// Sensor samples flagged `DEADLINE_MISSED`.
    pub deadline_missed_flags: u64,
    /// Sensor samples flagged `SAFE_STATE` (watchdog holding the actuator).
    pub safe_state_samples: u64,
    /// Commands flagged `HELD`.
    pub held_commands: u64,
    /// Commands flagged `SATURATED`.
    pub saturated_commands: u64,
    /// Ticks without a row (their sensor sample or command never came), ticks.
    pub incomplete_ticks: u64,
    /// Samples for a tick whose row was already written or given up.
    pub late_samples: u64,
}

/// Cumulative counters of one process over all its incarnations.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ProcessTotals {
    /// Ticks (plant) or iterations (controller).
    pub iterations: u64,
    /// Commands that missed their deadline (plant).
    pub deadline_misses: u64,
    /// Commands that arrived too late and were discarded (plant).
    pub stale_commands: u64,
    /// Input samples rejected.
    pub rejected_inputs: u64,
    /// Sequence gaps seen on the process's input service, samples.
    pub lost_inputs: u64,
    /// Largest control-law cost, ns (controller).
    pub compute_ns_max: u64,
    /// Watchdog trips to the safe state (plant): the alarm.
    #[serde(default)]
    pub watchdog_trips: u64,
    /// Periods in the safe state (plant).
    #[serde(default)]
    pub safe_periods: u64,
    /// Commands clamped to the actuator range (plant).
    #[serde(default)]
    pub clamped_commands: u64,
    /// Deadline misses caused by the plant's own lateness (plant).
    #[serde(default)]
    pub misses_plant_late: u64,
    /// Deadline misses caused by a missing or late command (plant).
    #[serde(default)]
    pub misses_command_late: u64,
    /// Host stalls seen by the plant (plant).
    #[serde(default)]
    pub host_stalls: u64,
    /// Longest host stall, ns (plant).
    #[serde(default)]
    pub stall_longest_ns: u64,
    /// Sum of the host stalls, ns (plant).
    #[serde(default)]
    pub stall_total_ns: u64,
    /// Ticks skipped by the `skip` overrun policy (plant).
    #[serde(default)]
    pub skipped_ticks: u64,
}

impl ProcessTotals {
    fn of(s: &Stats) -> Self {
        Self {
            iterations: s.iterations,
            deadline_misses: s.deadline_misses,
            stale_commands: s.stale_commands,
            rejected_inputs: s.rejected_inputs,
            lost_inputs: s.lost_inputs,
            compute_ns_max: s.compute_ns_max,
            watchdog_trips: s.watchdog_trips,
            safe_periods: s.safe_periods,
            clamped_commands: s.clamped_commands,
            misses_plant_late: s.misses_plant_late,
            misses_command_late: s.misses_command_late,
            host_stalls: s.host_stalls,
            stall_longest_ns: s.stall_longest_ns,
            stall_total_ns: s.stall_total_ns,
            skipped_ticks: s.skipped_ticks,
        }
    }

    fn plus(self, o: Self) -> Self {
        Self {
            iterations: self.iterations + o.iterations,
            deadline_misses: self.deadline_misses + o.deadline_misses,
            stale_commands: self.stale_commands + o.stale_commands,
            rejected_inputs: self.rejected_inputs + o.rejected_inputs,
            lost_inputs: self.lost_inputs + o.lost_inputs,
            compute_ns_max: self.compute_ns_max.max(o.compute_ns_max),
            watchdog_trips: self.watchdog_trips + o.watchdog_trips,
            safe_periods: self.safe_periods + o.safe_periods,
            clamped_commands: self.clamped_commands + o.clamped_commands,
            misses_plant_late: self.misses_plant_late + o.misses_plant_late,
            misses_command_late: self.misses_command_late + o.misses_command_late,
            host_stalls: self.host_stalls + o.host_stalls,
            stall_longest_ns: self.stall_longest_ns.max(o.stall_longest_ns),
            stall_total_ns: self.stall_total_ns + o.stall_total_ns,
            skipped_ticks: self.skipped_ticks + o.skipped_ticks,
        }
    }
}

/// What the stats service told about one process.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ProcessStats {
    /// Stats samples received.
    pub samples: u64,
    /// Restarts of the process (its stats sequence went back to 0).
    pub restarts: u64,
    /// The final stats sample of the current incarnation was seen.
    pub final_seen: bool,
    /// Counters summed over every incarnation.
    pub totals: ProcessTotals,
    /// The latest stats sample as sent.
    pub last: Stats,
    /// Totals of the incarnations before the current one.
    #[serde(skip)]
    earlier: ProcessTotals,
}

/// Name of a [`stats_source`] value in reports.
pub fn source_name(source: u32) -> String {
    match source {
        stats_source::PLANT => "plant".into(),
        stats_source::CONTROLLER => "controller".into(),
        n => format!("source-{n}"),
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
    pending_sensors: BTreeMap<u64, SensorSample>,
    pending_commands: BTreeMap<u64, ActuatorCommand>,
    /// Rows for ticks below this are written or given up.
    next_k: u64,
    /// Completed rows not yet taken by the writer ([`Recorder::take_rows`]).
    rows: Vec<TrajectoryRow>,
    /// Rows completed over the run.
    completed: u64,
    /// Every `plot_stride`-th row, at most [`PLOT_ROWS`] of them, for the plots: memory stays
    /// bounded over an hours-long soak while the CSV keeps every row.
    plot_rows: Vec<TrajectoryRow>,
    plot_stride: u64,
    indices: IndexAccumulator,
    latencies: Latencies,
    prev_sensor: Option<SensorSample>,
    quality: QualityCounts,
    loops: LoopCounts,
    diverged_at_k: Option<u64>,
    end_of_run_k: Option<u64>,
    max_command_k: Option<u64>,
    processes: BTreeMap<u32, ProcessStats>,
    setpoints: Vec<Setpoint>,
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
            pending_sensors: BTreeMap::new(),
            pending_commands: BTreeMap::new(),
            next_k: 0,
            rows: Vec::new(),
            completed: 0,
            plot_rows: Vec::new(),
            plot_stride: 1,
            indices: IndexAccumulator::new(cfg.phi),
            latencies: Latencies::new(cfg.max_latency_ns),
            prev_sensor: None,
            quality: QualityCounts::default(),
            loops: LoopCounts::default(),
            diverged_at_k: None,
            end_of_run_k: None,
            max_command_k: None,
            processes: BTreeMap::new(),
            setpoints: Vec::new(),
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

        if s.quality != quality::GOOD {
            self.quality.bad += 1;
        }
        if s.quality & quality::BAD_READ != 0 {
            self.quality.bad_read += 1;
        }
        if s.quality & quality::OUT_OF_RANGE != 0 {
            self.quality.out_of_range += 1;
        }
        if s.quality & quality::DIVERGED != 0 {
            self.quality.diverged += 1;
            self.diverged_at_k.get_or_insert(s.k);
        }
        let missed = s.flags & sensor_flags::DEADLINE_MISSED != 0;
        if missed {
            self.loops.deadline_missed_flags += 1;
        }
        if s.flags & sensor_flags::SAFE_STATE != 0 {
            self.loops.safe_state_samples += 1;
        }
        if s.flags & sensor_flags::END_OF_RUN != 0 {
            self.end_of_run_k = Some(s.k);
        }

        let lockstep = s.t_sched_ns == 0;
        if !lockstep {
            self.latencies
                .tick_lateness
                .record_between(s.t_sched_ns, s.t_pub_ns);
        }
        if s.cmd_arrival_ns != 0 && !missed {
            if !lockstep {
                self.latencies
                    .command_margin
                    .record_between(s.cmd_arrival_ns, s.t_sched_ns);
            }
            if let Some(prev) = self.prev_sensor.filter(|p| p.k + 1 == s.k) {
                self.latencies
                    .command_latency
                    .record_between(prev.t_pub_ns, s.cmd_arrival_ns);
            }
        }
        self.prev_sensor = Some(*s);

        if s.k < self.next_k {
            self.loops.late_samples += 1;
        } else if let Some(c) = self.pending_commands.remove(&s.k) {
            self.complete(s, &c);
        } else {
            self.pending_sensors.insert(s.k, *s);
        }
        self.give_up_behind(s.k);
    }

    /// Take a command u(k) from the controller.
    pub fn on_command(&mut self, c: &ActuatorCommand) {
        self.command_seq.observe(c.seq);
        self.saw_time(c.t_send_ns);
        self.latencies.control_law.record(c.compute_ns);
        if c.flags & command_flags::HELD != 0 {
            self.loops.held_commands += 1;
        }
        if c.flags & command_flags::SATURATED != 0 {
            self.loops.saturated_commands += 1;
        }
        self.max_command_k = Some(self.max_command_k.map_or(c.k, |m| m.max(c.k)));

        if c.k < self.next_k {
            self.loops.late_samples += 1;
        } else if let Some(s) = self.pending_sensors.remove(&c.k) {
            self.complete(&s, c);
        } else {
            self.pending_commands.insert(c.k, *c);
        }
        self.give_up_behind(c.k);
    }

    /// Take a setpoint change.
    pub fn on_setpoint(&mut self, sp: &Setpoint) {
        self.setpoint_seq.observe(sp.seq);
        self.setpoints.push(*sp);
    }

    /// Take a stats sample from the plant or the controller.
    pub fn on_stats(&mut self, st: &Stats) {
        let ev = self.stats_seq.entry(st.source).or_default().observe(st.seq);
        let p = self.processes.entry(st.source).or_insert(ProcessStats {
            samples: 0,
            restarts: 0,
            final_seen: false,
            totals: ProcessTotals::default(),
            last: *st,
            earlier: ProcessTotals::default(),
        });
        if let SeqEvent::Restart { .. } = ev {
            p.restarts += 1;
            p.earlier = p.earlier.plus(ProcessTotals::of(&p.last));
        }
        p.samples += 1;
        p.last = *st;
        p.final_seen = st.final_sample != 0;
        p.totals = p.earlier.plus(ProcessTotals::of(st));
    }

    /// Row k from its two halves, after giving up every earlier tick still open.
    fn complete(&mut self, s: &SensorSample, c: &ActuatorCommand) {
        let k = s.k;
        self.skip_to(k);
        if s.quality & quality::DIVERGED != 0 {
            // The plant's last word after a divergence (its y is the last good one): no row,
            // as the offline simulator writes none.
            self.next_k = k + 1;
            return;
        }
        let row = TrajectoryRow {
            t: hil_common::scenario::sample_time(k, self.cfg.ts_s),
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
        self.latencies
            .sensor_to_command
            .record_between(s.t_pub_ns, c.t_send_ns);
        self.next_k = k + 1;
    }

    /// Give up every tick below `k`.
    fn skip_to(&mut self, k: u64) {
        if k <= self.next_k {
            return;
        }
        self.loops.incomplete_ticks += k - self.next_k;
        self.next_k = k;
        self.pending_sensors = self.pending_sensors.split_off(&k);
        self.pending_commands = self.pending_commands.split_off(&k);
    }

    /// Give up ticks more than `pending_ticks` behind the newest tick `k`.
    fn give_up_behind(&mut self, k: u64) {
        if let Some(limit) = k.checked_sub(self.cfg.pending_ticks) {
            self.skip_to(limit);
        }
    }

    /// Completed trajectory rows not yet taken, in order of k.
    pub fn rows(&self) -> &[TrajectoryRow] {
        &self.rows
    }

    /// Take the completed rows (the writer streams them to `trajectory.csv`).
    pub fn take_rows(&mut self) -> Vec<TrajectoryRow> {
        std::mem::take(&mut self.rows)
    }

    /// Rows completed over the whole run.
    pub fn completed_rows(&self) -> u64 {
        self.completed
    }

    /// A decimated copy of the trajectory for plots (every row up to [`PLOT_ROWS`]).
    pub fn plot_rows(&self) -> &[TrajectoryRow] {
        &self.plot_rows
    }

    /// Performance indices over the rows so far.
    pub fn indices(&self) -> PerformanceIndices {
        self.indices.finish()
    }

    /// The latency histograms.
    pub fn latencies(&self) -> &Latencies {
        &self.latencies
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

    /// Samples lost in sequence gaps, summed over every service.
    pub fn lost_samples(&self) -> u64 {
        self.services().values().map(|c| c.lost).sum()
    }

    /// Sensor samples by quality.
    pub fn quality(&self) -> QualityCounts {
        self.quality
    }

    /// Loop events from the sample flags.
    pub fn loop_counts(&self) -> LoopCounts {
        self.loops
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

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// A live tick k: scheduled at 1 s + k·10 ms, published `late` ns after, command sent
    /// `s2c` ns after the publish, arriving at the plant `arrive` ns after the publish.
    pub(crate) struct Tick {
        pub k: u64,
        pub late: u64,
        pub s2c: u64,
        pub arrive: u64,
    }

    pub(crate) const T0: u64 = 1_000_000_000;
    pub(crate) const PERIOD: u64 = 10_000_000;

    pub(crate) fn sensor(k: u64, seq: u64, late: u64, prev_arrival: u64) -> SensorSample {
        SensorSample {
            seq,
            k,
            t_sched_ns: T0 + k * PERIOD,
            t_pub_ns: T0 + k * PERIOD + late,
            cmd_arrival_ns: prev_arrival,
            y: 0.5 * k as f64,
            u_applied: 0.0,
            quality: quality::GOOD,
            flags: 0,
        }
    }

    pub(crate) fn command(s: &SensorSample, seq: u64, s2c: u64) -> ActuatorCommand {
        ActuatorCommand {
            seq,
            k: s.k,
            t_recv_ns: s.t_pub_ns + s2c / 2,
            compute_ns: 1_000 + s.k,
            t_send_ns: s.t_pub_ns + s2c,
            u: s.k as f64,
            du: 1.0,
            y_r: 1.0,
            flags: 0,
            _pad: 0,
        }
    }

    /// Feed ticks 0..n in the live order (sensor k, command k), with the given latencies.
    pub(crate) fn feed(rec: &mut Recorder, ticks: &[Tick]) {
        let mut prev_arrival = 0;
        for t in ticks {
            let s = sensor(t.k, t.k, t.late, prev_arrival);
            let c = command(&s, t.k, t.s2c);
            rec.on_sensor(&s);
            rec.on_command(&c);
            prev_arrival = s.t_pub_ns + t.arrive;
        }
    }

    fn cfg() -> RecorderConfig {
        RecorderConfig::new(
            0.3,
            PhiParams {
                lambda: 0.0,
                ny: 1,
                d: 1,
            },
        )
    }

    #[test]
    fn pairs_ticks_into_rows_in_order() {
        let mut rec = Recorder::new(cfg());
        let ticks: Vec<Tick> = (0..5)
            .map(|k| Tick {
                k,
                late: 100_000,
                s2c: 30_000,
                arrive: 40_000,
            })
            .collect();
        feed(&mut rec, &ticks);
        let rows = rec.rows();
        assert_eq!(rows.len(), 5);
        for (k, r) in rows.iter().enumerate() {
            assert_eq!(r.t, hil_common::scenario::sample_time(k as u64, 0.3));
            assert_eq!(r.y, 0.5 * k as f64);
            assert_eq!(r.u, k as f64);
            assert_eq!((r.y_r, r.du), (1.0, 1.0));
        }
        let ix = rec.indices();
        assert_eq!(ix.samples, 5);
        // e = 1 − 0.5k for k = 0..4: 1, 0.5, 0, −0.5, −1
        assert_eq!(ix.iae, 3.0);
        assert_eq!(ix.ise, 2.5);
        assert_eq!(ix.tvc, 5.0);
        assert_eq!(ix.isu, 30.0);
        assert_eq!(rec.lost_samples(), 0);
        assert_eq!(rec.loop_counts().incomplete_ticks, 0);
    }

    #[test]
    fn memory_stays_bounded_over_a_long_run() {
        let mut rec = Recorder::new(cfg());
        let n = 3 * PLOT_ROWS as u64 + 7;
        for k in 0..n {
            let s = sensor(k, k, 0, 0);
            rec.on_sensor(&s);
            rec.on_command(&command(&s, k, 10));
            if k % 100 == 0 {
                rec.take_rows();
            }
        }
        assert_eq!(rec.completed_rows(), n);
        assert!(rec.rows().len() < 100, "the writer takes the rows");
        let p = rec.plot_rows();
        assert!(
            p.len() <= PLOT_ROWS && p.len() > PLOT_ROWS / 4,
            "{}",
            p.len()
        );
        assert!(
            p.windows(2).all(|w| w[1].t > w[0].t),
            "plot rows stay in order"
        );
        assert_eq!(p[0].t, 0.0);
    }

    #[test]
    fn a_command_before_its_sensor_still_pairs() {
        let mut rec = Recorder::new(cfg());
        let s0 = sensor(0, 0, 0, 0);
        let s1 = sensor(1, 1, 0, 0);
        rec.on_command(&command(&s0, 0, 10));
        rec.on_command(&command(&s1, 1, 10));
        assert!(rec.rows().is_empty());
        rec.on_sensor(&s0);
        rec.on_sensor(&s1);
        assert_eq!(rec.rows().len(), 2);
        assert_eq!(rec.rows()[1].t, 0.3);
    }

    #[test]
    fn lost_halves_give_up_their_tick_and_count_gaps() {
        let mut rec = Recorder::new(cfg());
        let s: Vec<SensorSample> = (0..6).map(|k| sensor(k, k, 0, 0)).collect();
        rec.on_sensor(&s[0]);
        rec.on_command(&command(&s[0], 0, 10));
        // Sensor 1 arrives, its command (seq 1) is lost.
        rec.on_sensor(&s[1]);
        // Sensor 2 (seq 2) is lost; command 2 (seq 2) arrives.
        rec.on_command(&command(&s[2], 2, 10));
        rec.on_sensor(&s[3]);
        rec.on_command(&command(&s[3], 3, 10));
        // Row 3 completes: ticks 1 and 2 are given up.
        let ks: Vec<f64> = rec.rows().iter().map(|r| r.t / 0.3).collect();
        assert_eq!(ks.len(), 2);
        assert!((ks[1] - 3.0).abs() < 1e-12);
        assert_eq!(rec.loop_counts().incomplete_ticks, 2);
        assert_eq!(rec.services()["sensor"].lost, 1);
        assert_eq!(rec.services()["command"].lost, 1);
        assert_eq!(rec.lost_samples(), 2);
        // A late command for a given-up tick is counted, not written.
        rec.on_command(&command(&s[1], 4, 10));
        assert_eq!(rec.rows().len(), 2);
        assert_eq!(rec.loop_counts().late_samples, 1);
    }

    #[test]
    fn a_silent_controller_does_not_grow_the_pending_set_forever() {
        let mut c = cfg();
        c.pending_ticks = 4;
        let mut rec = Recorder::new(c);
        for k in 0..20 {
            rec.on_sensor(&sensor(k, k, 0, 0));
        }
        assert!(rec.pending_sensors.len() <= 5);
        // Newest tick 19: ticks 0..15 are more than 4 behind and given up.
        assert_eq!(rec.loop_counts().incomplete_ticks, 15);
        assert!(rec.rows().is_empty());
    }

    #[test]
    fn a_restarted_controller_is_not_a_gap() {
        let mut rec = Recorder::new(cfg());
        for k in 0..4u64 {
            let s = sensor(k, k, 0, 0);
            rec.on_sensor(&s);
            // The controller restarts after tick 1: its seq counts from 0 again.
            let seq = if k < 2 { k } else { k - 2 };
            rec.on_command(&command(&s, seq, 10));
        }
        assert_eq!(rec.rows().len(), 4);
        assert_eq!(rec.services()["command"].restarts, 1);
        assert_eq!(rec.lost_samples(), 0);
    }

    #[test]
    fn latencies_from_known_time_stamps() {
        let mut rec = Recorder::new(cfg());
        // Tick lateness 100 µs, sensor-to-command 20..=119 µs, arrival 50 µs after publish.
        let ticks: Vec<Tick> = (0..100)
            .map(|k| Tick {
                k,
                late: 100_000,
                s2c: 20_000 + k * 1_000,
                arrive: 50_000,
            })
            .collect();
        feed(&mut rec, &ticks);
        let l = rec.latencies();
        let close = |a: f64, b: f64| (a - b).abs() <= b * 1e-3;
        let s2c = l.sensor_to_command.summary(hil_common::histogram::Unit::Us);
        assert_eq!(s2c.count, 100);
        assert!(close(s2c.p50, 69.0), "{s2c:?}");
        assert!(close(s2c.p90, 109.0), "{s2c:?}");
        assert!(close(s2c.p99, 118.0), "{s2c:?}");
        assert_eq!(s2c.max, 119.0);
        let late = l.tick_lateness.summary(hil_common::histogram::Unit::Us);
        assert_eq!(late.count, 100);
        assert!(close(late.p50, 100.0) && close(late.max, 100.0));
        // Margin of command k: t_sched(k+1) − (t_pub(k) + 50 µs) = 10 ms − 150 µs.
        let m = l.command_margin.summary(hil_common::histogram::Unit::Us);
        assert_eq!(m.count, 99);
        assert!(close(m.p50, 9_850.0), "{m:?}");
        let cl = l.command_latency.summary(hil_common::histogram::Unit::Us);
        assert_eq!(cl.count, 99);
        assert!(close(cl.p99, 50.0), "{cl:?}");
        let law = l.control_law.summary(hil_common::histogram::Unit::Ns);
        assert_eq!(law.count, 100);
        assert_eq!(law.max, 1_099.0);
    }

    #[test]
    fn lockstep_has_no_tick_lateness() {
        let mut rec = Recorder::new(cfg());
        for k in 0..3 {
            let mut s = sensor(k, k, 0, if k > 0 { 5_000 } else { 0 });
            s.t_sched_ns = 0;
            s.t_pub_ns = 1_000 * (k + 1);
            rec.on_sensor(&s);
            rec.on_command(&command(&s, k, 10));
        }
        assert_eq!(rec.latencies().tick_lateness.count(), 0);
        assert_eq!(rec.latencies().command_margin.count(), 0);
        assert_eq!(rec.latencies().command_latency.count(), 2);
        assert_eq!(rec.rows().len(), 3);
    }

    #[test]
    fn flags_quality_and_end_of_run() {
        let mut rec = Recorder::new(cfg());
        let mut s0 = sensor(0, 0, 0, 0);
        s0.quality = quality::BAD_READ;
        let mut s1 = sensor(1, 1, 0, 123);
        s1.flags = sensor_flags::DEADLINE_MISSED;
        let mut s2 = sensor(2, 2, 0, 0);
        s2.quality = quality::DIVERGED | quality::OUT_OF_RANGE;
        s2.flags = sensor_flags::END_OF_RUN | sensor_flags::SAFE_STATE;
        for s in [s0, s1] {
            rec.on_sensor(&s);
            rec.on_command(&command(&s, s.k, 10));
        }
        assert!(rec.end_of_run().is_none());
        rec.on_sensor(&s2);
        assert_eq!(rec.end_of_run(), Some(2));
        assert!(!rec.run_complete());
        let mut c2 = command(&s2, 2, 10);
        c2.flags = command_flags::HELD | command_flags::SATURATED;
        rec.on_command(&c2);
        assert!(rec.run_complete());
        let q = rec.quality();
        assert_eq!(
            (q.bad, q.bad_read, q.out_of_range, q.diverged),
            (2, 1, 1, 1)
        );
        assert_eq!(rec.diverged_at_s(), Some(0.6));
        let lc = rec.loop_counts();
        assert_eq!(lc.deadline_missed_flags, 1);
        assert_eq!(lc.safe_state_samples, 1);
        assert_eq!((lc.held_commands, lc.saturated_commands), (1, 1));
        assert_eq!(rec.deadline_misses(), 1);
        // The flagged sample's arrival stamp is not command 0's: left out.
        assert_eq!(rec.latencies().command_margin.count(), 0);
    }

    #[test]
    fn process_stats_sum_over_restarts() {
        let mut rec = Recorder::new(cfg());
        let st = |seq, source, misses, stale, rejected, final_sample| Stats {
            seq,
            source,
            deadline_misses: misses,
            stale_commands: stale,
            rejected_inputs: rejected,
            final_sample,
            ..Default::default()
        };
        rec.on_stats(&st(0, stats_source::PLANT, 1, 0, 0, 0));
        rec.on_stats(&st(0, stats_source::CONTROLLER, 0, 0, 2, 0));
        rec.on_stats(&st(1, stats_source::PLANT, 3, 1, 0, 0));
        // The controller restarts: its counters start over.
        rec.on_stats(&st(0, stats_source::CONTROLLER, 0, 0, 1, 0));
        rec.on_stats(&st(2, stats_source::PLANT, 4, 2, 0, 1));
        assert!(!rec.peers_finished());
        rec.on_stats(&st(1, stats_source::CONTROLLER, 0, 0, 5, 1));
        assert!(rec.peers_finished());
        assert_eq!(rec.deadline_misses(), 4);
        assert_eq!(rec.stale_commands(), 2);
        assert_eq!(rec.rejected_inputs(), 2 + 5);
        assert_eq!(rec.process(stats_source::CONTROLLER).unwrap().restarts, 1);
        // Per-source tracking: the two publishers' seqs do not look like gaps.
        assert_eq!(rec.lost_samples(), 0);
        assert_eq!(rec.services()["stats/plant"].received, 3);
        assert_eq!(rec.services()["stats/controller"].restarts, 1);
    }
}
