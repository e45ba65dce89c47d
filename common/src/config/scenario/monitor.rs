//! The `[monitor]` table: what the monitor must survive without losing a sample, and what
//! it serves while the stack runs.
//!
//! ```toml
//! [monitor]
//! stall_tolerance_s = 10         # stopped this long, the monitor still loses nothing
//! metrics = "127.0.0.1:9464"     # Prometheus/OpenMetrics endpoint, loopback only by default
//! # metrics_remote = true        # allow an address other hosts can reach
//! record = ["bin", "mcap"]       # samples.bin (always) and samples.mcap, written live
//! min_good_fraction = 0.5        # fewer ticks with a good sensor sample: the run fails
//! ```

use std::net::SocketAddr;

use serde::{Deserialize, Serialize};

use crate::config::error::ConfigError;

/// Default stall tolerance, s of wall clock.
pub const DEFAULT_STALL_TOLERANCE_S: f64 = 10.0;

/// Default share of a run's ticks that must have had a good sensor sample (`[monitor]
/// min_good_fraction`), as a fraction of the ticks.
pub const DEFAULT_MIN_GOOD_FRACTION: f64 = 0.5;

/// Largest stall tolerance a scenario may ask for, s (the queue limit per period is
/// [`crate::services::MAX_MONITOR_QUEUE`]).
pub const MAX_STALL_TOLERANCE_S: f64 = 3600.0;

/// The monitor's table of a scenario.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonitorSpec {
    /// How long the monitor may be stopped (descheduled, SIGSTOPped, paging) without losing
    /// a sample, s of wall clock: sizes its sensor and command queues. Default
    /// [`DEFAULT_STALL_TOLERANCE_S`], as far as [`crate::services::MAX_MONITOR_QUEUE`] allows
    /// at the run's period; a value written in the file is refused beyond that limit.
    #[serde(default)]
    pub stall_tolerance_s: Option<f64>,
    /// `HOST:PORT` of the metrics endpoint (`GET /metrics`); none by default. Port 0 takes
    /// any free port.
    #[serde(default)]
    pub metrics: Option<String>,
    /// Allow a metrics address that is not loopback (the endpoint has no authentication).
    #[serde(default)]
    pub metrics_remote: bool,
    /// The record files the monitor writes while the run goes: `"bin"` (`samples.bin`,
    /// always, what `hil export`, `hil identify` and the soak read) and optionally `"mcap"`
    /// (`samples.mcap`, the layout of `hil export`). Default `["bin"]`.
    #[serde(default)]
    pub record: Option<Vec<RecordFormat>>,
    /// The share of the run's ticks, in [0, 1], that must have had a good sensor sample
    /// (received, no quality bit set) for a run that ended to pass: below it the report says
    /// why (`failed_check`) and `hil run` exits 1. Default [`DEFAULT_MIN_GOOD_FRACTION`]; 0
    /// turns the check off.
    #[serde(default)]
    pub min_good_fraction: Option<f64>,
}

/// A record file of the monitor (`[monitor] record`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RecordFormat {
    /// `samples.bin`: length-delimited bincode records.
    Bin,
    /// `samples.mcap`: MCAP, JSON messages with JSON Schemas.
    Mcap,
}

impl MonitorSpec {
    /// Check the tolerance: positive, finite, at most [`MAX_STALL_TOLERANCE_S`].
    pub fn validate(&self, origin: &str) -> Result<(), ConfigError> {
        if let Some(t) = self.stall_tolerance_s
            && !(t.is_finite() && t > 0.0 && t <= MAX_STALL_TOLERANCE_S)
        {
            return Err(ConfigError::invalid(
                origin,
                "monitor.stall_tolerance_s",
                t.to_string(),
                &format!("must be a positive number of seconds, at most {MAX_STALL_TOLERANCE_S}"),
            ));
        }
        if let Some(f) = self.min_good_fraction
            && !(f.is_finite() && (0.0..=1.0).contains(&f))
        {
            return Err(ConfigError::invalid(
                origin,
                "monitor.min_good_fraction",
                f.to_string(),
                "must be a fraction of the run's ticks, at least 0 (no check) and at most 1 (every tick)",
            ));
        }
        if let Some(r) = &self.record {
            let dup = r.iter().enumerate().any(|(i, f)| r[..i].contains(f));
            if !r.contains(&RecordFormat::Bin) || dup {
                return Err(ConfigError::invalid(
                    origin,
                    "monitor.record",
                    format!("{r:?}").to_lowercase(),
                    "must list \"bin\" (samples.bin, which hil export, hil identify and the soak read), optionally \"mcap\", each once",
                ));
            }
        }
        Ok(())
    }

    /// The monitor writes `samples.mcap` live (`record` lists `"mcap"`).
    pub fn records_mcap(&self) -> bool {
        self.record
            .as_ref()
            .is_some_and(|r| r.contains(&RecordFormat::Mcap))
    }

    /// The share of ticks with a good sensor sample a run needs (`min_good_fraction`, or
    /// [`DEFAULT_MIN_GOOD_FRACTION`]).
    pub fn min_good_fraction(&self) -> f64 {
        self.min_good_fraction.unwrap_or(DEFAULT_MIN_GOOD_FRACTION)
    }

    /// The metrics address, parsed (checked by the scenario's validation).
    pub fn metrics_addr(&self) -> Option<SocketAddr> {
        self.metrics.as_deref().and_then(|a| a.parse().ok())
    }
}

/// Why a metrics address is refused (`None`: it is fine): not `HOST:PORT` with an IP
/// address, or not loopback without `remote`.
pub fn metrics_addr_problem(addr: &str, remote: bool) -> Option<&'static str> {
    match addr.parse::<SocketAddr>() {
        Err(_) => Some("must be an IP address and port, e.g. \"127.0.0.1:9464\""),
        Ok(a) if !a.ip().is_loopback() && !remote => Some(
            "must be a loopback address (127.0.0.1 or [::1]); set metrics_remote = true to serve other hosts",
        ),
        Ok(_) => None,
    }
}
