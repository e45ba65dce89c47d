//! [`ModbusPlant`]: the field plant over Modbus TCP ([`ModbusLink`]).
//!
//! Tick k is one batch of requests within `timeout_ms` (see [`super::link`]): write the `u`
//! registers (function 6 or 16), read the `y` registers (function 3 or 4), write the
//! heartbeat register; [`FieldPlant`] says what the tick makes of the answers.

use std::time::Duration;

use hil_common::modbus_map::{ModbusSpec, SignalSpec};
use hil_common::scenario::Scenario;

use super::codec::{Encoded, decode};
use super::link::{Link, Op, OpError};
use super::report::ModbusReport;
use crate::field::actuator::{Actuator, Unrepresentable};
use crate::field::backoff::Backoff;
use crate::field::{
    Exchange, FieldError, FieldLink, FieldPlant, LinkCounters, LinkEvent, Plausible, Reading,
};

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

/// A plant made of real sensors and actuators on a Modbus TCP device.
pub type ModbusPlant = FieldPlant<ModbusLink, SignalSpec>;

/// The register map over a [`Link`]: one tick is one batch.
#[derive(Debug)]
pub struct ModbusLink {
    spec: ModbusSpec,
    link: Link,
}

impl From<OpError> for FieldError {
    fn from(e: OpError) -> Self {
        match e {
            OpError::Exception(s) => FieldError::Refused(format!("device exception: {s}")),
            OpError::Unsupported(s) => FieldError::Malformed(format!("unsupported request: {s}")),
            OpError::Link(l) => FieldError::Link(l),
        }
    }
}

impl ModbusLink {
    fn write_op(&self, u: &Encoded) -> Op {
        Op::Write {
            address: self.spec.u.address,
            words: u.words().to_vec(),
        }
    }

    /// The map.
    pub fn spec(&self) -> &ModbusSpec {
        &self.spec
    }
}

impl FieldLink for ModbusLink {
    type Command = Encoded;

    fn protocol(&self) -> &'static str {
        "modbus"
    }

    fn endpoint(&self) -> &str {
        self.link.addr()
    }

    fn has_heartbeat(&self) -> bool {
        self.spec.heartbeat.is_some()
    }

    fn connect(&mut self) -> Result<(), String> {
        self.link.connect()
    }

    fn exchange(&mut self, u: &Encoded, heartbeat: u16) -> Exchange {
        let y = self.spec.y;
        let mut ops = vec![
            self.write_op(u),
            Op::Read {
                kind: y.kind,
                address: y.address,
                count: y.data_type.words(),
            },
        ];
        if let Some(h) = self.spec.heartbeat {
            ops.push(Op::Write {
                address: h.address,
                words: vec![heartbeat],
            });
        }
        let mut results = self.link.run(&ops).into_iter();
        let mut next = || results.next().expect("one result per op");
        let write_u = next().map(drop).map_err(FieldError::from);
        let read_y = next().map_err(FieldError::from).and_then(|words| {
            let want = usize::from(y.data_type.words());
            if words.len() >= want {
                Ok(Reading {
                    y: decode(&y, &words),
                    doubt: None,
                })
            } else {
                Err(FieldError::Malformed(format!(
                    "{} registers answered, {want} expected",
                    words.len()
                )))
            }
        });
        // No heartbeat register: nothing to fail.
        let heartbeat = results
            .next()
            .unwrap_or(Ok(Vec::new()))
            .map(drop)
            .map_err(FieldError::from);
        Exchange {
            write_u,
            read_y,
            heartbeat,
        }
    }

    fn write_u(&mut self, u: &Encoded) -> Result<(), FieldError> {
        let op = self.write_op(u);
        match self.link.run(&[op]).pop() {
            Some(r) => r.map(drop).map_err(FieldError::from),
            None => unreachable!("one result per op"),
        }
    }

    fn take_events(&mut self) -> Vec<LinkEvent> {
        self.link.take_events()
    }

    fn counters(&self) -> LinkCounters {
        self.link.counters()
    }
}

impl FieldPlant<ModbusLink, SignalSpec> {
    /// The bridge a validated scenario describes (`kind = "modbus"`). Nothing is connected
    /// yet: [`Self::connect`] tries once, and every tick retries while the link is down.
    pub fn from_scenario(sc: &Scenario) -> Result<Self, BridgeError> {
        let spec = sc.plant.modbus.clone().ok_or(BridgeError::NotModbus)?;
        Self::from_spec(spec, sc.ts, sc.plant.x2_range, sc.plant.x0[1], sc.plant.u0)
    }

    /// A bridge for `spec`: period `ts` (s), plausible y in `y_range`, `y0` reported until
    /// the first good read, `u0` held if the first command is NaN. The spec is validated
    /// first (`plant.modbus`), so that no value of it can panic the bridge.
    pub fn from_spec(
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
        Ok(Self::new(
            ModbusLink { spec, link },
            actuator,
            ts,
            Plausible { range: y_range, y0 },
        ))
    }

    /// The exit report.
    pub fn report(&self) -> ModbusReport {
        let l = self.link();
        ModbusReport::new(
            l.endpoint().to_string(),
            l.spec.unit_id,
            self.counters().clone(),
            l.counters(),
            self.round_trip(),
            self.command_write(),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PlantBackend;
    use crate::backend::PlantError;
    use crate::field::NO_HEARTBEAT;
    use hil_common::modbus_map::{DataType, HeartbeatSpec, RegisterKind, SignalSpec, WordOrder};
    use hil_common::samples::quality;
    use std::net::TcpListener;
    use std::time::Instant;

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
        ModbusPlant::from_spec(spec(port, timeout_ms), 0.3, [-50.0, 50.0], 0.25, 0.0).unwrap()
    }

    #[test]
    fn a_map_without_a_heartbeat_writes_none_and_says_so_once() {
        let listener = TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        let holder = std::thread::spawn(move || listener.accept().map(|(s, _)| s));
        let mut sp = spec(port, 20.0);
        sp.heartbeat = None;
        let mut b = ModbusPlant::from_spec(sp, 0.3, [-50.0, 50.0], 0.25, 0.0).unwrap();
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
