//! The iceoryx2 side of the monitor, through `hil_common::transport` only: subscribers of
//! the stack's `setpoint`, `sensor`, `command` and `stats` services, a waiter on the sensor
//! and command events, and the readiness mark `ready/monitor`.
//!
//! The monitor only subscribes: it never publishes or notifies, so it cannot slow the loop.
//! The sensor and command queues hold the scenario's stall tolerance at the run's period
//! (`hil_common::services::monitor_queue`, at least the services' default 4096 samples);
//! the monitor starts first and creates the services with them. With safe overflow a
//! monitor stopped for longer loses its oldest samples, which shows as sequence gaps
//! (counted and listed as ranges in the report), and never blocks a publisher.

use crate::pump::SampleSource;
use crate::record::{Record, Sample};
use hil_common::clock::now_ns;
use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use hil_common::services::{Depth, StackNames};
use hil_common::transport::{
    ReadyMark, Receiver, Sequenced, Transport, TransportError, Waiter, alive_nodes,
};
use std::time::{Duration, Instant};

/// Node name of the monitor in its stack.
pub const ROLE: &str = "monitor";

/// Shortest time between two wake-ups of the monitor: it takes the samples of a loop
/// faster than this in batches. Between two wake-ups its listeners stay notified, so the
/// plant and the controller skip the `sendto` of their notifications to it, and the
/// monitor writes its files once per batch instead of once per sample. What a killed
/// monitor had taken but not yet written is at most one batch, which the history a
/// restarted monitor takes covers (README, "Limits").
pub const BATCH: Duration = Duration::from_millis(100);

/// Every subscription of the monitor on one stack.
///
/// Field order is drop order: ports and the waiter go before the node.
#[derive(Debug)]
pub struct StackSource {
    _ready: ReadyMark,
    waiter: Waiter,
    setpoint: Receiver<Setpoint>,
    sensor: Receiver<SensorSample>,
    command: Receiver<ActuatorCommand>,
    stats: Receiver<Stats>,
    sensors: Vec<SensorSample>,
    commands: Vec<ActuatorCommand>,
    setpoints: Vec<Setpoint>,
    stats_buf: Vec<Stats>,
    names: StackNames,
    /// When the last wait ended (`None` before the first).
    woke: Option<Instant>,
    /// Shortest time between two wake-ups ([`batch_interval`]).
    batch: Duration,
    /// Sleep on the command event alone ([`wakes_on_commands_only`]).
    commands_only: bool,
    _transport: Transport,
}

/// Whether a monitor whose loop runs at the wall-clock `period` sleeps on the command event
/// alone: from a period of two batches on, where it takes no batches. Each command follows
/// its sensor sample, so one wake-up per tick records both; on the sensor event too it
/// would wake twice per tick, and the plant would send it a notification per sample. With
/// no command coming (a controller gone), the sensor samples are taken at the wait's
/// timeout, at the latest a second later.
pub fn wakes_on_commands_only(period: Option<Duration>) -> bool {
    period.is_some_and(|p| p >= 2 * BATCH)
}

impl StackSource {
    /// Open the monitor's node on stack `names` and subscribe to everything, with sensor
    /// and command queues and histories of `depth` (`services::monitor_queue` and
    /// `services::monitor_history`), and the last stats of each publisher; the loop runs at
    /// the wall-clock `period` (`None`: lockstep).
    ///
    /// Stats are subscribed last: the launcher takes the existence of `sensor`, `command`
    /// and `stats` as the monitor's readiness, so by then every subscriber is in place.
    pub fn open(
        names: &StackNames,
        depth: Depth,
        period: Option<Duration>,
    ) -> Result<Self, TransportError> {
        let transport = Transport::open(names, ROLE)?;
        let setpoint = transport.setpoint_receiver()?;
        let sensor = transport.sensor_receiver_queued(depth)?;
        let command = transport.command_receiver_queued(depth)?;
        let stats = transport.stats_receiver_with_history()?;
        let waiter = transport.waiter()?;
        let ready = transport.announce_ready()?;
        Ok(Self {
            _ready: ready,
            waiter,
            setpoint,
            sensor,
            command,
            stats,
            sensors: Vec::with_capacity(256),
            commands: Vec::with_capacity(256),
            setpoints: Vec::new(),
            stats_buf: Vec::new(),
            names: names.clone(),
            woke: None,
            batch: batch_interval(period, depth.queue),
            commands_only: wakes_on_commands_only(period),
            _transport: transport,
        })
    }
}

impl SampleSource for StackSource {
    type Error = TransportError;

    /// Sleep on the sensor and command events, or the command event alone at slow periods
    /// ([`wakes_on_commands_only`]; setpoints and stats carry no event; whatever has no
    /// event is drained on every wake-up, at the latest after `timeout`), at least
    /// [`BATCH`] after the last wake-up ([`batch_interval`]).
    fn wait(&mut self, timeout: Duration) -> Result<(), TransportError> {
        if let Some(rest) = self.woke.and_then(|t| self.batch.checked_sub(t.elapsed())) {
            std::thread::sleep(rest.min(timeout));
        }
        let sensor = if self.commands_only {
            None
        } else {
            self.sensor.listener()
        };
        let listeners: Vec<_> = [sensor, self.command.listener()]
            .into_iter()
            .flatten()
            .collect();
        // Events, timeout and a signal all lead to a drain; the pump checks the stop flag.
        self.waiter.wait(&listeners, timeout)?;
        self.woke = Some(Instant::now());
        Ok(())
    }

    /// Take every queued sample; each service's batch is stamped with the time it was taken.
    fn drain(&mut self, out: &mut Vec<Record>) -> Result<(), TransportError> {
        fn take<T: Sequenced>(
            rx: &Receiver<T>,
            buf: &mut Vec<T>,
            out: &mut Vec<Record>,
            wrap: fn(T) -> Sample,
        ) -> Result<(), TransportError> {
            buf.clear();
            if rx.drain_into(buf)? > 0 {
                let t_recv_ns = now_ns();
                out.extend(buf.iter().map(|&v| Record {
                    t_recv_ns,
                    sample: wrap(v),
                }));
            }
            Ok(())
        }
        take(&self.sensor, &mut self.sensors, out, Sample::Sensor)?;
        take(&self.command, &mut self.commands, out, Sample::Command)?;
        take(&self.setpoint, &mut self.setpoints, out, Sample::Setpoint)?;
        take(&self.stats, &mut self.stats_buf, out, Sample::Stats)?;
        Ok(())
    }

    /// A live node of the loop other than this monitor: plant, controller, or a bridge
    /// (which stands for the processes on the other hosts). `None` if the nodes cannot be
    /// listed.
    fn loop_present(&mut self) -> Option<bool> {
        let nodes = alive_nodes(&self.names).ok()?;
        Some(nodes.iter().any(|n| n.is_loop() && n.name != ROLE))
    }
}

/// The shortest time between two wake-ups of a monitor whose loop runs at the wall-clock
/// `period` with sensor and command queues of `queue` samples: [`BATCH`], but no longer
/// than an eighth of the queue takes to fill (51 ms at the fastest period, 0.1 ms, and the
/// smallest queue). None in lockstep, where the loop runs as fast as the host lets it
/// (tens of thousands of ticks a second): that monitor wakes on every notification. None
/// either from a period of two batches on: a batch would not gather two ticks there, only
/// add a wake-up (at 0.3 s, waking on the sensor sample and on its command is two per tick;
/// sleeping a batch after each wake-up was three).
pub fn batch_interval(period: Option<Duration>, queue: usize) -> Duration {
    period.map_or(Duration::ZERO, |p| {
        if p >= 2 * BATCH {
            return Duration::ZERO;
        }
        BATCH.min(p.saturating_mul(u32::try_from(queue / 8).unwrap_or(u32::MAX)))
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use hil_common::samples::{sensor_flags, stats_source};
    use hil_common::transport::remove_domain;

    #[test]
    fn the_batch_interval_fits_the_queue_and_lockstep_has_none() {
        let ms = Duration::from_millis;
        assert_eq!(batch_interval(None, 4096), Duration::ZERO);
        assert_eq!(batch_interval(Some(ms(300)), 4096), Duration::ZERO);
        assert_eq!(batch_interval(Some(ms(200)), 4096), Duration::ZERO);
        assert_eq!(batch_interval(Some(ms(199)), 4096), BATCH);
        assert!(wakes_on_commands_only(Some(ms(300))));
        assert!(wakes_on_commands_only(Some(ms(200))));
        assert!(!wakes_on_commands_only(Some(ms(199))));
        assert!(!wakes_on_commands_only(None), "lockstep");
        assert_eq!(batch_interval(Some(ms(1)), 4096), BATCH);
        assert_eq!(
            batch_interval(Some(Duration::from_micros(100)), 4096),
            ms(51) + Duration::from_micros(200)
        );
    }

    #[test]
    fn the_loop_is_present_while_a_node_of_it_other_than_the_monitor_lives() {
        let names = StackNames::new(&format!("m{}_loop", std::process::id())).unwrap();
        {
            let mut src = StackSource::open(
                &names,
                Depth {
                    queue: 4096,
                    history: 16,
                },
                Some(BATCH),
            )
            .unwrap();
            assert_eq!(src.loop_present(), Some(false), "the monitor alone");
            let tool = Transport::open(&names, "top-1").unwrap();
            assert_eq!(src.loop_present(), Some(false), "a watcher is not the loop");
            for role in ["plant", "controller", "bridge"] {
                let peer = Transport::open(&names, role).unwrap();
                assert_eq!(src.loop_present(), Some(true), "{role}");
                drop(peer);
                assert_eq!(src.loop_present(), Some(false), "{role} gone");
            }
            drop(tool);
        }
        remove_domain(&names);
    }

    #[test]
    fn every_service_reaches_the_monitor_in_order() {
        let names = StackNames::new(&format!("m{}_src", std::process::id())).unwrap();
        {
            let mut src = StackSource::open(
                &names,
                Depth {
                    queue: 4096,
                    history: 16,
                },
                Some(BATCH),
            )
            .unwrap();
            let peer = Transport::open(&names, "plant").unwrap();
            let mut sensor = peer.sensor_sender().unwrap();
            let mut command = peer.command_sender().unwrap();
            let mut stats = peer.stats_sender().unwrap();
            let mut setpoint = peer.setpoint_sender().unwrap();
            for k in 0..3 {
                let flags = if k == 2 { sensor_flags::END_OF_RUN } else { 0 };
                sensor
                    .send(SensorSample {
                        k,
                        t_pub_ns: now_ns(),
                        flags,
                        ..Default::default()
                    })
                    .unwrap();
                command
                    .send(ActuatorCommand {
                        k,
                        u: k as f64,
                        ..Default::default()
                    })
                    .unwrap();
            }
            stats
                .send(Stats {
                    source: stats_source::PLANT,
                    final_sample: 1,
                    ..Default::default()
                })
                .unwrap();
            setpoint
                .send(Setpoint {
                    value: 3.0,
                    ..Default::default()
                })
                .unwrap();

            let t0 = now_ns();
            src.wait(Duration::from_secs(1)).unwrap();
            let mut out = Vec::new();
            src.drain(&mut out).unwrap();
            let sensors: Vec<u64> = out
                .iter()
                .filter_map(|r| match r.sample {
                    Sample::Sensor(s) => Some(s.seq),
                    _ => None,
                })
                .collect();
            let commands: Vec<f64> = out
                .iter()
                .filter_map(|r| match r.sample {
                    Sample::Command(c) => Some(c.u),
                    _ => None,
                })
                .collect();
            assert_eq!(sensors, vec![0, 1, 2]);
            assert_eq!(commands, vec![0.0, 1.0, 2.0]);
            assert!(
                out.iter()
                    .any(|r| matches!(r.sample, Sample::Stats(s) if s.final_sample == 1))
            );
            assert!(
                out.iter()
                    .any(|r| matches!(r.sample, Sample::Setpoint(s) if s.value == 3.0))
            );
            assert_eq!(out.len(), 8);
            assert!(out.iter().all(|r| r.t_recv_ns >= t0));
            // Everything was taken: a second drain is empty, and the wait sleeps to its timeout.
            out.clear();
            src.drain(&mut out).unwrap();
            assert!(out.is_empty());
            let before = now_ns();
            src.wait(Duration::from_millis(20)).unwrap();
            assert!(now_ns() - before >= 15_000_000);
        }
        remove_domain(&names);
    }
}
