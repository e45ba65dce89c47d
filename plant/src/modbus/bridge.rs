//! [`ModbusPlant`]: the hardware bridge behind [`PlantBackend`].
//!
//! Tick k, one batch within `timeout_ms` (see [`super::link`]):
//! 1. write u(k−1), clamped to [u_min, u_max] (a NaN is replaced by the last value), to the
//!    `u` register — the same value [`PlantBackend::command_ready`] already wrote when it
//!    was accepted, or the held value after a missed deadline;
//! 2. read the `y` registers and convert them to engineering units;
//! 3. write the heartbeat, +1 per tick (wrapping u16).
//!
//! y is `GOOD` when read, finite and inside `plant.x2_range`; else the measurement repeats
//! the last good y (before the first one, `plant.x0[1]`) with `BAD_READ` (not read: link
//! down, timeout, exception) or `OUT_OF_RANGE` (implausible). The bridge never returns an
//! error for a device fault: the loop goes on, the counters and the last error say what
//! happened, and the link reconnects by itself with backoff.

use std::time::{Duration, Instant};

use hil_common::histogram::LatencyHistogram;
use hil_common::modbus_map::ModbusSpec;
use hil_common::samples::quality;
use hil_common::scenario::Scenario;

use super::actuator::{Actuator, Prepared, Unrepresentable};
use super::backoff::Backoff;
use super::codec::decode;
use super::link::{Link, LinkEvent, Op, OpError};
use super::report::{BridgeCounters, ModbusReport};
use crate::backend::{Measurement, PlantBackend, PlantError};

/// Why a bridge could not be built.
#[derive(Debug, thiserror::Error)]
pub enum BridgeError {
    /// The scenario's plant is not `kind = "modbus"` with a `[plant.modbus]` table.
    #[error("the scenario's plant is not kind = \"modbus\" with a [plant.modbus] table")]
    NotModbus,
    /// The actuator limits admit no register value.
    #[error("plant.modbus: {0}")]
    Limits(#[from] Unrepresentable),
    /// The map is invalid (a bridge built from a spec that did not come through a scenario's
    /// or a map file's validation).
    #[error("{0}")]
    Invalid(#[from] hil_common::ConfigError),
    /// The I/O runtime could not start.
    #[error("cannot start the Modbus I/O runtime: {0}")]
    Runtime(#[from] std::io::Error),
}

/// Said once, to `plant.log`, when the map has no heartbeat register.
pub const NO_HEARTBEAT: &str = "the map has no heartbeat register: the device cannot notice a dead bridge (a killed or frozen plant leaves the last u on the actuator until the device's own timeout, if it has one)";

/// A plant made of real sensors and actuators on a Modbus TCP device.
#[derive(Debug)]
pub struct ModbusPlant {
    spec: ModbusSpec,
    ts: f64,
    y_range: [f64; 2],
    link: Link,
    actuator: Actuator,
    heartbeat: u16,
    last_good_y: f64,
    next_k: u64,
    /// The command `command_ready` prepared for tick k (k, f64 bits): not counted twice.
    announced: Option<(u64, u64)>,
    counters: BridgeCounters,
    round_trip: LatencyHistogram,
    command_write: LatencyHistogram,
    log: Vec<String>,
}

impl ModbusPlant {
    /// The bridge a validated scenario describes (`kind = "modbus"`). Nothing is connected
    /// yet: [`Self::connect`] tries once, and every tick retries while the link is down.
    pub fn from_scenario(sc: &Scenario) -> Result<Self, BridgeError> {
        let spec = sc.plant.modbus.clone().ok_or(BridgeError::NotModbus)?;
        Self::new(spec, sc.ts, sc.plant.x2_range, sc.plant.x0[1], sc.plant.u0)
    }

    /// A bridge for `spec`: period `ts` (s), plausible y in `y_range`, `y0` reported until
    /// the first good read, `u0` held if the first command is NaN. The spec is validated
    /// first (`plant.modbus`), so that no value of it can panic the bridge.
    pub fn new(
        spec: ModbusSpec,
        ts: f64,
        y_range: [f64; 2],
        y0: f64,
        u0: f64,
    ) -> Result<Self, BridgeError> {
        spec.validate("modbus map", "plant.modbus")?;
        let ms = |v: f64| Duration::from_secs_f64(v / 1e3);
        let link = Link::new(
            &spec.host,
            spec.port,
            spec.unit_id,
            ms(spec.timeout_ms),
            Backoff::new(ms(spec.backoff_initial_ms), ms(spec.backoff_max_ms)),
        )?;
        let actuator = Actuator::new(spec.u, spec.u_min, spec.u_max, u0)?;
        let log = match spec.heartbeat {
            Some(_) => Vec::new(),
            None => vec![NO_HEARTBEAT.to_string()],
        };
        Ok(Self {
            spec,
            ts,
            y_range,
            link,
            actuator,
            heartbeat: 0,
            last_good_y: y0,
            next_k: 0,
            announced: None,
            counters: BridgeCounters::default(),
            round_trip: LatencyHistogram::default(),
            command_write: LatencyHistogram::default(),
            log,
        })
    }

    /// Try to connect now (within the timeout); `Err` carries the reason, and the backoff
    /// then governs the next attempt.
    pub fn connect(&mut self) -> Result<(), String> {
        let r = self.link.connect();
        self.link.take_events();
        r
    }

    /// `host:port` of the device.
    pub fn device(&self) -> &str {
        self.link.addr()
    }

    /// The counters so far.
    pub fn counters(&self) -> &BridgeCounters {
        &self.counters
    }

    /// Round trips of the complete tick exchanges, ns.
    pub fn round_trip(&self) -> &LatencyHistogram {
        &self.round_trip
    }

    /// Connection events since the last call, as log lines.
    pub fn take_log(&mut self) -> Vec<String> {
        std::mem::take(&mut self.log)
    }

    /// Turn the link's events of tick `k` into log lines.
    fn collect_log(&mut self, k: u64) {
        let addr = self.link.addr().to_string();
        for e in self.link.take_events() {
            self.log.push(match e {
                LinkEvent::Connected { reconnect: false } => format!("modbus {addr}: connected"),
                LinkEvent::Connected { reconnect: true } => {
                    format!("modbus {addr}: reconnected at k = {k}")
                }
                LinkEvent::Lost(why) => format!("modbus {addr}: lost at k = {k}: {why}"),
                LinkEvent::ConnectFailed { error, retry_in } => format!(
                    "modbus {addr}: k = {k}: {error}; next attempt in {} ms",
                    retry_in.as_millis()
                ),
            });
        }
    }

    /// The exit report.
    pub fn report(&self) -> ModbusReport {
        ModbusReport::new(
            self.link.addr().to_string(),
            self.spec.unit_id,
            self.counters.clone(),
            self.link.counters(),
            &self.round_trip,
            &self.command_write,
        )
    }

    fn read_y(&self) -> Op {
        Op::Read {
            kind: self.spec.y.kind,
            address: self.spec.y.address,
            count: self.spec.y.data_type.words(),
        }
    }

    fn write_u(&self, p: &Prepared) -> Op {
        Op::Write {
            address: self.spec.u.address,
            words: p.encoded.words().to_vec(),
        }
    }

    /// Prepare command `u` for tick `k`, counting a clamp once per tick.
    fn prepare(&mut self, k: u64, u: f64) -> Prepared {
        let p = self.actuator.prepare(u);
        let key = (k, u.to_bits());
        if p.clamped && self.announced != Some(key) {
            self.counters.clamped_commands += 1;
        }
        self.announced = Some(key);
        p
    }

    fn error(&mut self, k: u64, what: &str, e: &OpError) {
        if matches!(e, OpError::Exception(_)) {
            self.counters.exceptions += 1;
        }
        self.counters.last_error = Some(format!("k = {k}: {what}: {e}"));
    }
}

impl PlantBackend for ModbusPlant {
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
        let mut ops = vec![self.write_u(&cmd), self.read_y()];
        if let Some(h) = self.spec.heartbeat {
            ops.push(Op::Write {
                address: h.address,
                words: vec![self.heartbeat],
            });
        }
        let t0 = Instant::now();
        let mut results = self.link.run(&ops).into_iter();
        let elapsed = t0.elapsed();
        self.collect_log(k);
        let (w, r) = (
            results.next().expect("one result per op"),
            results.next().expect("one result per op"),
        );
        // No heartbeat register: nothing to fail.
        let h = results.next().unwrap_or(Ok(Vec::new()));
        if w.is_ok() && r.is_ok() && h.is_ok() {
            self.round_trip
                .record(u64::try_from(elapsed.as_nanos()).unwrap_or(u64::MAX));
        }
        match &w {
            Ok(_) => self.actuator.acknowledged(cmd.encoded.value),
            Err(e) => {
                self.counters.failed_writes += 1;
                self.error(k, "write u", e);
            }
        }
        if let Err(e) = &h {
            self.counters.failed_writes += 1;
            self.error(k, "write heartbeat", e);
        }
        let mut q = quality::GOOD;
        match r {
            Ok(words) if words.len() >= usize::from(self.spec.y.data_type.words()) => {
                let y = decode(&self.spec.y, &words);
                if y.is_finite() && self.y_range[0] <= y && y <= self.y_range[1] {
                    self.last_good_y = y;
                    self.counters.good_reads += 1;
                } else {
                    q = quality::OUT_OF_RANGE;
                    self.counters.out_of_range_reads += 1;
                    self.counters.last_error = Some(format!(
                        "k = {k}: y = {y} outside the plausible range [{}, {}]",
                        self.y_range[0], self.y_range[1]
                    ));
                }
            }
            Ok(words) => {
                q = quality::BAD_READ;
                self.counters.failed_reads += 1;
                self.counters.last_error = Some(format!(
                    "k = {k}: read y: {} registers answered, {} expected",
                    words.len(),
                    self.spec.y.data_type.words()
                ));
            }
            Err(e) => {
                q = quality::BAD_READ;
                self.counters.failed_reads += 1;
                self.error(k, "read y", &e);
            }
        }
        let y = self.last_good_y;
        Ok(Measurement {
            k,
            y,
            u_applied: self.actuator.applied_or(cmd.encoded.value),
            x: [f64::NAN, y],
            disturbance: 0.0,
            noise: 0.0,
            quality: q,
        })
    }

    fn command_ready(&mut self, k: u64, u: f64) {
        let cmd = self.prepare(k + 1, u);
        let t0 = Instant::now();
        let result = self.link.run(&[self.write_u(&cmd)]).pop();
        let elapsed = t0.elapsed();
        self.collect_log(k);
        match result {
            Some(Ok(_)) => {
                self.command_write
                    .record(u64::try_from(elapsed.as_nanos()).unwrap_or(u64::MAX));
                self.actuator.acknowledged(cmd.encoded.value);
            }
            Some(Err(e)) => {
                self.counters.failed_writes += 1;
                self.error(k, "write u (on arrival)", &e);
            }
            None => unreachable!("one result per op"),
        }
    }

    fn period_s(&self) -> f64 {
        self.ts
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hil_common::modbus_map::{DataType, HeartbeatSpec, RegisterKind, SignalSpec, WordOrder};
    use std::net::TcpListener;

    fn spec(port: u16, timeout_ms: f64) -> ModbusSpec {
        let f32_at = |kind, address| SignalSpec {
            kind,
            address,
            data_type: DataType::F32,
            word_order: WordOrder::Big,
            scale: 1.0,
            offset: 0.0,
        };
        ModbusSpec {
            host: "127.0.0.1".into(),
            port,
            unit_id: 1,
            timeout_ms,
            backoff_initial_ms: 300.0,
            backoff_max_ms: 1000.0,
            u_min: -2.0,
            u_max: 8.0,
            y: f32_at(RegisterKind::Input, 0),
            u: f32_at(RegisterKind::Holding, 0),
            heartbeat: Some(HeartbeatSpec {
                kind: RegisterKind::Holding,
                address: 10,
            }),
        }
    }

    fn bridge(port: u16, timeout_ms: f64) -> ModbusPlant {
        ModbusPlant::new(spec(port, timeout_ms), 0.3, [-50.0, 50.0], 0.25, 0.0).unwrap()
    }

    #[test]
    fn a_map_without_a_heartbeat_writes_none_and_says_so_once() {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        let holder = std::thread::spawn(move || listener.accept().map(|(s, _)| s));
        let mut sp = spec(port, 20.0);
        sp.heartbeat = None;
        let mut b = ModbusPlant::new(sp, 0.3, [-50.0, 50.0], 0.25, 0.0).unwrap();
        b.tick(0, 0.5).unwrap();
        b.tick(1, 0.5).unwrap();
        let r = b.report();
        assert_eq!(r.counters.failed_writes, 2, "u only, two ticks");
        let log = b.take_log();
        assert_eq!(
            log.iter().filter(|l| l.as_str() == NO_HEARTBEAT).count(),
            1,
            "{log:?}"
        );
        drop(holder.join());
    }

    #[test]
    fn a_silent_device_costs_one_timeout_then_the_backoff_answers_at_once() {
        // Accepts connections and never answers.
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        let holder = std::thread::spawn(move || listener.accept().map(|(s, _)| s));
        let mut b = bridge(port, 20.0);
        let t0 = Instant::now();
        let m = b.tick(0, 0.5).unwrap();
        let first = t0.elapsed();
        // At least the timeout; the upper bounds only catch a wait gone wrong (a loaded
        // host may preempt the test): that the second tick made no attempt is shown by
        // the link's counters below.
        assert!(
            first >= Duration::from_millis(20) && first < Duration::from_secs(5),
            "{first:?}"
        );
        assert_eq!((m.quality, m.y, m.k), (quality::BAD_READ, 0.25, 0));
        let t1 = Instant::now();
        let m = b.tick(1, 0.5).unwrap();
        assert!(t1.elapsed() < Duration::from_secs(1), "{:?}", t1.elapsed());
        assert_eq!(m.quality, quality::BAD_READ);
        let r = b.report();
        assert_eq!((r.counters.failed_reads, r.counters.good_reads), (2, 0));
        assert_eq!(
            (r.link.timeouts, r.link.connects, r.link.connection_losses),
            (1, 1, 1)
        );
        assert_eq!(r.counters.failed_writes, 4, "u and heartbeat, two ticks");
        assert_eq!(r.round_trip_us.count, 0);
        assert!(
            r.counters
                .last_error
                .as_deref()
                .unwrap()
                .contains("not connected"),
            "{r:?}"
        );
        let log = b.take_log();
        assert!(log.iter().any(|l| l.contains("lost at k = 0")), "{log:?}");
        drop(holder.join());
    }

    #[test]
    fn a_refused_connection_is_a_bad_sample_not_an_error() {
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let mut b = bridge(port, 50.0);
        assert!(b.connect().unwrap_err().contains("cannot connect"));
        let m = b.tick(0, 1.0).unwrap();
        assert_eq!((m.quality, m.y), (quality::BAD_READ, 0.25));
        assert!(m.x[0].is_nan() && m.x[1] == 0.25);
        assert_eq!(b.report().link.failed_connects, 1);
        assert_eq!(
            b.tick(2, 1.0),
            Err(PlantError::OutOfOrder {
                expected: 1,
                got: 2
            })
        );
    }

    #[test]
    fn a_clamped_command_is_counted_once_per_tick() {
        let port = TcpListener::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let mut b = bridge(port, 50.0);
        b.tick(0, 0.0).unwrap();
        b.command_ready(0, f64::NAN);
        b.tick(1, f64::NAN).unwrap();
        assert_eq!(b.counters().clamped_commands, 1);
        b.command_ready(1, 1e9);
        b.tick(2, 1e9).unwrap();
        b.tick(3, -1e9).unwrap();
        assert_eq!(b.counters().clamped_commands, 3);
    }
}
