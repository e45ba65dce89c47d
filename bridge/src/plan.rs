//! Which of the stack's services a bridge sends to the other hosts and which it receives,
//! from where the three processes run.
//!
//! A service goes out from the host of its publisher to the hosts of its subscribers, and
//! comes in the other way; on one host a service is either sent or received, never both, so
//! a bridge never sends back what it received. `stats` is the one service published on two
//! hosts (plant and controller): each bridge sends the stats of its own processes only
//! (the `source` field), and receives the others'.
//!
//! | service | publisher | subscribers | sent by the host of | received by the host of |
//! |---|---|---|---|---|
//! | `sensor` | plant | controller, monitor | the plant | the controller, the monitor |
//! | `command` | controller | plant, monitor | the controller | the plant, the monitor |
//! | `setpoint` | `hil setpoint`, `hil top` (any host) | controller, monitor | every other host | the controller |
//! | `stats` | plant, controller | monitor | the plant, the controller | the monitor |

use hil_common::launchfile::Role;

use crate::bridge_to_bridge::Kind;

/// Where the three processes are, seen from one host.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Placement {
    here: [bool; 3],
}

impl Placement {
    /// `here` are the roles on this host; the others run elsewhere.
    pub fn new(here: &[Role]) -> Self {
        let mut h = [false; 3];
        for r in here {
            h[index(*r)] = true;
        }
        Self { here: h }
    }

    /// `role` runs on this host.
    pub fn is_here(&self, role: Role) -> bool {
        self.here[index(role)]
    }

    /// `role` runs on another host.
    pub fn is_remote(&self, role: Role) -> bool {
        !self.is_here(role)
    }

    /// The roles on this host, in start order.
    pub fn here(&self) -> Vec<Role> {
        Role::ALL.into_iter().filter(|r| self.is_here(*r)).collect()
    }

    /// The roles on other hosts, in start order.
    pub fn remote(&self) -> Vec<Role> {
        Role::ALL
            .into_iter()
            .filter(|r| self.is_remote(*r))
            .collect()
    }

    /// What this host's bridge sends and receives (see the module docs).
    pub fn plan(&self) -> Plan {
        use Role::{Controller as C, Monitor as M, Plant as P};
        let here = |r: Role| self.is_here(r);
        let remote = |r: Role| self.is_remote(r);
        let split = self.here != [true; 3];
        let mut send = Vec::new();
        let mut receive = Vec::new();
        // A service goes out where its publisher is and a subscriber is not, and comes in
        // where a subscriber is and its publisher is not.
        if here(P) && (remote(C) || remote(M)) {
            send.push(Kind::Sensor);
        }
        if remote(P) && (here(C) || here(M)) {
            receive.push(Kind::Sensor);
        }
        if here(C) && (remote(P) || remote(M)) {
            send.push(Kind::Command);
        }
        if remote(C) && (here(P) || here(M)) {
            receive.push(Kind::Command);
        }
        // Setpoints are typed on any host: sent from every host but the controller's and
        // received there (one typed on the controller's host stays on it).
        if split && remote(C) {
            send.push(Kind::Setpoint);
        }
        if split && here(C) {
            receive.push(Kind::Setpoint);
        }
        if (here(P) || here(C)) && remote(M) {
            send.push(Kind::Stats);
        }
        if (remote(P) || remote(C)) && here(M) {
            receive.push(Kind::Stats);
        }
        let stats_sources = [P, C].into_iter().filter(|r| here(*r)).collect();
        Plan {
            send,
            receive,
            stats_sources,
        }
    }
}

fn index(r: Role) -> usize {
    match r {
        Role::Monitor => 0,
        Role::Controller => 1,
        Role::Plant => 2,
    }
}

/// The services one bridge forwards, in each direction.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Plan {
    /// Taken from local shared memory and sent over Zenoh.
    pub send: Vec<Kind>,
    /// Received over Zenoh and published locally.
    pub receive: Vec<Kind>,
    /// The processes whose `stats` this host sends (plant, controller).
    pub stats_sources: Vec<Role>,
}

impl Plan {
    /// Sends `kind`.
    pub fn sends(&self, kind: Kind) -> bool {
        self.send.contains(&kind)
    }
    /// Receives `kind`.
    pub fn receives(&self, kind: Kind) -> bool {
        self.receive.contains(&kind)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use Kind::*;
    use Role::{Controller, Monitor, Plant};

    #[test]
    fn the_plant_host_sends_sensor_and_stats_and_receives_commands() {
        let p = Placement::new(&[Plant, Monitor]).plan();
        assert_eq!(p.send, vec![Sensor, Setpoint]);
        assert_eq!(p.receive, vec![Command, Stats]);
        let p = Placement::new(&[Plant]).plan();
        assert_eq!(p.send, vec![Sensor, Setpoint, Stats]);
        assert_eq!(p.receive, vec![Command]);
        assert_eq!(p.stats_sources, vec![Plant]);
    }

    #[test]
    fn the_controller_host_sends_commands_and_receives_sensor_and_setpoints() {
        let p = Placement::new(&[Controller]).plan();
        assert_eq!(p.send, vec![Command, Stats]);
        assert_eq!(p.receive, vec![Sensor, Setpoint]);
        assert_eq!(p.stats_sources, vec![Controller]);
    }

    #[test]
    fn a_monitor_alone_receives_everything_and_sends_only_setpoints() {
        let p = Placement::new(&[Monitor]).plan();
        assert_eq!(p.send, vec![Setpoint]);
        assert_eq!(p.receive, vec![Sensor, Command, Stats]);
        assert!(p.stats_sources.is_empty());
    }

    #[test]
    fn no_service_goes_both_ways_on_one_host() {
        for mask in 0u8..8 {
            let here: Vec<Role> = Role::ALL
                .into_iter()
                .enumerate()
                .filter(|(i, _)| mask & (1 << i) != 0)
                .map(|(_, r)| r)
                .collect();
            let p = Placement::new(&here).plan();
            for k in &p.send {
                // Stats is split by source instead.
                assert!(*k == Stats || !p.receives(*k), "{here:?}: {k:?} both ways");
            }
            if here.len() == 3 {
                assert!(p.send.is_empty() && p.receive.is_empty(), "{p:?}");
            }
        }
    }
}
