//! What the bridge counts and measures, as written to stdout and `modbus.json` at exit.

use hil_common::histogram::{LatencyHistogram, Summary, Unit};
use serde::Serialize;

use super::link::LinkCounters;

/// Counters of the bridge, in ticks or requests as named.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct BridgeCounters {
    /// Ticks handled.
    pub ticks: u64,
    /// Ticks whose y was read and plausible (quality `GOOD`).
    pub good_reads: u64,
    /// Ticks whose y could not be read: link down, timeout, exception (`BAD_READ`).
    pub failed_reads: u64,
    /// Ticks whose y was read but not finite or outside `plant.x2_range` (`OUT_OF_RANGE`).
    pub out_of_range_reads: u64,
    /// Command or heartbeat writes that did not reach the device.
    pub failed_writes: u64,
    /// Commands outside [u_min, u_max] (clamped) or not finite (the last value held).
    pub clamped_commands: u64,
    /// Modbus exception answers of the device.
    pub exceptions: u64,
    /// The last error, with its tick (`None` if there was none).
    pub last_error: Option<String>,
}

/// The bridge's exit report (`modbus.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModbusReport {
    /// `host:port` of the device.
    pub device: String,
    /// Unit identifier.
    pub unit_id: u8,
    /// Bridge counters.
    pub counters: BridgeCounters,
    /// Connection counters.
    pub link: LinkCounters,
    /// Round trip of each complete tick exchange (write u, read y, write heartbeat), µs.
    pub round_trip_us: Summary,
    /// Early command writes (as soon as a command is accepted), µs.
    pub command_write_us: Summary,
}

impl ModbusReport {
    /// The report of counters and histograms (recorded in ns).
    pub fn new(
        device: String,
        unit_id: u8,
        counters: BridgeCounters,
        link: LinkCounters,
        round_trip: &LatencyHistogram,
        command_write: &LatencyHistogram,
    ) -> Self {
        Self {
            device,
            unit_id,
            counters,
            link,
            round_trip_us: round_trip.summary(Unit::Us),
            command_write_us: command_write.summary(Unit::Us),
        }
    }

    /// Human-readable summary, a few lines.
    pub fn to_text(&self) -> String {
        let c = &self.counters;
        let l = &self.link;
        let r = &self.round_trip_us;
        let w = &self.command_write_us;
        format!(
            "modbus {} (unit {}): {} ticks, {} good reads, {} failed reads, {} out of range, \
             {} failed writes, {} commands clamped to [u_min, u_max] by the bridge, {} exceptions\n\
             modbus link: {} connects, {} reconnects, {} failed connects, {} losses, {} timeouts\n\
             modbus round trip (write u + read y + heartbeat), µs: p50 {:.0}  p90 {:.0}  p99 {:.0}  \
             max {:.0}  ({} exchanges)\n\
             modbus command write, µs: p50 {:.0}  p99 {:.0}  max {:.0}  ({} writes)\n\
             modbus last error: {}",
            self.device,
            self.unit_id,
            c.ticks,
            c.good_reads,
            c.failed_reads,
            c.out_of_range_reads,
            c.failed_writes,
            c.clamped_commands,
            c.exceptions,
            l.connects,
            l.reconnects,
            l.failed_connects,
            l.connection_losses,
            l.timeouts,
            r.p50,
            r.p90,
            r.p99,
            r.max,
            r.count,
            w.p50,
            w.p99,
            w.max,
            w.count,
            c.last_error.as_deref().unwrap_or("none"),
        )
    }
}
