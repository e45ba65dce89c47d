//! What the OPC UA plant counts and measures, as written to stdout and `opcua.json` at exit.

use std::collections::BTreeMap;

use hil_common::histogram::{Summary, Unit};
use serde::Serialize;

use super::OpcuaPlant;
use crate::field::{FieldCounters, FieldLink, LinkCounters};

/// The OPC UA plant's exit report (`opcua.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OpcuaReport {
    /// The endpoint URL.
    pub endpoint: String,
    /// Policy, mode and identity (`Basic256Sha256/SignAndEncrypt, user operator`).
    pub security: String,
    /// The node ids of y, u and the heartbeat.
    pub nodes: BTreeMap<&'static str, String>,
    /// Field plant counters.
    pub counters: FieldCounters,
    /// Connection counters.
    pub link: LinkCounters,
    /// Round trip of each complete tick exchange (write u and heartbeat, read y), µs.
    pub round_trip_us: Summary,
    /// Early command writes (as soon as a command is accepted), µs.
    pub command_write_us: Summary,
    /// Reads of y per status code (`Good`, `BadSensorFailure`, `UncertainLastUsableValue`).
    pub statuses: BTreeMap<String, u64>,
    /// Age of y when read (now − its source timestamp, or its server timestamp), µs.
    pub value_age_us: Summary,
    /// The age above which a value is a bad read, ms.
    pub max_age_ms: f64,
    /// Values older than `max_age_ms` (bad reads, among `counters.doubtful_reads`).
    pub stale_reads: u64,
    /// Values without a timestamp (their age is unknown).
    pub reads_without_timestamp: u64,
    /// The first source timestamp of y seen (RFC 3339).
    pub first_source_timestamp: Option<String>,
    /// The last.
    pub last_source_timestamp: Option<String>,
}

impl OpcuaReport {
    /// The report of a plant.
    pub fn of(p: &OpcuaPlant) -> Self {
        let l = p.link();
        let s = l.spec();
        let mut nodes = BTreeMap::from([("y", s.y.node.clone()), ("u", s.u.node.clone())]);
        if let Some(h) = &s.heartbeat {
            nodes.insert("heartbeat", h.node.clone());
        }
        let r = l.reads();
        Self {
            endpoint: l.endpoint().to_string(),
            security: l.security().label(),
            nodes,
            counters: p.counters().clone(),
            link: l.counters(),
            round_trip_us: p.round_trip().summary(Unit::Us),
            command_write_us: p.command_write().summary(Unit::Us),
            statuses: r.statuses.clone(),
            value_age_us: r.age.summary(Unit::Us),
            max_age_ms: l.max_age_ms(),
            stale_reads: r.stale,
            reads_without_timestamp: r.without_timestamp,
            first_source_timestamp: r.first_source_timestamp.clone(),
            last_source_timestamp: r.last_source_timestamp.clone(),
        }
    }

    /// Human-readable summary, a few lines.
    pub fn to_text(&self) -> String {
        let c = &self.counters;
        let l = &self.link;
        let r = &self.round_trip_us;
        let a = &self.value_age_us;
        let statuses: Vec<String> = self
            .statuses
            .iter()
            .map(|(k, v)| format!("{k} {v}"))
            .collect();
        format!(
            "opcua {} ({}): {} ticks, {} good reads, {} failed reads, {} doubtful (Bad, Uncertain or stale), \
             {} out of range, {} failed writes, {} commands clamped to [u_min, u_max] by the bridge, {} refusals\n\
             opcua link: {} connects, {} reconnects, {} failed connects, {} losses, {} timeouts\n\
             opcua round trip (write u + heartbeat, read y), µs: p50 {:.0}  p90 {:.0}  p99 {:.0}  max {:.0}  ({} exchanges)\n\
             opcua y statuses: {}; value age, µs: p50 {:.0}  p99 {:.0}  ({} older than {} ms)\n\
             opcua last error: {}",
            self.endpoint,
            self.security,
            c.ticks,
            c.good_reads,
            c.failed_reads,
            c.doubtful_reads,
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
            if statuses.is_empty() {
                "none".into()
            } else {
                statuses.join(", ")
            },
            a.p50,
            a.p99,
            self.stale_reads,
            self.max_age_ms,
            c.last_error.as_deref().unwrap_or("none"),
        )
    }
}
