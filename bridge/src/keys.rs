//! The Zenoh key expressions of one stack. Every key starts with the stack's own
//! `hil/<stack>/`, the same prefix as its iceoryx2 service names, so two stacks on one
//! Zenoh network never see each other's samples.
//!
//! | key | what | declared by |
//! |---|---|---|
//! | `hil/<stack>/sensor`, `…/command`, `…/setpoint` | samples ([`crate::bridge_to_bridge`]) | publisher: the sending bridge; subscriber: the receiving one |
//! | `hil/<stack>/stats/plant`, `…/stats/controller` | stats, one key per source | as above |
//! | `hil/<stack>/clock/<host>` | the clock exchange ([`crate::clock`]) | queryable: each bridge |
//! | `hil/<stack>/bridge/<host>` | liveliness: the bridge of `<host>` is up | token: each bridge |
//! | `hil/<stack>/ready/<role>` | liveliness: `<role>` is ready on its host | token: the bridge of that host |

use hil_common::launchfile::Role;

use crate::bridge_to_bridge::Kind;

/// The keys of stack `stack`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Keys {
    stack: String,
}

impl Keys {
    /// Keys of `stack` (a validated stack name, without the host).
    pub fn new(stack: &str) -> Self {
        Self {
            stack: stack.into(),
        }
    }

    /// The key of a sample kind; stats by their source.
    pub fn samples(&self, kind: Kind, stats_source: Option<Role>) -> String {
        let s = &self.stack;
        match (kind, stats_source) {
            (Kind::Sensor, _) => format!("hil/{s}/sensor"),
            (Kind::Command, _) => format!("hil/{s}/command"),
            (Kind::Setpoint, _) => format!("hil/{s}/setpoint"),
            (Kind::Stats, Some(r)) => format!("hil/{s}/stats/{}", r.as_str()),
            (Kind::Stats, None) => format!("hil/{s}/stats/*"),
        }
    }

    /// The clock queryable of `host`.
    pub fn clock(&self, host: &str) -> String {
        format!("hil/{}/clock/{host}", self.stack)
    }

    /// The liveliness token of `host`'s bridge (`*` for every host).
    pub fn bridge(&self, host: &str) -> String {
        format!("hil/{}/bridge/{host}", self.stack)
    }

    /// The liveliness token of `role`'s readiness.
    pub fn ready(&self, role: Role) -> String {
        format!("hil/{}/ready/{}", self.stack, role.as_str())
    }

    /// Every readiness token of the stack.
    pub fn ready_all(&self) -> String {
        format!("hil/{}/ready/*", self.stack)
    }

    /// The last chunk of a key (`hil/s/bridge/sim-pc` → `sim-pc`).
    pub fn last(key: &str) -> &str {
        key.rsplit('/').next().unwrap_or(key)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_share_the_stacks_service_prefix() {
        let k = Keys::new("rig1");
        assert_eq!(k.samples(Kind::Sensor, None), "hil/rig1/sensor");
        assert_eq!(
            k.samples(Kind::Stats, Some(Role::Plant)),
            "hil/rig1/stats/plant"
        );
        assert_eq!(k.samples(Kind::Stats, None), "hil/rig1/stats/*");
        assert_eq!(k.clock("sim-pc"), "hil/rig1/clock/sim-pc");
        assert_eq!(k.ready(Role::Monitor), "hil/rig1/ready/monitor");
        assert_eq!(Keys::last(&k.bridge("target")), "target");
    }
}
