//! [`FieldPlant`]: a [`PlantBackend`] whose sensor and actuator are on a device, whatever the
//! protocol ([`FieldLink`]).
//!
//! Tick k, one exchange within the link's timeout:
//! 1. write u(k−1), clamped to [u_min, u_max] (a NaN is replaced by the last value) — the
//!    same value [`PlantBackend::command_ready`] already wrote when it was accepted, or the
//!    held value after a missed deadline;
//! 2. read y in engineering units;
//! 3. write the heartbeat, +1 per tick (wrapping u16), when the device has one.
//!
//! y is `GOOD` when read, vouched for by the device, finite and inside `plant.x2_range`; else
//! the measurement repeats the last good y (before the first one, `plant.x0[1]`) with
//! `BAD_READ` (not read: link down, timeout, refusal; or read with a Bad or Uncertain status,
//! or too old) or `OUT_OF_RANGE` (implausible). The plant never returns an error for a
//! device fault: the loop goes on, the counters and the last error say what happened, and
//! the link reconnects by itself with backoff.

use std::time::Instant;

use hil_common::histogram::LatencyHistogram;
use hil_common::samples::quality;

use super::actuator::{Actuator, Encoding, Prepared};
use super::counters::FieldCounters;
use super::link::{FieldError, FieldLink, LinkEvent};
use crate::backend::{Measurement, PlantBackend, PlantError};

/// Said once, to `plant.log`, when the device has no heartbeat.
pub const NO_HEARTBEAT: &str = "the map has no heartbeat register: the device cannot notice a dead bridge (a killed or frozen plant leaves the last u on the actuator until the device's own timeout, if it has one)";

/// The plausible range of y and its value before the first good read.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plausible {
    /// Plausible y (`plant.x2_range`), engineering units.
    pub range: [f64; 2],
    /// Reported until the first good read (`plant.x0[1]`).
    pub y0: f64,
}

/// A plant made of real sensors and actuators behind a [`FieldLink`].
#[derive(Debug)]
pub struct FieldPlant<L, E> {
    link: L,
    actuator: Actuator<E>,
    ts: f64,
    y: Plausible,
    heartbeat: u16,
    last_good_y: f64,
    next_k: u64,
    /// The command `command_ready` prepared for tick k (k, f64 bits): not counted twice.
    announced: Option<(u64, u64)>,
    counters: FieldCounters,
    round_trip: LatencyHistogram,
    command_write: LatencyHistogram,
    log: Vec<String>,
}

impl<L, E> FieldPlant<L, E>
where
    L: FieldLink,
    E: Encoding<Encoded = L::Command>,
{
    /// A plant over `link`, sampled every `ts` seconds, writing through `actuator`. Nothing
    /// is connected yet: [`Self::connect`] tries once, and every tick retries while the
    /// link is down.
    pub fn new(link: L, actuator: Actuator<E>, ts: f64, y: Plausible) -> Self {
        let log = if link.has_heartbeat() {
            Vec::new()
        } else {
            vec![NO_HEARTBEAT.to_string()]
        };
        Self {
            link,
            actuator,
            ts,
            y,
            heartbeat: 0,
            last_good_y: y.y0,
            next_k: 0,
            announced: None,
            counters: FieldCounters::default(),
            round_trip: LatencyHistogram::default(),
            command_write: LatencyHistogram::default(),
            log,
        }
    }

    /// Try to connect now (within the timeout); `Err` carries the reason, and the backoff
    /// then governs the next attempt.
    pub fn connect(&mut self) -> Result<(), String> {
        let r = self.link.connect();
        self.link.take_events();
        r
    }

    /// Where the device is (`host:port`, an endpoint URL).
    pub fn device(&self) -> &str {
        self.link.endpoint()
    }

    /// The link.
    pub fn link(&self) -> &L {
        &self.link
    }

    /// The link, to connect it in its own way before the run.
    pub fn link_mut(&mut self) -> &mut L {
        &mut self.link
    }

    /// The counters so far.
    pub fn counters(&self) -> &FieldCounters {
        &self.counters
    }

    /// Round trips of the complete tick exchanges, ns.
    pub fn round_trip(&self) -> &LatencyHistogram {
        &self.round_trip
    }

    /// Early command writes (as soon as a command is accepted), ns.
    pub fn command_write(&self) -> &LatencyHistogram {
        &self.command_write
    }

    /// Connection events since the last call, as log lines.
    pub fn take_log(&mut self) -> Vec<String> {
        std::mem::take(&mut self.log)
    }

    /// Turn the link's events of tick `k` into log lines.
    fn collect_log(&mut self, k: u64) {
        let at = format!("{} {}", self.link.protocol(), self.link.endpoint());
        for e in self.link.take_events() {
            self.log.push(match e {
                LinkEvent::Connected { reconnect: false } => format!("{at}: connected"),
                LinkEvent::Connected { reconnect: true } => {
                    format!("{at}: reconnected at k = {k}")
                }
                LinkEvent::Lost(why) => format!("{at}: lost at k = {k}: {why}"),
                LinkEvent::ConnectFailed { error, retry_in } => format!(
                    "{at}: k = {k}: {error}; next attempt in {} ms",
                    retry_in.as_millis()
                ),
            });
        }
    }

    /// Prepare command `u` for tick `k`, counting a clamp once per tick.
    fn prepare(&mut self, k: u64, u: f64) -> Prepared<E::Encoded> {
        let p = self.actuator.prepare(u);
        let key = (k, u.to_bits());
        if p.clamped && self.announced != Some(key) {
            self.counters.clamped_commands += 1;
        }
        self.announced = Some(key);
        p
    }

    fn error(&mut self, k: u64, what: &str, e: &FieldError) {
        if matches!(e, FieldError::Refused(_)) {
            self.counters.exceptions += 1;
        }
        self.counters.last_error = Some(format!("k = {k}: {what}: {e}"));
    }

    /// The quality of y as read at tick `k` (counted), and the last good y updated.
    fn judge(&mut self, k: u64, read: Result<super::link::Reading, FieldError>) -> u32 {
        match read {
            Ok(r) => match r.doubt {
                Some(why) => {
                    self.counters.doubtful_reads += 1;
                    self.counters.last_error = Some(format!("k = {k}: read y: {why}"));
                    quality::BAD_READ
                }
                None if r.y.is_finite() && self.y.range[0] <= r.y && r.y <= self.y.range[1] => {
                    self.last_good_y = r.y;
                    self.counters.good_reads += 1;
                    quality::GOOD
                }
                None => {
                    self.counters.out_of_range_reads += 1;
                    self.counters.last_error = Some(format!(
                        "k = {k}: y = {} outside the plausible range [{}, {}]",
                        r.y, self.y.range[0], self.y.range[1]
                    ));
                    quality::OUT_OF_RANGE
                }
            },
            Err(e) => {
                self.counters.failed_reads += 1;
                self.error(k, "read y", &e);
                quality::BAD_READ
            }
        }
    }
}

impl<L, E> PlantBackend for FieldPlant<L, E>
where
    L: FieldLink,
    E: Encoding<Encoded = L::Command>,
{
    fn tick(&mut self, k: u64, u_prev: f64) -> Result<Measurement, PlantError> {
        if k != self.next_k {
            return Err(PlantError::OutOfOrder {
                expected: self.next_k,
                got: k,
            });
        }
        self.next_k = k + 1;
        self.counters.ticks += 1;
        let cmd = self.prepare(k, u_prev);
        self.heartbeat = self.heartbeat.wrapping_add(1);
        let t0 = Instant::now();
        let x = self.link.exchange(&cmd.encoded, self.heartbeat);
        let elapsed = t0.elapsed();
        self.collect_log(k);
        if x.complete() {
            self.round_trip
                .record(u64::try_from(elapsed.as_nanos()).unwrap_or(u64::MAX));
        }
        match &x.write_u {
            Ok(()) => self.actuator.acknowledged(cmd.value),
            Err(e) => {
                self.counters.failed_writes += 1;
                self.error(k, "write u", e);
            }
        }
        if let Err(e) = &x.heartbeat {
            self.counters.failed_writes += 1;
            self.error(k, "write heartbeat", e);
        }
        let q = self.judge(k, x.read_y);
        let y = self.last_good_y;
        Ok(Measurement {
            k,
            y,
            u_applied: self.actuator.applied_or(cmd.value),
            x: [f64::NAN, y],
            disturbance: 0.0,
            noise: 0.0,
            quality: q,
        })
    }

    fn command_ready(&mut self, k: u64, u: f64) {
        let cmd = self.prepare(k + 1, u);
        let t0 = Instant::now();
        let result = self.link.write_u(&cmd.encoded);
        let elapsed = t0.elapsed();
        self.collect_log(k);
        match result {
            Ok(()) => {
                self.command_write
                    .record(u64::try_from(elapsed.as_nanos()).unwrap_or(u64::MAX));
                self.actuator.acknowledged(cmd.value);
            }
            Err(e) => {
                self.counters.failed_writes += 1;
                self.error(k, "write u (on arrival)", &e);
            }
        }
    }

    fn period_s(&self) -> f64 {
        self.ts
    }
}
