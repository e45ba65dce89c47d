//! Loop counts: sensor samples by quality bit, and the flags of samples and commands.

use hil_common::samples::{ActuatorCommand, SensorSample, command_flags, quality, sensor_flags};
use serde::{Deserialize, Serialize};

/// Sensor samples by [`quality`] bit, in samples.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct QualityCounts {
    /// Samples with no quality bit set (`GOOD`: a measurement).
    #[serde(default)]
    pub good: u64,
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

impl QualityCounts {
    /// Count the quality bits of sensor sample `s`.
    pub(super) fn count(&mut self, s: &SensorSample) {
        if s.quality == quality::GOOD {
            self.good += 1;
        } else {
            self.bad += 1;
        }
        if s.quality & quality::BAD_READ != 0 {
            self.bad_read += 1;
        }
        if s.quality & quality::OUT_OF_RANGE != 0 {
            self.out_of_range += 1;
        }
        if s.quality & quality::DIVERGED != 0 {
            self.diverged += 1;
        }
    }
}

impl LoopCounts {
    /// Count the flags of sensor sample `s`.
    pub(super) fn count_sensor(&mut self, s: &SensorSample) {
        if s.flags & sensor_flags::DEADLINE_MISSED != 0 {
            self.deadline_missed_flags += 1;
        }
        if s.flags & sensor_flags::SAFE_STATE != 0 {
            self.safe_state_samples += 1;
        }
    }

    /// Count the flags of command `c`.
    pub(super) fn count_command(&mut self, c: &ActuatorCommand) {
        if c.flags & command_flags::HELD != 0 {
            self.held_commands += 1;
        }
        if c.flags & command_flags::SATURATED != 0 {
            self.saturated_commands += 1;
        }
    }
}
