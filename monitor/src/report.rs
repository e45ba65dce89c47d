//! `report.json` and `report.md`: the digest of one run.
//!
//! [`Report`] is plain data (serde), built from a [`Recorder`] and the run's [`RunMeta`].
//! Latencies are in the unit their field name ends with (`_us`, `_ns`); an entry with
//! `count == 0` had nothing to measure (e.g. tick lateness in lockstep) and reads 0.

use crate::good_samples::GoodSamples;
use crate::output::OutputFailure;
use crate::recorder::{
    GapSummary, LoopCounts, ProcessStats, QualityCounts, Recorder, TripCauses, source_name,
};
use crate::seq::{LostRanges, ServiceCounts};
use hil_common::Scenario;
use hil_common::histogram::{LatencyHistogram, Summary, Unit};
use hil_common::rt::RtObtained;
use hil_common::samples::{Setpoint, Stats};
/// How the stack keeps time: the workspace's one [`TimeMode`], re-exported where it was.
pub use hil_common::time_mode::TimeMode;
use hil_controller::indices::PerformanceIndices;
/// (λ, Ny, d) of φ; defined beside the indices, re-exported where it always was.
pub use hil_controller::indices::PhiParams;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::SystemTime;

/// The workspace's one UTC formatter, re-exported where it always was.
pub use hil_common::utc::rfc3339_utc;

/// What the report says about the run besides the recorded data.
#[derive(Debug, Clone, PartialEq)]
pub struct RunMeta {
    /// Scenario name.
    pub scenario: String,
    /// The stack's name (`--stack`).
    pub stack: String,
    /// The scenario's plant kind (`cstr`, `cstr-rk4`, `modbus`, `fmu`, `carma`).
    pub plant_kind: String,
    /// The share of ticks that must have had a good sensor sample (`[monitor]
    /// min_good_fraction`), in [0, 1].
    pub min_good_fraction: f64,
    /// Control law (`uhpc`, `gpc`, ...).
    pub law: String,
    /// Time mode of the stack.
    pub time_mode: TimeMode,
    /// Scenario sampling period Ts, s.
    pub ts_s: f64,
    /// Samples the scenario asks for.
    pub expected_samples: u64,
    /// φ parameters.
    pub phi: PhiParams,
    /// The real-time settings the monitor itself obtained.
    pub monitor_rt: Option<RtObtained>,
}

impl RunMeta {
    /// From a scenario run on `stack`, the time mode and
    /// `hil_controller::phi_params(scenario)`.
    pub fn from_scenario(sc: &Scenario, stack: &str, time_mode: TimeMode, phi: PhiParams) -> Self {
        Self {
            scenario: sc.name.clone(),
            stack: stack.to_string(),
            plant_kind: sc.plant.kind.as_str().to_string(),
            min_good_fraction: sc.monitor.min_good_fraction(),
            law: sc.controller.law.as_str().to_string(),
            time_mode,
            ts_s: sc.ts,
            expected_samples: sc.samples,
            phi,
            monitor_rt: None,
        }
    }
}

/// One process in `report.json` (`processes.<name>`): its stats (plant and controller; the
/// monitor sends none) and the real-time settings it runs with.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProcessReport {
    /// What its stats samples said.
    #[serde(flatten)]
    pub stats: Option<ProcessStats>,
    /// `{policy, priority, cpus, memory_locked, timer_slack_ns}` (null if not reported).
    pub rt: Option<RtObtained>,
}

/// Why the monitor stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EndReason {
    /// The `END_OF_RUN` sensor sample and its command were seen.
    EndOfRun,
    /// `END_OF_RUN` was seen, but its command did not come within the grace time.
    EndOfRunWithoutCommand,
    /// Plant and controller sent their final stats without an `END_OF_RUN` sample.
    PeersFinished,
    /// The loop's processes were gone before this monitor saw the end of the run (a
    /// monitor restarted as the run ended): what they published after it died and before
    /// it subscribed again is counted lost.
    LoopGone,
    /// SIGINT or SIGTERM.
    Signal,
    /// The transport failed (see `error`).
    TransportError,
}

impl EndReason {
    /// Kebab-case name, as in the JSON.
    pub fn as_str(self) -> &'static str {
        match self {
            EndReason::EndOfRun => "end-of-run",
            EndReason::EndOfRunWithoutCommand => "end-of-run-without-command",
            EndReason::PeersFinished => "peers-finished",
            EndReason::LoopGone => "loop-gone",
            EndReason::Signal => "signal",
            EndReason::TransportError => "transport-error",
        }
    }
}

/// One latency distribution in the report.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LatencyEntry {
    /// p50, p90, p99, p999, max, count, mean.
    #[serde(flatten)]
    pub summary: Summary,
    /// Smallest value (exact; negative values are possible for differences of time stamps).
    pub min: f64,
    /// Values above the histogram's range (recorded as its maximum).
    pub saturated: u64,
    /// Negative values (recorded as 0).
    pub below_zero: u64,
}

impl LatencyEntry {
    /// Digest of `h` in `unit`.
    pub fn of(h: &LatencyHistogram, unit: Unit) -> Self {
        Self {
            summary: h.summary(unit),
            min: h.min_ns().map_or(0.0, |v| unit.from_ns(v as f64)),
            saturated: h.saturated(),
            below_zero: h.below_zero(),
        }
    }
}

/// The loop's latencies (see [`crate::recorder`] for the definitions).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LatencyReport {
    /// Sensor publish to command send, µs.
    pub sensor_to_command_us: LatencyEntry,
    /// Control-law cost, ns.
    pub control_law_ns: LatencyEntry,
    /// Plant publish after the scheduled tick time, µs (empty in lockstep).
    pub tick_lateness_us: LatencyEntry,
    /// Command arrival before the next tick, µs (empty in lockstep).
    pub command_margin_us: LatencyEntry,
    /// Sensor publish to command arrival, measured at the plant, µs.
    pub command_latency_us: LatencyEntry,
}

/// Everything `report.json` holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Report {
    /// Scenario name.
    pub scenario: String,
    /// The stack the run ran on.
    #[serde(default)]
    pub stack: String,
    /// The scenario's plant kind (`cstr`, `cstr-rk4`, `modbus`, `fmu`, `carma`); `hil run`
    /// adds the plant's own account as `plant` (a Modbus device's counters, an FMU's identity).
    #[serde(default)]
    pub plant_kind: String,
    /// Control law.
    pub law: String,
    /// `real-time`, `scaled` or `lockstep` ([`TimeMode::name`]).
    pub time_mode: String,
    /// Speed-up factor: 1 in real time, null in lockstep.
    pub time_scale: Option<f64>,
    /// Scenario sampling period Ts, s.
    pub ts_s: f64,
    /// Wall-clock period Ts / time_scale, s, as the plant runs it (rounded to the ns; null
    /// in lockstep).
    pub period_s: Option<f64>,
    /// When the monitor started, UTC (RFC 3339).
    pub start_time: String,
    /// When the monitor finished, UTC (RFC 3339).
    pub end_time: String,
    /// Seconds from start to end, wall clock.
    pub wall_time_s: f64,
    /// First sample time stamp seen, CLOCK_MONOTONIC ns.
    pub first_sample_ns: Option<u64>,
    /// Last sample time stamp seen, CLOCK_MONOTONIC ns.
    pub last_sample_ns: Option<u64>,
    /// Why the monitor stopped.
    pub end_reason: EndReason,
    /// What failed, if the end reason is an error.
    pub error: Option<String>,
    /// Samples the scenario asked for.
    pub expected_samples: u64,
    /// Complete trajectory rows (ticks with both sensor sample and command).
    pub samples: u64,
    /// Samples lost in sequence gaps, all services.
    pub lost_samples: u64,
    /// Commands that missed their deadline.
    pub deadline_misses: u64,
    /// The deadline misses split by cause (`plant_late + command_late = deadline_misses`).
    pub deadline_misses_by_cause: MissesByCause,
    /// Host stalls the plant saw (waits that returned half a period or more late).
    pub host_stalls: HostStalls,
    /// Watchdog trips (from the sensor flags) by the stall they coincide with.
    pub watchdog_trips_by_cause: TripCauses,
    /// Wake-up gaps of the plant and the controller seen in their time stamps.
    pub wake_gaps: WakeGaps,
    /// Ticks the plant skipped (`overrun = "skip"`).
    pub skipped_ticks: u64,
    /// The plant's overrun policy (null in lockstep).
    pub overrun: Option<String>,
    /// The value the watchdog's safe state applied last, units of u (null: never tripped).
    pub safe_value_applied: Option<f64>,
    /// Late commands discarded by the plant.
    pub stale_commands: u64,
    /// Inputs rejected by plant and controller.
    pub rejected_inputs: u64,
    /// Sensor samples with a quality bit set.
    pub bad_quality_samples: u64,
    /// The ticks that had a good sensor sample, against the scenario's share.
    #[serde(default)]
    pub good_samples: GoodSamples,
    /// Why the run fails although it ended: fewer than `good_samples.min_fraction` of its
    /// ticks had a good sensor sample (one line; `hil run` prints it and exits 1). Null when
    /// it passed, and for a run stopped by a signal or a transport error (not judged).
    #[serde(default)]
    pub failed_check: Option<String>,
    /// Time of the first diverged sample, s (null if none).
    pub diverged_at_s: Option<f64>,
    /// Latency distributions.
    pub latency: LatencyReport,
    /// Performance indices over the complete rows.
    pub indices: PerformanceIndices,
    /// φ parameters of `indices.var_phi`.
    pub phi: PhiParams,
    /// Sensor samples by quality bit.
    pub quality: QualityCounts,
    /// Flag counts and incomplete ticks.
    pub loop_counts: LoopCounts,
    /// Per-service sample counts.
    pub services: BTreeMap<String, ServiceCounts>,
    /// The sequence numbers lost, as ranges `[first, last]`, per service that lost any.
    #[serde(default)]
    pub lost_ranges: BTreeMap<String, LostRanges>,
    /// Ticks whose command no controller produced because the controller was down (killed
    /// and restarted): not lost samples, since nothing was published; the plant held its
    /// input through them, and they are deadline misses. `ranges` are ticks, where
    /// `lost_ranges` are sequence numbers of each publisher.
    #[serde(default)]
    pub commands_not_produced: crate::recorder::NotProduced,
    /// The latest publication of a sensor sample, CLOCK_MONOTONIC ns of the plant's host
    /// (where a stack across hosts ends, on the plant's clock).
    #[serde(default)]
    pub last_sensor_pub_ns: Option<u64>,
    /// Per process (`plant`, `controller`, `monitor`): stats and real-time settings.
    pub processes: BTreeMap<String, ProcessReport>,
    /// Setpoint changes received, with the tick they took effect at.
    pub setpoints: Vec<SetpointChange>,
    /// Output files that could not be written (full disk, read-only or removed run
    /// directory): the file, the OS error, how much was written. Empty when all went well.
    #[serde(default)]
    pub output_errors: Vec<OutputFailure>,
    /// Restarts of the monitor that continued this run's `samples.bin` (a monitor killed
    /// and started again with `--resume`): every count, histogram and index above is
    /// rebuilt from the whole record; what the plant published while no monitor ran is in
    /// `lost_ranges`. Absent when the monitor ran once.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub resumes: Vec<crate::resume::Resume>,
}

/// A live setpoint change (`report.json` `setpoints[]`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SetpointChange {
    /// When `hil setpoint` sent it, CLOCK_MONOTONIC ns.
    pub t_ns: u64,
    /// The new reference, units of y.
    pub value: f64,
    /// `until_next_step` (the scenario's next reference step applies as scheduled) or
    /// `for_good`.
    pub hold: String,
    /// The first tick whose command used it (none: no command did).
    pub k: Option<u64>,
    /// Plant time of that tick, k·Ts, s.
    pub t_s: Option<f64>,
}

impl SetpointChange {
    /// Pair the setpoints received with the ticks that took them into use (in order, by
    /// value: two setpoints sent within one tick share it, only the last takes effect).
    pub fn pair(sent: &[Setpoint], applied: &[(u64, f64)], ts_s: f64) -> Vec<Self> {
        let mut next = 0;
        sent.iter()
            .map(|sp| {
                let hit = applied[next.min(applied.len())..]
                    .iter()
                    .position(|&(_, v)| v == sp.value)
                    .map(|i| next + i);
                if let Some(i) = hit {
                    next = i + 1;
                }
                let k = hit.map(|i| applied[i].0);
                SetpointChange {
                    t_ns: sp.t_ns,
                    value: sp.value,
                    hold: if sp.hold == hil_common::samples::setpoint_hold::FOR_GOOD {
                        "for_good"
                    } else {
                        "until_next_step"
                    }
                    .into(),
                    k,
                    t_s: k.map(|k| hil_common::scenario::sample_time(k, ts_s)),
                }
            })
            .collect()
    }
}

/// Deadline misses by cause (`report.json` `deadline_misses_by_cause`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct MissesByCause {
    /// The plant published y(k−1) too late for an answer, or saw an in-time command late.
    pub plant_late: u64,
    /// The plant was on time; no valid command had been sent by the deadline.
    pub command_late: u64,
}

impl MissesByCause {
    fn of(rec: &Recorder) -> Self {
        plant_totals(rec).map_or_else(Self::default, |t| Self {
            plant_late: t.misses_plant_late,
            command_late: t.misses_command_late,
        })
    }
}

/// Wake-up gaps per loop process (`report.json` `wake_gaps`): consecutive time stamps of
/// one process more than 1.5 periods apart (see the recorder's `gaps` module).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct WakeGaps {
    /// From the sensor samples' publish times.
    pub plant: GapSummary,
    /// From the commands' receive times.
    pub controller: GapSummary,
}

/// Host stalls seen by the plant (`report.json` `host_stalls`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct HostStalls {
    /// Stalls.
    pub count: u64,
    /// Longest, µs.
    pub longest_us: f64,
    /// Sum, µs.
    pub total_us: f64,
}

impl HostStalls {
    fn of(rec: &Recorder) -> Self {
        plant_totals(rec).map_or_else(Self::default, |t| Self {
            count: t.host_stalls,
            longest_us: t.stall_longest_ns as f64 / 1e3,
            total_us: t.stall_total_ns as f64 / 1e3,
        })
    }
}

fn plant_totals(rec: &Recorder) -> Option<crate::recorder::ProcessTotals> {
    rec.processes()
        .get(&hil_common::samples::stats_source::PLANT)
        .map(|p| p.totals)
}

fn plant_last(rec: &Recorder) -> Option<Stats> {
    rec.processes()
        .get(&hil_common::samples::stats_source::PLANT)
        .map(|p| p.last)
}

fn overrun_name(code: u32) -> Option<String> {
    use hil_common::samples::overrun_code;
    match code {
        overrun_code::CATCH_UP => Some("catch_up".into()),
        overrun_code::SKIP => Some("skip".into()),
        overrun_code::SLIP => Some("slip".into()),
        _ => None,
    }
}

/// The first ten `[first, last]` ranges as `a..=b` (or `a`), comma separated, then how many
/// more there are (`more` counted beyond the list), named `what`.
fn ranges_text(ranges: &[[u64; 2]], more: u64, what: &str) -> String {
    let shown: Vec<String> = ranges
        .iter()
        .take(10)
        .map(|[a, b]| {
            if a == b {
                a.to_string()
            } else {
                format!("{a}..={b}")
            }
        })
        .collect();
    let rest = ranges.len().saturating_sub(10) as u64 + more;
    if rest > 0 {
        format!("{} and {rest} more {what}", shown.join(", "))
    } else {
        shown.join(", ")
    }
}

/// The `| watchdog trips | … |` row of `report.md`: the trips and their causes (also
/// rewritten by `hil run` when it classifies trips across hosts).
pub fn watchdog_row(w: &TripCauses) -> String {
    format!(
        "| watchdog trips | {} ({} during a plant stall, {} during a controller stall, {} unexplained{}{}) |",
        w.trips,
        w.plant_stall,
        w.controller_stall,
        w.unexplained,
        if w.link > 0 {
            format!(", {} during a link outage between the hosts", w.link)
        } else {
            String::new()
        },
        if w.unclassified > 0 {
            format!(", {} unclassified", w.unclassified)
        } else {
            String::new()
        }
    )
}

impl Report {
    /// Assemble the report of `rec`.
    pub fn new(
        meta: &RunMeta,
        rec: &Recorder,
        end_reason: EndReason,
        error: Option<String>,
        started: SystemTime,
        ended: SystemTime,
    ) -> Self {
        let l = rec.latencies();
        let span = rec.time_span_ns();
        let good_samples = GoodSamples::of(rec, meta.min_good_fraction);
        let judged = matches!(
            end_reason,
            EndReason::EndOfRun
                | EndReason::EndOfRunWithoutCommand
                | EndReason::PeersFinished
                | EndReason::LoopGone
        );
        Self {
            scenario: meta.scenario.clone(),
            stack: meta.stack.clone(),
            plant_kind: meta.plant_kind.clone(),
            law: meta.law.clone(),
            time_mode: meta.time_mode.name().to_string(),
            time_scale: meta.time_mode.time_scale(),
            ts_s: meta.ts_s,
            period_s: meta.time_mode.period_s(meta.ts_s),
            start_time: rfc3339_utc(started),
            end_time: rfc3339_utc(ended),
            wall_time_s: ended
                .duration_since(started)
                .map_or(0.0, |d| d.as_secs_f64()),
            first_sample_ns: span.map(|s| s.0),
            last_sample_ns: span.map(|s| s.1),
            end_reason,
            error,
            expected_samples: meta.expected_samples,
            samples: rec.completed_rows(),
            lost_samples: rec.lost_samples(),
            deadline_misses: rec.deadline_misses(),
            deadline_misses_by_cause: MissesByCause::of(rec),
            host_stalls: HostStalls::of(rec),
            watchdog_trips_by_cause: rec.trip_causes(),
            wake_gaps: {
                let (plant, controller) = rec.wake_gaps();
                WakeGaps { plant, controller }
            },
            skipped_ticks: plant_totals(rec).map_or(0, |t| t.skipped_ticks),
            overrun: plant_last(rec).and_then(|st| overrun_name(st.overrun_policy)),
            safe_value_applied: plant_last(rec)
                .filter(|st| st.watchdog_trips > 0 && st.safe_u.is_finite())
                .map(|st| st.safe_u),
            stale_commands: rec.stale_commands(),
            rejected_inputs: rec.rejected_inputs(),
            bad_quality_samples: rec.quality().bad,
            good_samples,
            failed_check: judged
                .then(|| good_samples.failure(&rec.quality()))
                .flatten(),
            diverged_at_s: rec.diverged_at_s(),
            latency: LatencyReport {
                sensor_to_command_us: LatencyEntry::of(&l.sensor_to_command, Unit::Us),
                control_law_ns: LatencyEntry::of(&l.control_law, Unit::Ns),
                tick_lateness_us: LatencyEntry::of(&l.tick_lateness, Unit::Us),
                command_margin_us: LatencyEntry::of(&l.command_margin, Unit::Us),
                command_latency_us: LatencyEntry::of(&l.command_latency, Unit::Us),
            },
            indices: rec.indices(),
            phi: meta.phi,
            quality: rec.quality(),
            loop_counts: rec.loop_counts(),
            services: rec.services(),
            lost_ranges: rec.lost_ranges(),
            commands_not_produced: rec.not_produced().clone(),
            last_sensor_pub_ns: rec.last_sensor_pub_ns(),
            processes: rec
                .processes()
                .iter()
                .map(|(src, p)| {
                    let rt = RtObtained::from_stats(&p.last);
                    (
                        source_name(*src),
                        ProcessReport {
                            stats: Some(*p),
                            rt,
                        },
                    )
                })
                .chain(meta.monitor_rt.clone().map(|rt| {
                    (
                        "monitor".to_string(),
                        ProcessReport {
                            stats: None,
                            rt: Some(rt),
                        },
                    )
                }))
                .collect(),
            setpoints: SetpointChange::pair(rec.setpoints(), rec.setpoints_applied(), meta.ts_s),
            output_errors: Vec::new(),
            resumes: Vec::new(),
        }
    }

    /// Pretty JSON.
    pub fn to_json(&self) -> serde_json::Result<String> {
        serde_json::to_string_pretty(self)
    }

    /// How the run kept time, for people: `real time (0.3 s period)`, `scaled ×300 (1 ms
    /// period)`, `lockstep` ([`TimeMode::label`]); the name as written if it is none of those.
    pub fn time_mode_label(&self) -> String {
        TimeMode::from_name(&self.time_mode, self.time_scale)
            .map_or_else(|| self.time_mode.clone(), |m| m.label(self.ts_s))
    }

    /// One line for stdout.
    pub fn one_line(&self) -> String {
        let s2c = &self.latency.sensor_to_command_us.summary;
        let latency = if s2c.count == 0 {
            "sensor-to-command: no data".to_string()
        } else {
            format!(
                "sensor-to-command p50 {:.1} µs p99 {:.1} µs max {:.1} µs",
                s2c.p50, s2c.p99, s2c.max
            )
        };
        format!(
            "hil-monitor: {} ({}, {}): {}/{} samples, {} lost, {} deadline misses, {latency}, \
             ISE {:.6}, IAE {:.6}, end: {}{}{}",
            self.scenario,
            self.law,
            self.time_mode_label(),
            self.samples,
            self.expected_samples,
            self.lost_samples,
            self.deadline_misses,
            self.indices.ise,
            self.indices.iae,
            self.end_reason.as_str(),
            match self.output_errors.len() {
                0 => String::new(),
                n => format!(", {n} output file(s) failed"),
            },
            self.failed_check
                .as_ref()
                .map(|why| format!("; the run fails: {why}"))
                .unwrap_or_default(),
        )
    }

    /// The readable summary (`report.md`): run, counts, latency, indices, services,
    /// processes, real-time settings, setpoint changes, plots; one function per section.
    pub fn to_markdown(&self) -> String {
        let mut m = String::new();
        self.md_run(&mut m);
        self.md_counts(&mut m);
        self.md_latency(&mut m);
        self.md_indices(&mut m);
        self.md_services(&mut m);
        self.md_processes(&mut m);
        self.md_rt(&mut m);
        self.md_setpoints(&mut m);
        self.md_output_errors(&mut m);
        self.md_resumes(&mut m);
        self.md_plots(&mut m);
        m
    }

    /// The title, why the run fails (if it does) and the run table: stack, plant kind, law,
    /// time mode, periods, start, end, why it ended.
    fn md_run(&self, m: &mut String) {
        let _ = writeln!(m, "# Run report: {}\n", self.scenario);
        if let Some(why) = &self.failed_check {
            let _ = writeln!(m, "**The run fails**: {why}.\n");
        }
        let _ = writeln!(m, "| run | |\n|---|---|");
        if !self.stack.is_empty() {
            let _ = writeln!(m, "| stack | `{}` |", self.stack);
        }
        if !self.plant_kind.is_empty() {
            let _ = writeln!(m, "| plant | {} |", self.plant_kind);
        }
        let _ = writeln!(m, "| law | {} |", self.law);
        let _ = writeln!(m, "| time mode | {} |", self.time_mode_label());
        if let Some(s) = self.time_scale {
            let _ = writeln!(m, "| time scale | {s} |");
        }
        let _ = writeln!(m, "| Ts | {} s |", self.ts_s);
        if let Some(p) = self.period_s {
            let _ = writeln!(m, "| wall-clock period | {} |", seconds(p));
        }
        let _ = writeln!(m, "| start | {} |", self.start_time);
        let _ = writeln!(m, "| end | {} ({:.3} s) |", self.end_time, self.wall_time_s);
        let _ = writeln!(m, "| end reason | {} |", self.end_reason.as_str());
        if let Some(e) = &self.error {
            let _ = writeln!(m, "| error | {} |", e.replace('|', "\\|"));
        }
    }

    /// `## Counts`: samples, losses, misses by cause, stalls, overruns, flags.
    fn md_counts(&self, m: &mut String) {
        let _ = writeln!(m, "\n## Counts\n\n| | |\n|---|---|");
        let _ = writeln!(
            m,
            "| samples (complete rows) | {} of {} |",
            self.samples, self.expected_samples
        );
        let _ = writeln!(m, "| lost samples | {} |", self.lost_samples);
        let _ = writeln!(
            m,
            "| deadline misses | {} ({} plant late, {} command late) |",
            self.deadline_misses,
            self.deadline_misses_by_cause.plant_late,
            self.deadline_misses_by_cause.command_late
        );
        let _ = writeln!(
            m,
            "| host stalls | {} (longest {:.0} µs, total {:.0} µs) |",
            self.host_stalls.count, self.host_stalls.longest_us, self.host_stalls.total_us
        );
        let _ = writeln!(m, "{}", watchdog_row(&self.watchdog_trips_by_cause));
        let g = &self.wake_gaps;
        let _ = writeln!(
            m,
            "| wake-up gaps > 1.5 periods | plant {} (longest {:.0} µs beyond the period), controller {} (longest {:.0} µs) |",
            g.plant.count, g.plant.longest_us, g.controller.count, g.controller.longest_us
        );
        if let Some(o) = &self.overrun {
            let _ = writeln!(
                m,
                "| overrun policy | {o} ({} ticks skipped) |",
                self.skipped_ticks
            );
        }
        if let Some(u) = self.safe_value_applied {
            let _ = writeln!(m, "| safe value applied | {u} |");
        }
        let _ = writeln!(m, "| stale commands | {} |", self.stale_commands);
        let _ = writeln!(m, "| rejected inputs | {} |", self.rejected_inputs);
        let g = &self.good_samples;
        let _ = writeln!(
            m,
            "| ticks with a good sensor sample | {} of {} ({}at least {} % wanted: `[monitor] min_good_fraction` = {}) |",
            g.good,
            g.ticks,
            g.fraction
                .map_or(String::new(), |f| format!("{:.1} %; ", 100.0 * f)),
            100.0 * g.min_fraction,
            g.min_fraction
        );
        let q = &self.quality;
        let _ = writeln!(
            m,
            "| bad-quality samples | {} ({} failed reads, {} out of range, {} diverged) |",
            self.bad_quality_samples, q.bad_read, q.out_of_range, q.diverged
        );
        let _ = writeln!(
            m,
            "| incomplete ticks | {} |",
            self.loop_counts.incomplete_ticks
        );
        let _ = writeln!(
            m,
            "| held / saturated commands | {} / {} |",
            self.loop_counts.held_commands, self.loop_counts.saturated_commands
        );
        let _ = writeln!(
            m,
            "| safe-state samples | {} |",
            self.loop_counts.safe_state_samples
        );
        let _ = writeln!(
            m,
            "| diverged at | {} |",
            self.diverged_at_s
                .map_or("no".to_string(), |t| format!("{t} s"))
        );
    }

    /// `## Latency`: one row per distribution, and the values clamped to the histograms' range.
    fn md_latency(&self, m: &mut String) {
        let _ = writeln!(
            m,
            "\n## Latency\n\n| quantity | unit | count | p50 | p90 | p99 | p99.9 | max | mean | min |\n\
             |---|---|---:|---:|---:|---:|---:|---:|---:|---:|"
        );
        let l = &self.latency;
        for (name, unit, e) in [
            ("sensor to command", "µs", &l.sensor_to_command_us),
            ("control law", "ns", &l.control_law_ns),
            ("tick lateness", "µs", &l.tick_lateness_us),
            ("command margin", "µs", &l.command_margin_us),
            ("command latency at plant", "µs", &l.command_latency_us),
        ] {
            let s = &e.summary;
            if s.count == 0 {
                let _ = writeln!(m, "| {name} | {unit} | 0 | – | – | – | – | – | – | – |");
            } else {
                let _ = writeln!(
                    m,
                    "| {name} | {unit} | {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} | {:.1} |",
                    s.count, s.p50, s.p90, s.p99, s.p999, s.max, s.mean, e.min
                );
            }
        }
        let clamped: Vec<String> = [
            ("sensor to command", &l.sensor_to_command_us),
            ("control law", &l.control_law_ns),
            ("tick lateness", &l.tick_lateness_us),
            ("command margin", &l.command_margin_us),
            ("command latency", &l.command_latency_us),
        ]
        .iter()
        .filter(|(_, e)| e.saturated + e.below_zero > 0)
        .map(|(n, e)| {
            format!(
                "{n}: {} above range, {} below zero",
                e.saturated, e.below_zero
            )
        })
        .collect();
        if !clamped.is_empty() {
            let _ = writeln!(m, "\nClamped values: {}.", clamped.join("; "));
        }
    }

    /// `## Performance indices` and the φ they use.
    fn md_indices(&self, m: &mut String) {
        let ix = &self.indices;
        let _ = writeln!(
            m,
            "\n## Performance indices ({} samples; φ with λ = {}, Ny = {}, d = {})\n",
            ix.samples, self.phi.lambda, self.phi.ny, self.phi.d
        );
        if self.bad_quality_samples > 0 {
            let _ = writeln!(
                m,
                "{} sensor samples were bad (the plant repeated its last good y): the indices include the rows built on those held values.\n",
                self.bad_quality_samples
            );
        }
        let _ = writeln!(
            m,
            "| ISE | IAE | ISU | TVC | var Δu | var u | var y | var φ |\n\
             |---:|---:|---:|---:|---:|---:|---:|---:|"
        );
        let _ = writeln!(
            m,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            num(ix.ise),
            num(ix.iae),
            num(ix.isu),
            num(ix.tvc),
            num(ix.var_du),
            num(ix.var_u),
            num(ix.var_y),
            num(ix.var_phi)
        );
    }

    /// `## Services`: samples received, lost, missed at start, restarts.
    fn md_services(&self, m: &mut String) {
        let _ = writeln!(
            m,
            "\n## Services\n\n| service | received | lost | missed at start | restarts |\n\
             |---|---:|---:|---:|---:|"
        );
        for (name, c) in &self.services {
            let _ = writeln!(
                m,
                "| {name} | {} | {} | {} | {} |",
                c.received, c.lost, c.missed_at_start, c.restarts
            );
        }
        for (name, r) in &self.lost_ranges {
            let _ = writeln!(
                m,
                "\nLost {name} sequence numbers: {}",
                ranges_text(&r.ranges, r.more, "gaps (report.json `lost_ranges`)")
            );
        }
        let np = &self.commands_not_produced;
        if np.ticks > 0 {
            let _ = writeln!(
                m,
                "\nCommands not produced (controller down), not lost: {} ticks: {}",
                np.ticks,
                ranges_text(
                    &np.ranges,
                    np.more,
                    "outages (report.json `commands_not_produced`)"
                )
            );
        }
    }

    /// `## Processes`: the stats of plant and controller (omitted if none came).
    fn md_processes(&self, m: &mut String) {
        if self.processes.values().any(|p| p.stats.is_some()) {
            let _ = writeln!(
                m,
                "\n## Processes\n\n| process | stats samples | restarts | final | iterations | \
                 deadline misses | stale commands | rejected inputs | lost inputs | max law cost (ns) |\n\
                 |---|---:|---:|---|---:|---:|---:|---:|---:|---:|"
            );
            for (name, p) in &self.processes {
                let Some(p) = &p.stats else { continue };
                let t = &p.totals;
                let _ = writeln!(
                    m,
                    "| {name} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                    p.samples,
                    p.restarts,
                    if p.final_seen { "yes" } else { "no" },
                    t.iterations,
                    t.deadline_misses,
                    t.stale_commands,
                    t.rejected_inputs,
                    t.lost_inputs,
                    t.compute_ns_max
                );
            }
        }
    }

    /// `## Real-time settings` of every process that reported any.
    fn md_rt(&self, m: &mut String) {
        if !self.processes.is_empty() {
            let _ = writeln!(
                m,
                "\n## Real-time settings\n\n| process | policy | CPUs | memory locked | timer slack (ns) |\n\
                 |---|---|---|---|---:|"
            );
            for (name, p) in &self.processes {
                match &p.rt {
                    Some(rt) => {
                        let _ = writeln!(
                            m,
                            "| {name} | {} | {} | {} | {} |",
                            hil_common::rt::settings::policy_text(rt.policy, rt.priority),
                            hil_common::rt::settings::cpu_ranges(&rt.cpus),
                            if rt.memory_locked { "yes" } else { "no" },
                            rt.timer_slack_ns
                        );
                    }
                    None => {
                        let _ = writeln!(m, "| {name} | not reported | | | |");
                    }
                }
            }
        }
    }

    /// `## Setpoint changes` (omitted if none).
    fn md_setpoints(&self, m: &mut String) {
        if !self.setpoints.is_empty() {
            let _ = writeln!(
                m,
                "\n## Setpoint changes\n\n| from tick k | t (s) | y_r | holds |\n|---:|---:|---:|---|"
            );
            for sp in &self.setpoints {
                let (k, t) = match (sp.k, sp.t_s) {
                    (Some(k), Some(t)) => (k.to_string(), t.to_string()),
                    _ => ("not applied".into(), String::new()),
                };
                let holds = if sp.hold == "for_good" {
                    "for the rest of the run"
                } else {
                    "until the next scheduled step"
                };
                let _ = writeln!(m, "| {k} | {t} | {} | {holds} |", sp.value);
            }
        }
    }

    /// `## Output errors`: the files that could not be written, if any.
    fn md_output_errors(&self, m: &mut String) {
        if self.output_errors.is_empty() {
            return;
        }
        let _ = writeln!(
            m,
            "\n## Output errors\n\nThe counts, histograms and indices above are complete; these files are not.\n\n\
             | file | error | written before | not written |\n|---|---|---:|---:|"
        );
        for f in &self.output_errors {
            let _ = writeln!(
                m,
                "| {} | {} | {} | {} |",
                f.path.display(),
                f.error.replace('|', "\\|"),
                f.items_before,
                f.items_not_written
            );
        }
    }

    /// `## Monitor restarts`: each restart that continued the record, if any.
    fn md_resumes(&self, m: &mut String) {
        if self.resumes.is_empty() {
            return;
        }
        let _ = writeln!(
            m,
            "\n## Monitor restarts\n\nThe monitor was restarted on this run's samples.bin; the figures above are rebuilt from the whole record, and what was published while no monitor ran is counted as lost.\n\n\
             | restart | at (CLOCK_MONOTONIC ns) | records kept | partial record cut at byte | bytes cut | history samples dropped |\n|---:|---:|---:|---:|---:|---:|"
        );
        for (i, r) in self.resumes.iter().enumerate() {
            let _ = writeln!(
                m,
                "| {} | {} | {} | {} | {} | {} |",
                i + 1,
                r.t_ns,
                r.records,
                r.truncated_at.map_or("-".into(), |o| o.to_string()),
                r.truncated_bytes,
                r.duplicates
            );
        }
    }

    /// `## Plots`: the two SVGs.
    fn md_plots(&self, m: &mut String) {
        let _ = writeln!(
            m,
            "\n## Plots\n\n![trajectory](trajectory.svg)\n\n![latency](latency.svg)"
        );
    }
}

/// A number for a table: 6 significant digits, scientific outside [1e-3, 1e6).
fn num(v: f64) -> String {
    if v == 0.0 || (1e-3..1e6).contains(&v.abs()) {
        format!("{:.6}", v)
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        format!("{v:.5e}")
    }
}

/// A duration in s, ms or µs.
fn seconds(s: f64) -> String {
    if s >= 1.0 {
        format!("{s} s")
    } else if s >= 1e-3 {
        format!("{} ms", s * 1e3)
    } else {
        format!("{} µs", s * 1e6)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recorder::RecorderConfig;
    use crate::recorder::tests::{Tick, feed};
    use std::time::{Duration, UNIX_EPOCH};

    fn meta() -> RunMeta {
        RunMeta {
            scenario: "fig3".into(),
            stack: "bench1".into(),
            plant_kind: "cstr".into(),
            min_good_fraction: 0.5,
            law: "uhpc".into(),
            time_mode: TimeMode::Scaled(30.0),
            ts_s: 0.3,
            expected_samples: 10,
            phi: PhiParams {
                lambda: 10.0,
                ny: 2,
                d: 1,
            },
            monitor_rt: None,
        }
    }

    fn recorded() -> Recorder {
        let mut rec = Recorder::new(RecorderConfig::new(0.3, meta().phi));
        let ticks: Vec<Tick> = (0..10)
            .map(|k| Tick {
                k,
                late: 50_000,
                s2c: 25_000,
                arrive: 30_000,
            })
            .collect();
        feed(&mut rec, &ticks);
        rec
    }

    #[test]
    fn json_has_every_field_the_tools_read() {
        let t0 = UNIX_EPOCH + Duration::from_secs(1_765_000_000);
        let r = Report::new(
            &meta(),
            &recorded(),
            EndReason::EndOfRun,
            None,
            t0,
            t0 + Duration::from_millis(1500),
        );
        let v: serde_json::Value = serde_json::from_str(&r.to_json().unwrap()).unwrap();
        assert_eq!(v["samples"], 10);
        assert_eq!(v["lost_samples"], 0);
        assert_eq!(v["deadline_misses"], 0);
        assert_eq!(v["stale_commands"], 0);
        assert_eq!(v["rejected_inputs"], 0);
        assert!(v["diverged_at_s"].is_null());
        assert_eq!(v["scenario"], "fig3");
        assert_eq!(v["law"], "uhpc");
        assert_eq!(v["time_mode"], "scaled");
        assert_eq!(v["time_scale"], 30.0);
        assert!((v["period_s"].as_f64().unwrap() - 0.01).abs() < 1e-15);
        assert_eq!(v["end_reason"], "end-of-run");
        assert_eq!(v["start_time"], "2025-12-06T05:46:40.000Z");
        assert_eq!(v["wall_time_s"], 1.5);
        for key in [
            "sensor_to_command_us",
            "control_law_ns",
            "tick_lateness_us",
            "command_margin_us",
            "command_latency_us",
        ] {
            for f in ["p50", "p90", "p99", "p999", "max", "count", "mean"] {
                assert!(v["latency"][key][f].is_number(), "latency.{key}.{f}");
            }
        }
        assert_eq!(v["latency"]["sensor_to_command_us"]["count"], 10);
        let p50 = v["latency"]["sensor_to_command_us"]["p50"]
            .as_f64()
            .unwrap();
        assert!((p50 - 25.0).abs() < 0.05, "{p50}");
        assert_eq!(v["latency"]["tick_lateness_us"]["max"], 50.0);
        for f in [
            "ise", "iae", "isu", "tvc", "var_du", "var_u", "var_y", "var_phi",
        ] {
            assert!(v["indices"][f].is_number(), "indices.{f}");
        }
        assert!(v["processes"].is_object());
        assert_eq!(v["services"]["sensor"]["received"], 10);
        // And it reads back.
        let back: Report = serde_json::from_value(v).unwrap();
        assert_eq!(back, r);
    }

    #[test]
    fn lockstep_report_has_null_period_and_empty_lateness() {
        let mut m = meta();
        m.time_mode = TimeMode::Lockstep;
        let rec = Recorder::new(RecorderConfig::new(
            0.3,
            PhiParams {
                lambda: 0.0,
                ny: 1,
                d: 1,
            },
        ));
        let r = Report::new(
            &m,
            &rec,
            EndReason::Signal,
            None,
            SystemTime::now(),
            SystemTime::now(),
        );
        let v: serde_json::Value = serde_json::from_str(&r.to_json().unwrap()).unwrap();
        assert!(v["period_s"].is_null() && v["time_scale"].is_null());
        assert_eq!(v["time_mode"], "lockstep");
        assert_eq!(v["latency"]["tick_lateness_us"]["count"], 0);
        assert_eq!(v["samples"], 0);
        assert!(
            r.one_line().contains("sensor-to-command: no data"),
            "{}",
            r.one_line()
        );
    }

    #[test]
    fn time_modes_are_named_and_labelled() {
        let rec = Recorder::new(RecorderConfig::new(0.3, meta().phi));
        let now = SystemTime::now();
        for (mode, name, scale, label) in [
            (
                TimeMode::Realtime,
                "real-time",
                serde_json::json!(1.0),
                "real time (0.3 s period)",
            ),
            (
                TimeMode::Scaled(300.0),
                "scaled",
                serde_json::json!(300.0),
                "scaled ×300 (1 ms period)",
            ),
            (
                TimeMode::Lockstep,
                "lockstep",
                serde_json::Value::Null,
                "lockstep",
            ),
        ] {
            let mut m = meta();
            m.time_mode = mode;
            let r = Report::new(&m, &rec, EndReason::EndOfRun, None, now, now);
            let v: serde_json::Value = serde_json::from_str(&r.to_json().unwrap()).unwrap();
            assert_eq!(v["time_mode"], name);
            assert_eq!(v["time_scale"], scale);
            assert_eq!(r.time_mode_label(), label);
            assert!(
                r.to_markdown()
                    .contains(&format!("| time mode | {label} |"))
            );
            assert!(
                r.one_line().contains(&format!("(uhpc, {label})")),
                "{}",
                r.one_line()
            );
        }
    }

    #[test]
    fn markdown_has_the_tables() {
        let now = SystemTime::now();
        let md =
            Report::new(&meta(), &recorded(), EndReason::EndOfRun, None, now, now).to_markdown();
        for needle in [
            "# Run report: fig3",
            "| time mode | scaled ×30 (10 ms period) |",
            "| time scale | 30 |",
            "| wall-clock period | 10 ms |",
            "| samples (complete rows) | 10 of 10 |",
            "| sensor to command | µs | 10 | 25.0 |",
            "| tick lateness | µs | 10 | 50.0 |",
            "| ISE | IAE |",
            "| sensor | 10 | 0 | 0 | 0 |",
            "![trajectory](trajectory.svg)",
        ] {
            assert!(md.contains(needle), "missing `{needle}` in\n{md}");
        }
    }

    #[test]
    fn each_process_reports_its_real_time_settings() {
        use hil_common::rt::RtPolicy;
        use hil_common::samples::{Stats, stats_source};
        let mut rec = recorded();
        let plant_rt = RtObtained {
            policy: RtPolicy::Fifo,
            priority: 10,
            cpus: vec![1],
            memory_locked: true,
            timer_slack_ns: 0,
            warnings: vec![],
        };
        let mut st = Stats {
            source: stats_source::PLANT,
            final_sample: 1,
            ..Default::default()
        };
        plant_rt.write_stats(&mut st);
        rec.on_stats(&st);
        // A controller whose stats carry no settings (an older or foreign binary).
        rec.on_stats(&Stats {
            source: stats_source::CONTROLLER,
            final_sample: 1,
            ..Default::default()
        });
        let mut m = meta();
        m.monitor_rt = Some(RtObtained {
            policy: RtPolicy::Other,
            priority: 0,
            cpus: vec![0, 1],
            memory_locked: false,
            timer_slack_ns: 50_000,
            warnings: vec![],
        });
        let now = SystemTime::now();
        let r = Report::new(&m, &rec, EndReason::EndOfRun, None, now, now);
        let v: serde_json::Value = serde_json::from_str(&r.to_json().unwrap()).unwrap();
        assert_eq!(
            v["processes"]["plant"]["rt"],
            serde_json::json!({"policy": "fifo", "priority": 10, "cpus": [1],
                               "memory_locked": true, "timer_slack_ns": 0})
        );
        assert_eq!(v["processes"]["plant"]["totals"]["iterations"], 0);
        assert!(v["processes"]["controller"]["rt"].is_null());
        assert_eq!(v["processes"]["monitor"]["rt"]["policy"], "other");
        assert_eq!(v["processes"]["monitor"]["rt"]["timer_slack_ns"], 50_000);
        assert!(v["processes"]["monitor"].get("totals").is_none());
        let back: Report = serde_json::from_value(v).unwrap();
        assert_eq!(back, r);
        let md = r.to_markdown();
        for needle in [
            "## Real-time settings",
            "| plant | fifo:10 | 1 | yes | 0 |",
            "| monitor | other | 0-1 | no | 50000 |",
            "| controller | not reported |",
        ] {
            assert!(md.contains(needle), "missing `{needle}` in\n{md}");
        }
        // The monitor has no row in the stats table.
        assert!(!md.contains("| monitor | 0 |"), "{md}");
    }

    #[test]
    fn a_run_of_held_values_fails_and_names_its_stack_and_plant() {
        use hil_common::samples::{SensorSample, quality};
        let mut m = meta();
        m.plant_kind = "modbus".into();
        let mut rec = Recorder::new(RecorderConfig::new(0.3, m.phi));
        for k in 0..10 {
            rec.on_sensor(&SensorSample {
                k,
                seq: k,
                y: 0.5,
                quality: if k < 3 {
                    quality::GOOD
                } else {
                    quality::BAD_READ
                },
                ..Default::default()
            });
        }
        let now = SystemTime::now();
        let r = Report::new(&m, &rec, EndReason::EndOfRun, None, now, now);
        let v: serde_json::Value = serde_json::from_str(&r.to_json().unwrap()).unwrap();
        assert_eq!(v["stack"], "bench1");
        assert_eq!(v["plant_kind"], "modbus");
        assert_eq!(v["quality"]["good"], 3);
        assert_eq!(
            v["good_samples"],
            serde_json::json!({"good": 3, "ticks": 10, "fraction": 0.3, "min_fraction": 0.5})
        );
        let why = v["failed_check"].as_str().expect("the run fails");
        assert!(
            why.starts_with("only 3 of 10 ticks (30.0 %) had a good sensor sample")
                && why.contains("7 failed reads"),
            "{why}"
        );
        let md = r.to_markdown();
        for needle in [
            "**The run fails**: only 3 of 10 ticks",
            "| stack | `bench1` |",
            "| plant | modbus |",
            "| ticks with a good sensor sample | 3 of 10 (30.0 %; at least 50 % wanted: `[monitor] min_good_fraction` = 0.5) |",
            "| bad-quality samples | 7 (7 failed reads, 0 out of range, 0 diverged) |",
            "7 sensor samples were bad (the plant repeated its last good y)",
        ] {
            assert!(md.contains(needle), "missing `{needle}` in\n{md}");
        }
        assert!(r.one_line().contains("; the run fails: only 3 of 10"));
        // Read back, and a report of an older monitor (no such keys) too.
        let back: Report = serde_json::from_value(v.clone()).unwrap();
        assert_eq!(back, r);
        let mut old = v;
        for k in ["stack", "plant_kind", "good_samples", "failed_check"] {
            old.as_object_mut().unwrap().remove(k);
        }
        let old: Report = serde_json::from_value(old).unwrap();
        assert_eq!(old.failed_check, None);
        // A run stopped by a signal is not judged; the check off passes it.
        let stopped = Report::new(&m, &rec, EndReason::Signal, None, now, now);
        assert_eq!(stopped.failed_check, None);
        m.min_good_fraction = 0.0;
        let off = Report::new(&m, &rec, EndReason::EndOfRun, None, now, now);
        assert_eq!(off.failed_check, None);
        assert!(!off.to_markdown().contains("The run fails"));
    }

    #[test]
    fn table_numbers() {
        assert_eq!(num(0.0), "0");
        assert_eq!(num(2.5), "2.5");
        assert_eq!(num(1.5e-7), "1.50000e-7");
    }
}
