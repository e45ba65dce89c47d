//! What a field plant counts, whatever its protocol.

use serde::Serialize;

/// Counters of a field plant, in ticks or requests as named.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct FieldCounters {
    /// Ticks handled.
    pub ticks: u64,
    /// Ticks whose y was read and plausible (quality `GOOD`).
    pub good_reads: u64,
    /// Ticks whose y could not be read: link down, timeout, refusal (`BAD_READ`).
    pub failed_reads: u64,
    /// Ticks whose y was read but not finite or outside `plant.x2_range` (`OUT_OF_RANGE`).
    pub out_of_range_reads: u64,
    /// Command or heartbeat writes that did not reach the device.
    pub failed_writes: u64,
    /// Commands outside [u_min, u_max] (clamped) or not finite (the last value held).
    pub clamped_commands: u64,
    /// Requests the device refused: Modbus exception answers, OPC UA Bad status codes.
    pub exceptions: u64,
    /// Ticks whose y was read with a status that says it must not be used: OPC UA Bad or
    /// Uncertain, or older than allowed (`BAD_READ`; not among `failed_reads`).
    pub doubtful_reads: u64,
    /// The last error, with its tick (`None` if there was none).
    pub last_error: Option<String>,
}
