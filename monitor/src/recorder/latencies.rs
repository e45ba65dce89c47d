//! The loop's latency histograms (defined in the table of [`super`]) and what feeds them.

use hil_common::histogram::LatencyHistogram;
use hil_common::samples::{ActuatorCommand, SensorSample, sensor_flags};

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
    pub(super) fn new(max_ns: u64) -> Self {
        Self {
            sensor_to_command: LatencyHistogram::new(max_ns),
            control_law: LatencyHistogram::new(max_ns),
            tick_lateness: LatencyHistogram::new(max_ns),
            command_margin: LatencyHistogram::new(max_ns),
            command_latency: LatencyHistogram::new(max_ns),
        }
    }

    /// The plant-side latencies of sensor sample `s`; `prev` is the sensor sample seen
    /// before it. In lockstep (`t_sched_ns = 0`) there is no schedule to be late against;
    /// a sample flagged `DEADLINE_MISSED` carries the arrival of an older command.
    pub(super) fn on_sensor(&mut self, s: &SensorSample, prev: Option<&SensorSample>) {
        let lockstep = s.t_sched_ns == 0;
        let missed = s.flags & sensor_flags::DEADLINE_MISSED != 0;
        if !lockstep {
            self.tick_lateness.record_between(s.t_sched_ns, s.t_pub_ns);
        }
        if s.cmd_arrival_ns != 0 && !missed {
            if !lockstep {
                self.command_margin
                    .record_between(s.cmd_arrival_ns, s.t_sched_ns);
            }
            if let Some(prev) = prev.filter(|p| p.k + 1 == s.k) {
                self.command_latency
                    .record_between(prev.t_pub_ns, s.cmd_arrival_ns);
            }
        }
    }

    /// The control-law cost of command `c`.
    pub(super) fn on_command(&mut self, c: &ActuatorCommand) {
        self.control_law.record(c.compute_ns);
    }

    /// The sensor-to-command time of a completed row.
    pub(super) fn on_row(&mut self, s: &SensorSample, c: &ActuatorCommand) {
        self.sensor_to_command
            .record_between(s.t_pub_ns, c.t_send_ns);
    }
}
