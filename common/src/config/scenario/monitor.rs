//! The `[monitor]` table: what the monitor serves while the stack runs.
//!
//! ```toml
//! [monitor]
//! metrics = "127.0.0.1:9464"   # Prometheus/OpenMetrics endpoint, loopback only by default
//! # metrics_remote = true      # allow an address other hosts can reach
//! ```

use std::net::SocketAddr;

use serde::{Deserialize, Serialize};

/// The monitor's live outputs.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MonitorSpec {
    /// `HOST:PORT` of the metrics endpoint (`GET /metrics`); none by default. Port 0 takes
    /// any free port.
    #[serde(default)]
    pub metrics: Option<String>,
    /// Allow a metrics address that is not loopback (the endpoint has no authentication).
    #[serde(default)]
    pub metrics_remote: bool,
}

impl MonitorSpec {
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
