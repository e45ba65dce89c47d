//! What one bridge is asked to do, checked: [`BridgeOptions`] and [`OptionsError`].

use std::path::PathBuf;

use hil_common::launchfile::{BridgeWake, Role};
use hil_common::services::{StackNames, validate_stack_name};
use thiserror::Error;

/// Default time to wait for the peer bridges, seconds: the launch file's `peer_timeout_s`
/// default (30 s), so that `hil-bridge` by hand waits as long as under `hil run --host`.
pub use hil_common::launchfile::DEFAULT_PEER_TIMEOUT_S;

/// Default (and smallest) queue of the bridge's subscriber on the sensor and command
/// services it sends, samples: the services' own subscriber queue
/// (`hil_common::services::Qos::SENSOR`, `Qos::COMMAND`).
pub const DEFAULT_QUEUE: usize = 4096;

/// Largest queue, samples (64 B to 208 B each).
pub const MAX_QUEUE: usize = 65_536;

/// Most endpoints in `--listen` or `--connect`.
pub const MAX_ENDPOINTS: usize = 16;

/// Certificates and key of Zenoh's TLS transport (PEM files).
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct Tls {
    /// The certificate authority both sides trust.
    pub root_ca: Option<PathBuf>,
    /// This bridge's certificate.
    pub cert: Option<PathBuf>,
    /// This bridge's private key.
    pub key: Option<PathBuf>,
}

impl Tls {
    /// No TLS file given.
    pub fn is_empty(&self) -> bool {
        self.root_ca.is_none() && self.cert.is_none() && self.key.is_none()
    }
}

/// One bridge's task, checked.
#[derive(Debug, Clone)]
pub struct BridgeOptions {
    /// This host's part of the stack (its own iceoryx2 domain, `<stack>@<host>`).
    pub names: StackNames,
    /// This host's name.
    pub host: String,
    /// The processes on this host; the others are elsewhere.
    pub here: Vec<Role>,
    /// The other hosts' bridges to wait for (empty: wait for any one).
    pub expect: Vec<String>,
    /// Zenoh endpoints to listen on (`tcp/HOST:PORT`, `tls/HOST:PORT`).
    pub listen: Vec<String>,
    /// Zenoh endpoints to connect to.
    pub connect: Vec<String>,
    /// A Zenoh configuration file (JSON5) to start from.
    pub zenoh_config: Option<PathBuf>,
    /// TLS files.
    pub tls: Tls,
    /// Where `bridge.json` is written at the end (none: not written).
    pub out: Option<PathBuf>,
    /// How long to wait for the peers before giving up, s.
    pub peer_timeout_s: f64,
    /// The bridge's subscriber queue on the sensor and command services it sends, samples
    /// (see [`crate::export`]).
    pub queue: usize,
    /// How the bridge waits for local samples (`--wake`; [`BridgeWake::Event`] unless set).
    pub wake: BridgeWake,
}

/// A bridge option that cannot be used.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum OptionsError {
    /// A value outside its range or of the wrong form.
    #[error("{field} = {value}: {reason}")]
    Invalid {
        /// The option (`--queue`).
        field: String,
        /// The value given.
        value: String,
        /// What was expected.
        reason: String,
    },
}

fn invalid(field: &str, value: impl ToString, reason: impl ToString) -> OptionsError {
    OptionsError::Invalid {
        field: field.into(),
        value: value.to_string(),
        reason: reason.to_string(),
    }
}

/// A role name: `monitor`, `controller` or `plant`.
pub fn parse_role(s: &str) -> Result<Role, OptionsError> {
    match s {
        "monitor" => Ok(Role::Monitor),
        "controller" => Ok(Role::Controller),
        "plant" => Ok(Role::Plant),
        other => Err(invalid(
            "--here",
            format!("{other:?}"),
            "expected monitor, controller or plant",
        )),
    }
}

/// A Zenoh endpoint of a transport this bridge has: `tcp/…` or `tls/…`.
pub fn check_endpoint(field: &str, e: &str) -> Result<(), OptionsError> {
    let proto = e.split_once('/').map(|(p, _)| p);
    match proto {
        Some("tcp" | "tls") => {}
        _ => {
            return Err(invalid(
                field,
                format!("{e:?}"),
                "expected tcp/HOST:PORT or tls/HOST:PORT",
            ));
        }
    }
    e.parse::<zenoh::config::EndPoint>()
        .map(|_| ())
        .map_err(|err| {
            invalid(
                field,
                format!("{e:?}"),
                format!("not a Zenoh endpoint: {err}"),
            )
        })
}

impl BridgeOptions {
    /// Check everything but the files (read when the session opens).
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        stack: &str,
        host: &str,
        here: &[String],
        expect: &[String],
        listen: Vec<String>,
        connect: Vec<String>,
        zenoh_config: Option<PathBuf>,
        tls: Tls,
        out: Option<PathBuf>,
        peer_timeout_s: f64,
        queue: usize,
    ) -> Result<Self, OptionsError> {
        validate_stack_name(host).map_err(|e| invalid("--host", format!("{host:?}"), e))?;
        let names = StackNames::on_host(stack, host)
            .map_err(|e| invalid("--stack", format!("{stack:?}"), e))?;
        let mut roles = Vec::new();
        for r in here {
            let role = parse_role(r)?;
            if roles.contains(&role) {
                return Err(invalid("--here", format!("{r:?}"), "named twice"));
            }
            roles.push(role);
        }
        if roles.len() == 3 {
            return Err(invalid(
                "--here",
                here.join(","),
                "all three processes on this host: there is nothing to bridge",
            ));
        }
        for h in expect {
            validate_stack_name(h).map_err(|e| invalid("--expect", format!("{h:?}"), e))?;
            if h == host {
                return Err(invalid("--expect", format!("{h:?}"), "is this host itself"));
            }
        }
        for (field, list) in [("--listen", &listen), ("--connect", &connect)] {
            if list.len() > MAX_ENDPOINTS {
                return Err(invalid(
                    field,
                    list.len(),
                    format!("at most {MAX_ENDPOINTS} endpoints"),
                ));
            }
            for e in list {
                check_endpoint(field, e)?;
            }
        }
        if listen.is_empty() && connect.is_empty() && zenoh_config.is_none() {
            return Err(invalid(
                "--listen/--connect",
                "(none)",
                "give at least one endpoint (or a --zenoh-config that has them): scouting is off",
            ));
        }
        if !(peer_timeout_s.is_finite() && peer_timeout_s > 0.0 && peer_timeout_s <= 3600.0) {
            return Err(invalid(
                "--peer-timeout-s",
                peer_timeout_s,
                "must be in (0, 3600] seconds",
            ));
        }
        if !(DEFAULT_QUEUE..=MAX_QUEUE).contains(&queue) {
            return Err(invalid(
                "--queue",
                queue,
                format!(
                    "must be in {DEFAULT_QUEUE}..={MAX_QUEUE} samples (at least the services' own subscriber queue)"
                ),
            ));
        }
        let uses_tls = listen.iter().chain(&connect).any(|e| e.starts_with("tls/"));
        if uses_tls && tls.root_ca.is_none() {
            return Err(invalid(
                "--tls-root-ca",
                "(none)",
                "a tls/ endpoint needs the certificate authority (and --tls-cert/--tls-key on a side that listens)",
            ));
        }
        if tls.cert.is_some() != tls.key.is_some() {
            return Err(invalid(
                if tls.cert.is_some() {
                    "--tls-key"
                } else {
                    "--tls-cert"
                },
                "(none)",
                "--tls-cert and --tls-key go together",
            ));
        }
        Ok(Self {
            names,
            host: host.into(),
            here: roles,
            expect: expect.to_vec(),
            listen,
            connect,
            zenoh_config,
            tls,
            out,
            peer_timeout_s,
            queue,
            wake: BridgeWake::Event,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn opts(here: &[&str], listen: &[&str], queue: usize) -> Result<BridgeOptions, OptionsError> {
        BridgeOptions::new(
            "rig1",
            "sim-pc",
            &here.iter().map(|s| s.to_string()).collect::<Vec<_>>(),
            &[],
            listen.iter().map(|s| s.to_string()).collect(),
            vec![],
            None,
            Tls::default(),
            None,
            10.0,
            queue,
        )
    }

    #[test]
    fn a_good_task_is_taken_as_given() {
        let o = opts(&["plant"], &["tcp/127.0.0.1:7447"], DEFAULT_QUEUE).unwrap();
        assert_eq!(o.names.arg(), "rig1@sim-pc");
        assert_eq!(o.here, vec![Role::Plant]);
    }

    #[test]
    fn each_bad_option_is_named_with_its_value_and_limit() {
        let e = opts(&["plant", "pump"], &["tcp/127.0.0.1:7447"], DEFAULT_QUEUE)
            .unwrap_err()
            .to_string();
        assert!(e.contains("--here") && e.contains("pump"), "{e}");
        let e = opts(
            &["plant", "monitor", "controller"],
            &["tcp/127.0.0.1:7447"],
            DEFAULT_QUEUE,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("nothing to bridge"), "{e}");
        let e = opts(&["plant"], &["http/127.0.0.1:80"], DEFAULT_QUEUE)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--listen") && e.contains("http/127.0.0.1:80"),
            "{e}"
        );
        // Zenoh's UDP link is not built (docs/multihost.md).
        let e = opts(&["plant"], &["udp/127.0.0.1:7447"], DEFAULT_QUEUE)
            .unwrap_err()
            .to_string();
        assert!(e.contains("expected tcp/HOST:PORT or tls/HOST:PORT"), "{e}");
        let e = opts(&["plant"], &[], DEFAULT_QUEUE)
            .unwrap_err()
            .to_string();
        assert!(e.contains("at least one endpoint"), "{e}");
        let e = opts(&["plant"], &["tcp/127.0.0.1:7447"], MAX_QUEUE + 1)
            .unwrap_err()
            .to_string();
        assert!(e.contains("--queue = 65537") && e.contains("65536"), "{e}");
        let e = opts(&["plant"], &["tcp/127.0.0.1:7447"], 64)
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("--queue = 64") && e.contains("4096..=65536"),
            "{e}"
        );
        let e = opts(&["plant"], &["tls/127.0.0.1:7447"], DEFAULT_QUEUE)
            .unwrap_err()
            .to_string();
        assert!(e.contains("--tls-root-ca"), "{e}");
    }
}
