//! `[monitor]`: what the monitor must survive without losing a sample.

use serde::{Deserialize, Serialize};

use crate::config::error::ConfigError;

/// Default stall tolerance, s of wall clock.
pub const DEFAULT_STALL_TOLERANCE_S: f64 = 10.0;

/// Largest stall tolerance a scenario may ask for, s (the queue limit per period is
/// [`crate::services::MAX_MONITOR_QUEUE`]).
pub const MAX_STALL_TOLERANCE_S: f64 = 3600.0;

/// The monitor's table of a scenario.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonitorSpec {
    /// How long the monitor may be stopped (descheduled, SIGSTOPped, paging) without losing
    /// a sample, s of wall clock: sizes its sensor and command queues. Default
    /// [`DEFAULT_STALL_TOLERANCE_S`], as far as [`crate::services::MAX_MONITOR_QUEUE`] allows
    /// at the run's period; a value written in the file is refused beyond that limit.
    #[serde(default)]
    pub stall_tolerance_s: Option<f64>,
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
        Ok(())
    }
}
