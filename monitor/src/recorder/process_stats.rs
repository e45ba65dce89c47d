//! Process stats: what the stats service says about plant and controller, summed over every
//! incarnation of each (a restarted process counts from 0 again).

use hil_common::samples::{Stats, stats_source};
use serde::{Deserialize, Serialize};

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

impl ProcessStats {
    /// A process first heard of through stats sample `first` (not yet counted).
    pub(super) fn new(first: &Stats) -> Self {
        Self {
            samples: 0,
            restarts: 0,
            final_seen: false,
            totals: ProcessTotals::default(),
            last: *first,
            earlier: ProcessTotals::default(),
        }
    }

    /// Take stats sample `st`; `restarted`: its sequence started over (a new incarnation),
    /// so the counters of the previous one are kept aside.
    pub(super) fn observe(&mut self, st: &Stats, restarted: bool) {
        if restarted {
            self.restarts += 1;
            self.earlier = self.earlier.plus(ProcessTotals::of(&self.last));
        }
        self.samples += 1;
        self.last = *st;
        self.final_seen = st.final_sample != 0;
        self.totals = self.earlier.plus(ProcessTotals::of(st));
    }
}
