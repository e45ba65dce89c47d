//! What the launcher asks of a stack: readiness marks and whether they exist, the nodes
//! that are alive, and the removal of what dead nodes left behind.

use std::fmt::Debug;

use iceoryx2::node::{NodeCleanupFailure, NodeView};
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::event::PortFactory as EventFactory;
use thiserror::Error;

use super::{Result, Transport, TransportError, service_name};
use crate::services::{Pattern, ServiceId, StackNames};

impl Transport {
    /// Create this process's readiness mark `ready/<role>` (an event service). Call it once
    /// every port is set up; the service exists as long as the returned mark is held.
    pub fn announce_ready(&self) -> Result<ReadyMark> {
        self.announce_ready_of(&self.role)
    }

    /// Create the readiness mark `ready/<role>` of a process that runs on another host
    /// (the bridge holds it here while that process is ready there), so that the processes
    /// of this host wait for it exactly as for a local one.
    pub fn announce_ready_of(&self, role: &str) -> Result<ReadyMark> {
        let (_, factory) = self.event(&ServiceId::Ready(role.into()))?;
        Ok(ReadyMark { _factory: factory })
    }
}

/// Keeps the readiness service `ready/<role>` alive (see [`Transport::announce_ready`]).
pub struct ReadyMark {
    _factory: EventFactory<ipc::Service>,
}

impl Debug for ReadyMark {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("ReadyMark")
    }
}

fn pattern(p: Pattern) -> MessagingPattern {
    match p {
        Pattern::PublishSubscribe => MessagingPattern::PublishSubscribe,
        Pattern::Event => MessagingPattern::Event,
    }
}

/// Which of `services` do not exist (yet) on the stack; empty means all are there.
/// The launcher polls this for readiness.
pub fn missing_services(names: &StackNames, services: &[ServiceId]) -> Result<Vec<String>> {
    let cfg = names.iceoryx_config();
    let mut missing = Vec::new();
    for id in services {
        let full = names.service(id);
        let exists = <ipc::Service as iceoryx2::service::Service>::does_exist(
            &service_name(&full)?,
            &cfg,
            pattern(id.pattern()),
        )
        .map_err(|e| TransportError::Query {
            service: full.clone(),
            source: e,
        })?;
        if !exists {
            missing.push(full);
        }
    }
    Ok(missing)
}

/// A node of a stack that is alive.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeInfo {
    /// Node name (the process role).
    pub name: String,
    /// Owning process.
    pub pid: i32,
}

impl NodeInfo {
    /// Whether the node is one of the loop's own (see [`is_loop_node`]).
    pub fn is_loop(&self) -> bool {
        is_loop_node(&self.name)
    }
}

/// Whether a node name is one of the loop's own: `plant`, `controller`, `monitor`, or a
/// bridge's (`bridge`, `bridge-…`). Every other node is a tool attached to the stack for a
/// while: `hil ls` (`ls-<pid>`), `hil top` (`top-<pid>`), a progress line
/// (`progress-<pid>`), `hil setpoint` (`setpoint-<pid>`).
pub fn is_loop_node(name: &str) -> bool {
    matches!(name, "plant" | "controller" | "monitor" | "bridge") || name.starts_with("bridge-")
}

/// What [`remove_stale_nodes`] did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct StaleCleanup {
    /// Dead nodes whose resources were removed.
    pub removed: Vec<NodeInfo>,
    /// Dead nodes whose resources could not be removed, with the reason.
    pub failed: Vec<(NodeInfo, CleanupFailure)>,
}

/// Why the resources of a dead node could not be removed: iceoryx2's error, displayed in
/// its debug form (e.g. `InsufficientPermissions`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("{source:?}")]
pub struct CleanupFailure {
    /// iceoryx2's error.
    pub source: NodeCleanupFailure,
}

fn node_info<V: NodeView>(v: &V) -> NodeInfo {
    match v.details() {
        Some(d) => NodeInfo {
            name: d.name().as_str().into(),
            pid: d.process_id().value(),
        },
        None => NodeInfo {
            name: "?".into(),
            pid: 0,
        },
    }
}

/// The nodes of the stack whose process is alive.
pub fn alive_nodes(names: &StackNames) -> Result<Vec<NodeInfo>> {
    let mut alive = Vec::new();
    Node::<ipc::Service>::list(&names.iceoryx_config(), |st| {
        if let NodeState::Alive(v) = &st {
            alive.push(node_info(v));
        }
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::Nodes {
        stack: names.stack().into(),
        source: e,
    })?;
    Ok(alive)
}

/// Whether the stack's domain holds a node that is not dead: alive, or one iceoryx2 cannot
/// read yet (a node being created, whose details are not written) or may not read.
pub fn any_node_not_dead(names: &StackNames) -> Result<bool> {
    let mut found = false;
    Node::<ipc::Service>::list(&names.iceoryx_config(), |st| {
        if !matches!(st, NodeState::Dead(_)) {
            found = true;
            return CallbackProgression::Stop;
        }
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::Nodes {
        stack: names.stack().into(),
        source: e,
    })?;
    Ok(found)
}

/// The nodes of the stack whose process is gone without cleaning up (a crash, SIGKILL):
/// what [`remove_stale_nodes`] would remove.
pub fn dead_nodes(names: &StackNames) -> Result<Vec<NodeInfo>> {
    let mut dead = Vec::new();
    Node::<ipc::Service>::list(&names.iceoryx_config(), |st| {
        if let NodeState::Dead(v) = &st {
            dead.push(node_info(v));
        }
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::Nodes {
        stack: names.stack().into(),
        source: e,
    })?;
    Ok(dead)
}

/// The full names of every service that exists in the stack's domain (iceoryx2 service
/// discovery), sorted, e.g. `hil/demo/sensor`.
pub fn service_names(names: &StackNames) -> Result<Vec<String>> {
    let mut out = Vec::new();
    <ipc::Service as iceoryx2::service::Service>::list(&names.iceoryx_config(), |s| {
        out.push(s.static_details.name().as_str().to_string());
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::Services {
        stack: names.stack().into(),
        source: e,
    })?;
    out.sort();
    out.dedup();
    Ok(out)
}

/// Remove the resources (services, ports, shared memory) left by dead nodes of the stack,
/// e.g. after a SIGKILL. Nodes of other stacks are never touched (their own domain).
pub fn remove_stale_nodes(names: &StackNames) -> Result<StaleCleanup> {
    let mut report = StaleCleanup::default();
    Node::<ipc::Service>::list(&names.iceoryx_config(), |st| {
        if let NodeState::Dead(v) = st {
            let info = node_info(&v);
            match v.try_remove_stale_resources() {
                Ok(()) => report.removed.push(info),
                Err(source) => report.failed.push((info, CleanupFailure { source })),
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| TransportError::Nodes {
        stack: names.stack().into(),
        source: e,
    })?;
    Ok(report)
}
