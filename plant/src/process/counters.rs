//! The plant loop's counters, published in [`Stats`] and summed up at exit.

use hil_common::samples::{Stats, overrun_code, stats_source};
use hil_common::scenario::OverrunPolicy;

use super::schedule::Stalls;
use crate::watchdog::WatchdogCounters;

/// Why the command of a tick was missed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum MissCause {
    /// The plant itself was late: it published y(k−1) after the deadline for its answer,
    /// or it saw an in-time command only after the deadline.
    PlantLate,
    /// The plant was on time; no valid command had been sent by the deadline.
    CommandLate,
}

impl MissCause {
    /// The name used in reports (`deadline_misses_by_cause`).
    pub fn as_str(self) -> &'static str {
        match self {
            Self::PlantLate => "plant_late",
            Self::CommandLate => "command_late",
        }
    }
}

/// Counters of one plant run.
#[derive(Debug, Default, Clone, Copy, PartialEq)]
pub struct Counters {
    /// Last tick published.
    pub k: u64,
    /// Ticks published.
    pub iterations: u64,
    /// Misses whose cause was the plant.
    pub misses_plant_late: u64,
    /// Misses whose cause was the command.
    pub misses_command_late: u64,
    /// Commands that came too late, or for another tick, and were discarded.
    pub stale_commands: u64,
    /// Non-finite commands.
    pub rejected_inputs: u64,
    /// Commands missing in sequence-number gaps.
    pub lost_inputs: u64,
    /// Clock time of the last miss, ns.
    pub last_miss_ns: u64,
    /// Ticks skipped by the `skip` policy.
    pub skipped_ticks: u64,
    /// Host stalls.
    pub stalls: Stalls,
}

impl Counters {
    /// All deadline misses.
    pub fn deadline_misses(&self) -> u64 {
        self.misses_plant_late + self.misses_command_late
    }

    /// Count a miss.
    pub fn miss(&mut self, cause: MissCause, now_ns: u64) {
        match cause {
            MissCause::PlantLate => self.misses_plant_late += 1,
            MissCause::CommandLate => self.misses_command_late += 1,
        }
        self.last_miss_ns = now_ns;
    }

    /// The stats sample of these counters at `now_ns`.
    pub fn to_stats(
        &self,
        now_ns: u64,
        watchdog: &WatchdogCounters,
        safe_u: f64,
        overrun: Option<OverrunPolicy>,
        final_sample: bool,
    ) -> Stats {
        Stats {
            t_ns: now_ns,
            k: self.k,
            iterations: self.iterations,
            deadline_misses: self.deadline_misses(),
            stale_commands: self.stale_commands,
            rejected_inputs: self.rejected_inputs,
            lost_inputs: self.lost_inputs,
            last_miss_ns: self.last_miss_ns,
            watchdog_trips: watchdog.trips,
            safe_periods: watchdog.safe_periods,
            clamped_commands: watchdog.clamped,
            misses_plant_late: self.misses_plant_late,
            misses_command_late: self.misses_command_late,
            host_stalls: self.stalls.count,
            stall_longest_ns: self.stalls.longest_ns,
            stall_total_ns: self.stalls.total_ns,
            skipped_ticks: self.skipped_ticks,
            safe_u,
            overrun_policy: match overrun {
                None => overrun_code::NONE,
                Some(OverrunPolicy::CatchUp) => overrun_code::CATCH_UP,
                Some(OverrunPolicy::Skip) => overrun_code::SKIP,
                Some(OverrunPolicy::Slip) => overrun_code::SLIP,
            },
            source: stats_source::PLANT,
            final_sample: u32::from(final_sample),
            ..hil_common::rt::stats_base()
        }
    }

    /// The exit summary line.
    pub fn summary(&self, watchdog: &WatchdogCounters) -> String {
        format!(
            "{} ticks, {} deadline misses ({} plant late, {} command late), {} stale commands, \
             {} rejected, {} lost, {} host stalls (longest {} µs, total {} µs), {} skipped ticks, \
             {} watchdog trips ({} periods in the safe state), {} commands clamped to plant.u_range by the watchdog",
            self.iterations,
            self.deadline_misses(),
            self.misses_plant_late,
            self.misses_command_late,
            self.stale_commands,
            self.rejected_inputs,
            self.lost_inputs,
            self.stalls.count,
            self.stalls.longest_ns / 1_000,
            self.stalls.total_ns / 1_000,
            self.skipped_ticks,
            watchdog.trips,
            watchdog.safe_periods,
            watchdog.clamped,
        )
    }
}
