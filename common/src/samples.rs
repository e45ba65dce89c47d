//! The samples exchanged between the processes of one stack.
//!
//! Plain `#[repr(C)]` data: zero-copy over iceoryx2 shared memory ([`ZeroCopySend`]) and
//! serializable with serde (bincode for `samples.bin`, later a multi-host link). Every
//! sample carries the publisher's sequence number (0, 1, 2, ... per publisher; a gap is a
//! lost sample) and timestamps from one clock, CLOCK_MONOTONIC in nanoseconds
//! (see [`crate::clock`]). The type names are pinned so that the crate path never enters
//! the iceoryx2 type check.

use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// Quality flags of a sensor sample (bit set).
pub mod quality {
    /// The measurement is valid.
    pub const GOOD: u32 = 0;
    /// The read failed or timed out; `y` repeats the last good value and must not be acted on.
    pub const BAD_READ: u32 = 1 << 0;
    /// The value was outside its configured physical bounds or not finite.
    pub const OUT_OF_RANGE: u32 = 1 << 1;
    /// The plant state diverged; the run stops.
    pub const DIVERGED: u32 = 1 << 2;
}

/// Flags of a sensor sample about the loop (bit set).
pub mod sensor_flags {
    /// The command for tick k−1 did not arrive by t_k − guard: the last command was held.
    pub const DEADLINE_MISSED: u32 = 1 << 0;
    /// Last sample of the scenario: processes finish after it.
    pub const END_OF_RUN: u32 = 1 << 1;
    /// The watchdog holds the actuator in its safe state.
    pub const SAFE_STATE: u32 = 1 << 2;
    /// The plant woke a period or more late and skipped the overdue ticks before this one
    /// (`overrun = "skip"`); the plant was advanced through them with the held command.
    pub const SKIPPED_BEFORE: u32 = 1 << 3;
}

/// The plant's overrun policy as carried in [`Stats::overrun_policy`].
pub mod overrun_code {
    /// Not clocked (lockstep) or not a plant.
    pub const NONE: u32 = 0;
    /// `catch_up`: missed ticks computed back to back.
    pub const CATCH_UP: u32 = 1;
    /// `skip`: overdue ticks skipped, the schedule holds.
    pub const SKIP: u32 = 2;
    /// `slip`: the schedule's origin moves by the stall.
    pub const SLIP: u32 = 3;
}

/// y(k), published by the plant at tick k (`docs/timing.md`, the plant's step 4).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[type_name("hil::SensorSample")]
pub struct SensorSample {
    /// Publisher sequence number.
    pub seq: u64,
    /// Tick k.
    pub k: u64,
    /// Scheduled tick time t_k = t_0 + k·T, ns (0 in lockstep).
    pub t_sched_ns: u64,
    /// Actual publish time, ns.
    pub t_pub_ns: u64,
    /// Arrival time at the plant of the command applied over [t_{k−1}, t_k], ns (0 if none).
    pub cmd_arrival_ns: u64,
    /// Measured output y(k), units of y.
    pub y: f64,
    /// u(k−1), the input applied over the last period.
    pub u_applied: f64,
    /// [`quality`] bits.
    pub quality: u32,
    /// [`sensor_flags`] bits.
    pub flags: u32,
}

/// Flags of an actuator command (bit set).
pub mod command_flags {
    /// The controller held its output (bad-quality input or re-entry).
    pub const HELD: u32 = 1 << 0;
    /// The output was clamped by the actuator limits.
    pub const SATURATED: u32 = 1 << 1;
    /// The first command computed with a live setpoint (`y_r` is its value).
    pub const SETPOINT: u32 = 1 << 2;
    /// A live setpoint received since the controller's last command was refused (not finite,
    /// or outside the plant's setpoint range): `y_r` is the reference it still tracks. A
    /// `hil setpoint` waiting for its value takes it as the answer.
    pub const SETPOINT_REFUSED: u32 = 1 << 3;
}

/// How long a live [`Setpoint`] holds (its `hold` field).
pub mod setpoint_hold {
    /// Until the scenario's next reference step, which then applies as scheduled.
    pub const UNTIL_NEXT_STEP: u64 = 0;
    /// For the rest of the run: the scenario's later steps are overridden.
    pub const FOR_GOOD: u64 = 1;
}

/// u(k), published by the controller in answer to sensor sample k; applied at t_{k+1}.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[type_name("hil::ActuatorCommand")]
pub struct ActuatorCommand {
    /// Publisher sequence number.
    pub seq: u64,
    /// The tick k this command answers.
    pub k: u64,
    /// When the controller took sensor sample k, ns.
    pub t_recv_ns: u64,
    /// Cost of the control-law iteration, ns (a duration, not a time stamp).
    pub compute_ns: u64,
    /// When the command was published, ns.
    pub t_send_ns: u64,
    /// Control u(k).
    pub u: f64,
    /// Increment Δu(k) = u(k) − u(k−1).
    pub du: f64,
    /// Reference y_r(k) the law tracked at this tick (for the record).
    pub y_r: f64,
    /// [`command_flags`] bits.
    pub flags: u32,
    /// Padding to a multiple of 8 bytes.
    pub _pad: u32,
}

/// A setpoint change: from the controller's next iteration on, y_r holds `value`, until the
/// scenario's next reference step or for good (`hold`, see [`setpoint_hold`]).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[type_name("hil::Setpoint")]
pub struct Setpoint {
    /// Publisher sequence number.
    pub seq: u64,
    /// When it was sent, ns.
    pub t_ns: u64,
    /// New reference, units of y.
    pub value: f64,
    /// How long it holds: [`setpoint_hold::UNTIL_NEXT_STEP`] or [`setpoint_hold::FOR_GOOD`].
    pub hold: u64,
}

/// Which process a [`Stats`] sample comes from.
pub mod stats_source {
    /// The plant process.
    pub const PLANT: u32 = 1;
    /// The controller process.
    pub const CONTROLLER: u32 = 2;
}

/// Periodic counters of one process (about once a second, and once at exit).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[cfg_attr(feature = "schema", derive(schemars::JsonSchema))]
#[type_name("hil::Stats")]
pub struct Stats {
    /// Publisher sequence number.
    pub seq: u64,
    /// When it was sent, ns.
    pub t_ns: u64,
    /// Last tick handled.
    pub k: u64,
    /// Ticks (plant) or iterations (controller) so far.
    pub iterations: u64,
    /// Commands that missed their deadline (plant).
    pub deadline_misses: u64,
    /// Commands that arrived too late and were discarded (plant).
    pub stale_commands: u64,
    /// Input samples rejected (NaN, out of range, bad quality).
    pub rejected_inputs: u64,
    /// Sequence gaps seen on the input service.
    pub lost_inputs: u64,
    /// Largest control-law cost so far, ns (controller).
    pub compute_ns_max: u64,
    /// Time of the last deadline miss, ns (0 if none).
    pub last_miss_ns: u64,
    /// Times the plant's watchdog put the actuator in its safe state (plant).
    pub watchdog_trips: u64,
    /// Periods the actuator spent in the safe state (plant).
    pub safe_periods: u64,
    /// Commands clamped to the actuator range (plant).
    pub clamped_commands: u64,
    /// Deadline misses where the plant itself was late: it published y(k−1) too late for an
    /// answer to fit before the deadline, or it saw an in-time command only after it (plant).
    pub misses_plant_late: u64,
    /// Deadline misses where the plant was on time and no valid command had been sent by
    /// the deadline (plant).
    pub misses_command_late: u64,
    /// Host stalls: waits of the plant that returned at least half a period late (plant).
    pub host_stalls: u64,
    /// Longest host stall, ns (plant).
    pub stall_longest_ns: u64,
    /// Sum of the host stalls, ns (plant).
    pub stall_total_ns: u64,
    /// Ticks skipped by the `skip` overrun policy (plant).
    pub skipped_ticks: u64,
    /// The value the safe state applied last, units of u (plant; NaN: never in the safe
    /// state; 0 in the controller's stats).
    pub safe_u: f64,
    /// [`overrun_code`] of the plant's policy.
    pub overrun_policy: u32,
    /// Padding to a multiple of 8 bytes.
    pub _pad: u32,
    /// [`stats_source`].
    pub source: u32,
    /// 1 at the final stats sample of the process.
    pub final_sample: u32,
    /// CPUs the process runs on, bit i = CPU i (CPUs 0..64; see [`crate::rt::RtObtained`]).
    pub rt_cpus_mask: u64,
    /// Timer slack the process runs with, ns.
    pub rt_timer_slack_ns: u64,
    /// Scheduling policy it runs with: 0 not reported, 1 other, 2 fifo, 3 rr
    /// ([`crate::rt::apply::stats_policy`]).
    pub rt_policy: u32,
    /// Its real-time priority (0 under other).
    pub rt_priority: u32,
    /// 1 if its memory is locked.
    pub rt_memory_locked: u32,
    /// Padding to a multiple of 8 bytes.
    pub _rt_pad: u32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn samples_are_plain_data_of_fixed_size() {
        assert_eq!(std::mem::size_of::<SensorSample>(), 64);
        assert_eq!(std::mem::size_of::<ActuatorCommand>(), 72);
        assert_eq!(std::mem::size_of::<Setpoint>(), 32);
        assert_eq!(std::mem::size_of::<Stats>(), 208);
    }
}
