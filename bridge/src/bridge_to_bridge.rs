//! The message one bridge sends another over Zenoh: one sample of the stack in an
//! [`Envelope`] that says which host sent it and when.
//!
//! The sample travels as it was published on its origin host (sequence number and every
//! timestamp unchanged, in the origin host's CLOCK_MONOTONIC); the envelope adds the time
//! the origin bridge took it from shared memory and handed it to Zenoh (`t_export_ns`, same
//! clock) and how long it had waited in shared memory before that (`shm_hop_ns`).
//!
//! Nothing that arrives is trusted: [`decode`] refuses a payload longer than
//! [`MAX_PAYLOAD`] before reading it, a payload that does not decode to exactly one
//! envelope of this [`WIRE_VERSION`], and a sample of another kind than the key expression
//! it came on carries ([`DecodeError`]). Bincode 2, standard configuration with a byte limit.

use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats};
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Version of the envelope layout; a bridge refuses envelopes of another version.
pub const WIRE_VERSION: u16 = 1;

/// Longest payload a bridge reads, bytes (the largest envelope, a `Stats`, is ~230 B).
pub const MAX_PAYLOAD: usize = 512;

/// Longest host name in an envelope, bytes (host names follow the stack-name rules).
pub const MAX_HOST_LEN: usize = hil_common::services::MAX_STACK_NAME_LEN;

/// What kind of sample a key expression carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Kind {
    /// `SensorSample` (plant → controller, monitor).
    Sensor,
    /// `ActuatorCommand` (controller → plant, monitor).
    Command,
    /// `Setpoint` (any host → controller).
    Setpoint,
    /// `Stats` (plant, controller → monitor).
    Stats,
}

/// One sample of the stack.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum Body {
    /// A sensor sample.
    Sensor(SensorSample),
    /// A command.
    Command(ActuatorCommand),
    /// A setpoint.
    Setpoint(Setpoint),
    /// Statistics of plant or controller.
    Stats(Stats),
}

impl Body {
    /// The kind of sample.
    pub fn kind(&self) -> Kind {
        match self {
            Body::Sensor(_) => Kind::Sensor,
            Body::Command(_) => Kind::Command,
            Body::Setpoint(_) => Kind::Setpoint,
            Body::Stats(_) => Kind::Stats,
        }
    }

    /// The time the sample was published on its origin host (origin clock, ns): a sensor
    /// sample's `t_pub_ns`, a command's `t_send_ns`, a setpoint's or stats' `t_ns`.
    pub fn t_published_ns(&self) -> u64 {
        match self {
            Body::Sensor(s) => s.t_pub_ns,
            Body::Command(c) => c.t_send_ns,
            Body::Setpoint(s) => s.t_ns,
            Body::Stats(s) => s.t_ns,
        }
    }
}

/// A sample on its way between two hosts.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Envelope {
    /// [`WIRE_VERSION`].
    pub version: u16,
    /// The host whose bridge sent it.
    pub origin: String,
    /// When the origin bridge handed it to Zenoh, origin CLOCK_MONOTONIC, ns.
    pub t_export_ns: u64,
    /// How long it was in the origin host's shared memory before that, ns
    /// (`t_export_ns − published`; 0 if the clock went backwards).
    pub shm_hop_ns: u64,
    /// The sample.
    pub body: Body,
}

impl Envelope {
    /// Wrap `body` sent by `origin` at `t_export_ns`.
    pub fn new(origin: &str, t_export_ns: u64, body: Body) -> Self {
        Self {
            version: WIRE_VERSION,
            origin: origin.into(),
            t_export_ns,
            shm_hop_ns: t_export_ns.saturating_sub(body.t_published_ns()),
            body,
        }
    }
}

/// Why an arrived payload was dropped (each cause is counted by the importing bridge).
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum DecodeError {
    /// Longer than [`MAX_PAYLOAD`].
    #[error("payload of {len} bytes; at most {MAX_PAYLOAD} are accepted")]
    Oversized {
        /// Its length, bytes.
        len: usize,
    },
    /// Not one envelope (bad bytes, cut short, or bytes left after it).
    #[error("payload of {len} bytes is not an envelope: {why}")]
    Malformed {
        /// Its length, bytes.
        len: usize,
        /// What the decoder said.
        why: String,
    },
    /// An envelope of another layout version.
    #[error("envelope version {got}; this bridge reads version {WIRE_VERSION}")]
    Version {
        /// The version it carried.
        got: u16,
    },
    /// A sample of another kind than its key expression carries.
    #[error("a {got:?} sample on the key expression of {expected:?} samples")]
    WrongKind {
        /// The kind of the key expression.
        expected: Kind,
        /// The kind it carried.
        got: Kind,
    },
    /// An origin host name that is empty, too long or not `[A-Za-z0-9_-]`.
    #[error("origin host `{0}` is not a valid host name")]
    BadOrigin(String),
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard().with_limit::<MAX_PAYLOAD>()
}

/// The bytes of `env` on the wire.
pub fn encode(env: &Envelope) -> Vec<u8> {
    bincode::serde::encode_to_vec(env, config()).expect("an envelope always encodes")
}

/// The envelope in `payload`, which arrived on the key expression of `expected` samples.
pub fn decode(payload: &[u8], expected: Kind) -> Result<Envelope, DecodeError> {
    let len = payload.len();
    if len > MAX_PAYLOAD {
        return Err(DecodeError::Oversized { len });
    }
    let (env, used): (Envelope, usize) = bincode::serde::decode_from_slice(payload, config())
        .map_err(|e| DecodeError::Malformed {
            len,
            why: e.to_string(),
        })?;
    if used != len {
        return Err(DecodeError::Malformed {
            len,
            why: format!("{} bytes after the envelope", len - used),
        });
    }
    if env.version != WIRE_VERSION {
        return Err(DecodeError::Version { got: env.version });
    }
    if env.origin.len() > MAX_HOST_LEN
        || hil_common::services::validate_stack_name(&env.origin).is_err()
    {
        return Err(DecodeError::BadOrigin(
            env.origin.chars().take(MAX_HOST_LEN).collect(),
        ));
    }
    let got = env.body.kind();
    if got != expected {
        return Err(DecodeError::WrongKind { expected, got });
    }
    Ok(env)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sensor() -> Body {
        Body::Sensor(SensorSample {
            seq: 7,
            k: 7,
            t_pub_ns: 1_000,
            y: 1.5,
            ..Default::default()
        })
    }

    #[test]
    fn an_envelope_comes_back_field_by_field() {
        let e = Envelope::new("sim-pc", 1_250, sensor());
        assert_eq!(e.shm_hop_ns, 250);
        assert_eq!(decode(&encode(&e), Kind::Sensor), Ok(e));
        let stats = Envelope::new("target", 9, Body::Stats(Stats::default()));
        let bytes = encode(&stats);
        assert!(bytes.len() < MAX_PAYLOAD, "{}", bytes.len());
        assert_eq!(decode(&bytes, Kind::Stats), Ok(stats));
    }

    #[test]
    fn what_is_not_one_envelope_of_the_right_kind_is_refused_with_its_cause() {
        let good = encode(&Envelope::new("sim-pc", 1_250, sensor()));
        assert!(matches!(
            decode(&vec![0u8; MAX_PAYLOAD + 1], Kind::Sensor),
            Err(DecodeError::Oversized { len: 513 })
        ));
        assert!(matches!(
            decode(&good[..good.len() - 3], Kind::Sensor),
            Err(DecodeError::Malformed { .. })
        ));
        let mut long = good.clone();
        long.push(0);
        let e = decode(&long, Kind::Sensor).unwrap_err();
        assert!(e.to_string().contains("1 bytes after"), "{e}");
        assert_eq!(
            decode(&good, Kind::Command),
            Err(DecodeError::WrongKind {
                expected: Kind::Command,
                got: Kind::Sensor
            })
        );
        let mut v = Envelope::new("sim-pc", 1, sensor());
        v.version = 2;
        assert_eq!(
            decode(&encode(&v), Kind::Sensor),
            Err(DecodeError::Version { got: 2 })
        );
        let bad = Envelope::new("a/b", 1, sensor());
        assert!(matches!(
            decode(&encode(&bad), Kind::Sensor),
            Err(DecodeError::BadOrigin(_))
        ));
        assert!(matches!(
            decode(&[], Kind::Sensor),
            Err(DecodeError::Malformed { .. })
        ));
    }

    #[test]
    fn non_finite_values_travel_unchanged_for_the_receivers_guards() {
        // The bridge carries; the controller's and plant's guards judge (a NaN is refused
        // and counted there, as on one host).
        let s = SensorSample {
            y: f64::NAN,
            ..Default::default()
        };
        let e = decode(
            &encode(&Envelope::new("h", 0, Body::Sensor(s))),
            Kind::Sensor,
        )
        .unwrap();
        let Body::Sensor(back) = e.body else { panic!() };
        assert!(back.y.is_nan());
    }
}
