//! What the bridge counts and measures, as written to stdout and `modbus.json` at exit.

use hil_common::histogram::{LatencyHistogram, Summary, Unit};
use serde::Serialize;

use crate::field::{FieldCounters, LinkCounters};

/// The bridge's exit report (`modbus.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModbusReport {
    /// `host:port` of the device.
    pub device: String,
    /// Unit identifier.
    pub unit_id: u8,
    /// Bridge counters.
    pub counters: FieldCounters,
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
        counters: FieldCounters,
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
