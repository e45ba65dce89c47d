//! One host's part of a stack split across machines: which processes run here, which
//! elsewhere, and the arguments of this host's bridge (`hil-bridge`).
//!
//! The bridge listens on this host's `listen` endpoints and connects to those of every
//! host before it in the `[hosts]` table (alphabetical order), so each pair of hosts has
//! exactly one side that dials; it waits for the bridges of every other host that carries
//! processes ([`HostPart::bridge_args`]).

use std::path::Path;

use anyhow::bail;
use hil_common::launchfile::{LaunchFile, Role};
use hil_common::services::StackNames;

/// What runs on one host of a split stack.
#[derive(Debug, Clone)]
pub struct HostPart {
    /// This host.
    pub host: String,
    /// The processes here, in start order.
    pub here: Vec<Role>,
    /// The processes elsewhere, in start order.
    pub remote: Vec<Role>,
    /// The other hosts that carry processes.
    pub peers: Vec<String>,
    /// Connect endpoints: the `listen` endpoints of the hosts before this one.
    pub connect: Vec<String>,
}

impl HostPart {
    /// The part of `launch` on `host`; `None` for a stack on one host (no `[hosts]`).
    /// `host` is required exactly when the launch file has hosts.
    pub fn of(launch: &LaunchFile, host: Option<&str>) -> anyhow::Result<Option<Self>> {
        let names: Vec<&str> = launch.hosts.iter().map(|h| h.name.as_str()).collect();
        let host = match (host, names.is_empty()) {
            (None, true) => return Ok(None),
            (Some(h), true) => bail!(
                "--host {h}: the launch file has no [hosts] table; --host runs one host's part of a stack split across hosts"
            ),
            (None, false) => bail!(
                "the launch file places its processes on hosts {}: give --host NAME to run one host's part",
                names.join(", ")
            ),
            (Some(h), false) => h,
        };
        let Some(pos) = names.iter().position(|n| *n == host) else {
            bail!(
                "--host {host}: not in the launch file's [hosts] ({})",
                names.join(", ")
            );
        };
        let here = launch.roles_on(Some(host));
        let remote: Vec<Role> = Role::ALL
            .into_iter()
            .filter(|r| !here.contains(r))
            .collect();
        let carrying = |h: &str| {
            launch
                .processes
                .iter()
                .any(|p| p.host.as_deref() == Some(h))
        };
        let peers = names
            .iter()
            .filter(|n| **n != host && carrying(n))
            .map(|n| n.to_string())
            .collect();
        let connect = launch.hosts[..pos]
            .iter()
            .filter(|h| carrying(&h.name))
            .flat_map(|h| h.listen.iter().cloned())
            .collect();
        Ok(Some(Self {
            host: host.into(),
            here,
            remote,
            peers,
            connect,
        }))
    }

    /// This part's names: the stack in its own iceoryx2 domain `<stack>@<host>`.
    pub fn names(&self, stack: &str) -> anyhow::Result<StackNames> {
        Ok(StackNames::on_host(stack, &self.host)?)
    }

    /// The arguments of this host's `hil-bridge`, writing `bridge.json` into `dir`.
    pub fn bridge_args(&self, launch: &LaunchFile, dir: &Path) -> Vec<String> {
        let spec = launch
            .host(&self.host)
            .expect("HostPart::of checked the host");
        let mut a = vec![
            "--stack".to_string(),
            launch.stack.clone(),
            "--host".into(),
            self.host.clone(),
            "--here".into(),
            self.here
                .iter()
                .map(|r| r.as_str())
                .collect::<Vec<_>>()
                .join(","),
            "--peer-timeout-s".into(),
            launch.peer_timeout_s.to_string(),
            "--out".into(),
            dir.display().to_string(),
        ];
        if !self.peers.is_empty() {
            a.push("--expect".into());
            a.push(self.peers.join(","));
        }
        if spec.bridge_wake == hil_common::launchfile::BridgeWake::Busy {
            a.push("--wake".into());
            a.push("busy".into());
        }
        for e in &spec.listen {
            a.push("--listen".into());
            a.push(e.clone());
        }
        for e in &self.connect {
            a.push("--connect".into());
            a.push(e.clone());
        }
        if let Some(t) = &spec.tls {
            a.push("--tls-root-ca".into());
            a.push(t.root_ca.display().to_string());
            if let (Some(c), Some(k)) = (&t.cert, &t.key) {
                a.push("--tls-cert".into());
                a.push(c.display().to_string());
                a.push("--tls-key".into());
                a.push(k.display().to_string());
            }
        }
        if let Some(z) = &spec.zenoh_config {
            a.push("--zenoh-config".into());
            a.push(z.display().to_string());
        }
        a
    }
}
