//! The hosts of a stack split across machines: the `[hosts]` table of a launch file and
//! the `host` key of each `[[process]]` ([`HostSpec`], checked by [`check_placement`]).
//!
//! ```toml
//! peer_timeout_s = 30                       # optional: how long a host waits for the others
//!
//! [hosts.sim-pc]                            # one table per host, named like a stack
//! listen = ["tcp/198.18.0.1:7447"]          # where this host's bridge listens (Zenoh endpoints)
//! [hosts.target]
//! listen = ["tls/198.18.0.2:7447"]
//! tls = { root_ca = "ca.pem", cert = "target.pem", key = "target-key.pem" }   # optional, PEM
//! zenoh_config = "target.json5"             # optional: a Zenoh configuration to start from
//! bridge_wake = "busy"                      # optional: "event" (default) or "busy"
//!
//! [[process]]
//! name = "plant"
//! host = "sim-pc"
//! ```
//!
//! With a `[hosts]` table every process names its host (all three `[[process]]` tables
//! are then required), at least two hosts carry processes, and `hil run FILE --host NAME`
//! runs one host's part. Each host's bridge listens on its own `listen` endpoints and
//! connects to those of the hosts before it in the table's (alphabetical) order. Paths are
//! relative to the launch file.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::error::ConfigError;
use crate::services::validate_stack_name;

/// Default time a host waits for the other hosts' bridges and processes, seconds.
pub const DEFAULT_PEER_TIMEOUT_S: f64 = 30.0;

/// Most endpoints a host may listen on.
pub const MAX_LISTEN: usize = 16;

/// TLS files of one host (PEM).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TlsFiles {
    /// The certificate authority every host trusts.
    pub root_ca: PathBuf,
    /// This host's certificate (with `key`: mutual TLS).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cert: Option<PathBuf>,
    /// This host's private key.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub key: Option<PathBuf>,
}

/// How a host's bridge waits for the samples its processes publish.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum BridgeWake {
    /// Sleep until the publisher's event: no CPU while idle, one wake-up per sample sent.
    #[default]
    Event,
    /// Spin on the local queues (yielding the CPU to whoever else is runnable): a core
    /// kept busy, no wake-up on the way out (docs/multihost.md, "Busy bridge").
    Busy,
}

/// One `[hosts.<name>]` table as written.
#[derive(Debug, Clone, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct HostToml {
    #[serde(default)]
    pub(super) listen: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) tls: Option<TlsFiles>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) zenoh_config: Option<PathBuf>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(super) bridge_wake: Option<String>,
}

/// One host of the stack, checked.
#[derive(Debug, Clone, PartialEq)]
pub struct HostSpec {
    /// Its name.
    pub name: String,
    /// Where its bridge listens (Zenoh endpoints: `tcp/HOST:PORT`, `tls/HOST:PORT`).
    pub listen: Vec<String>,
    /// Its TLS files (resolved against the launch file's directory).
    pub tls: Option<TlsFiles>,
    /// Its Zenoh configuration file.
    pub zenoh_config: Option<PathBuf>,
    /// How its bridge waits for local samples.
    pub bridge_wake: BridgeWake,
}

impl HostSpec {
    pub(super) fn to_toml(&self) -> HostToml {
        HostToml {
            listen: self.listen.clone(),
            tls: self.tls.clone(),
            zenoh_config: self.zenoh_config.clone(),
            bridge_wake: match self.bridge_wake {
                BridgeWake::Event => None,
                BridgeWake::Busy => Some("busy".into()),
            },
        }
    }
}

/// A Zenoh endpoint the bridge speaks: `tcp/` or `tls/` + `HOST:PORT`.
pub fn check_endpoint(origin: &str, field: &str, e: &str) -> Result<(), ConfigError> {
    let bad = |why: &str| ConfigError::invalid(origin, field, format!("{e:?}"), why);
    let Some((proto, addr)) = e.split_once('/') else {
        return Err(bad("expected tcp/HOST:PORT or tls/HOST:PORT"));
    };
    if !matches!(proto, "tcp" | "tls") {
        return Err(bad("expected tcp/HOST:PORT or tls/HOST:PORT"));
    }
    let addr = addr.split(['?', '#']).next().unwrap_or(addr);
    let port = addr.rsplit_once(':').map(|(h, p)| (h, p.parse::<u16>()));
    match port {
        Some((h, Ok(p))) if !h.is_empty() && p > 0 => Ok(()),
        _ => Err(bad(
            "expected HOST:PORT after the protocol, with a port in 1..=65535",
        )),
    }
}

/// The `[hosts]` table, checked, in the table's order.
pub(super) fn hosts(
    given: Option<&std::collections::BTreeMap<String, HostToml>>,
    origin: &str,
    base_dir: &Path,
) -> Result<Vec<HostSpec>, ConfigError> {
    let Some(table) = given else {
        return Ok(vec![]);
    };
    let mut out = Vec::new();
    for (name, h) in table {
        validate_stack_name(name).map_err(|e| {
            ConfigError::invalid(
                origin,
                &format!("hosts.{name}"),
                name.clone(),
                &e.to_string(),
            )
        })?;
        let field = format!("hosts.{name}.listen");
        if h.listen.is_empty() {
            return Err(ConfigError::invalid(
                origin,
                &field,
                "[]".into(),
                "name at least one endpoint its bridge listens on, e.g. [\"tcp/198.18.0.1:7447\"]",
            ));
        }
        if h.listen.len() > MAX_LISTEN {
            return Err(ConfigError::invalid(
                origin,
                &field,
                h.listen.len().to_string(),
                &format!("at most {MAX_LISTEN} endpoints"),
            ));
        }
        for (j, e) in h.listen.iter().enumerate() {
            check_endpoint(origin, &format!("{field}[{j}]"), e)?;
        }
        let tls = h.tls.as_ref().map(|t| TlsFiles {
            root_ca: base_dir.join(&t.root_ca),
            cert: t.cert.as_ref().map(|p| base_dir.join(p)),
            key: t.key.as_ref().map(|p| base_dir.join(p)),
        });
        if let Some(t) = &tls
            && t.cert.is_some() != t.key.is_some()
        {
            return Err(ConfigError::invalid(
                origin,
                &format!("hosts.{name}.tls"),
                "(cert or key alone)".into(),
                "cert and key go together",
            ));
        }
        if h.listen.iter().any(|e| e.starts_with("tls/"))
            && tls.as_ref().is_none_or(|t| t.cert.is_none())
        {
            return Err(ConfigError::invalid(
                origin,
                &format!("hosts.{name}.tls"),
                "(missing)".into(),
                "a host that listens on tls/ needs tls = { root_ca, cert, key }",
            ));
        }
        let bridge_wake = match h.bridge_wake.as_deref() {
            None | Some("event") => BridgeWake::Event,
            Some("busy") => BridgeWake::Busy,
            Some(other) => {
                return Err(ConfigError::invalid(
                    origin,
                    &format!("hosts.{name}.bridge_wake"),
                    format!("{other:?}"),
                    "expected \"event\" (the default) or \"busy\"",
                ));
            }
        };
        out.push(HostSpec {
            name: name.clone(),
            listen: h.listen.clone(),
            tls,
            zenoh_config: h.zenoh_config.as_ref().map(|p| base_dir.join(p)),
            bridge_wake,
        });
    }
    Ok(out)
}

/// With hosts, every process names one of them and at least two carry processes; without,
/// no process names a host. `placed[i]` is `(process index in the file, name, host)`.
pub(super) fn check_placement(
    hosts: &[HostSpec],
    placed: &[(usize, String, Option<String>)],
    origin: &str,
) -> Result<(), ConfigError> {
    if hosts.is_empty() {
        if let Some((i, _, Some(h))) = placed.iter().find(|(_, _, h)| h.is_some()) {
            return Err(ConfigError::invalid(
                origin,
                &format!("process[{i}].host"),
                format!("{h:?}"),
                "a process placed on a host needs a [hosts] table that names it (with its listen endpoints)",
            ));
        }
        return Ok(());
    }
    for role in ["monitor", "controller", "plant"] {
        if !placed.iter().any(|(_, n, _)| n == role) {
            return Err(ConfigError::invalid(
                origin,
                "process",
                format!("(no {role})"),
                &format!(
                    "with a [hosts] table every process is placed: add [[process]] name = \"{role}\" with its host"
                ),
            ));
        }
    }
    let names: Vec<&str> = hosts.iter().map(|h| h.name.as_str()).collect();
    let mut used: Vec<&str> = Vec::new();
    for (i, _, h) in placed {
        let Some(h) = h else {
            return Err(ConfigError::invalid(
                origin,
                &format!("process[{i}].host"),
                "(missing)".into(),
                &format!(
                    "with a [hosts] table every process names its host, one of {}",
                    names.join(", ")
                ),
            ));
        };
        if !names.contains(&h.as_str()) {
            return Err(ConfigError::invalid(
                origin,
                &format!("process[{i}].host"),
                format!("{h:?}"),
                &format!("not in [hosts] (hosts: {})", names.join(", ")),
            ));
        }
        if !used.contains(&h.as_str()) {
            used.push(h);
        }
    }
    if used.len() < 2 {
        return Err(ConfigError::invalid(
            origin,
            "hosts",
            used.join(", "),
            "every process is on one host: there is nothing to bridge (remove [hosts] and the host keys)",
        ));
    }
    Ok(())
}

/// A controller on another host than its plant cannot use `--wake predictive`: it would
/// sleep to the plant's `t_sched_ns`, a time on the plant host's clock (see
/// docs/multihost.md, "Clocks"). `args[i]` is `(process index, name, args)`.
pub(super) fn check_wake_across_hosts(
    placed: &[(usize, String, Option<String>)],
    args: &[(usize, String, Vec<String>)],
    origin: &str,
) -> Result<(), ConfigError> {
    let host_of = |role: &str| {
        placed
            .iter()
            .find(|(_, n, _)| n == role)
            .and_then(|(_, _, h)| h.clone())
    };
    if host_of("controller") == host_of("plant") {
        return Ok(());
    }
    for (i, name, a) in args.iter().filter(|(_, n, _)| n == "controller") {
        let predictive = a.iter().enumerate().any(|(j, x)| {
            x == "--wake=predictive"
                || (x == "--wake" && a.get(j + 1).is_some_and(|v| v == "predictive"))
        });
        if predictive {
            return Err(ConfigError::invalid(
                origin,
                &format!("process[{i}].args"),
                format!("{a:?}"),
                &format!(
                    "the {name} is on another host than the plant: --wake predictive would time its wake-ups by the plant host's clock; use --wake event or busy"
                ),
            ));
        }
    }
    Ok(())
}
