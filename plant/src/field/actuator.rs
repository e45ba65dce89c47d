//! The actuator guard: whatever the controller sends, the device receives a finite value
//! inside [u_min, u_max] that it decodes inside them too (a Modbus register's or an OPC UA
//! node's data type, through [`Encoding`]).

/// How engineering values become what the link writes.
pub trait Encoding {
    /// A value as the link writes it (registers, a typed node value).
    type Encoded: Copy + std::fmt::Debug + PartialEq;
    /// The data type, for messages (`f32`, `Int16`).
    fn data_type(&self) -> &'static str;
    /// An encoding of `value` that the device decodes inside `[lo, hi]` (the nearest such
    /// value of the data type), with the decoded value; `None` if there is none nearby.
    fn encode_within(&self, value: f64, lo: f64, hi: f64) -> Option<(Self::Encoded, f64)>;
}

/// A command as it will be written.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Prepared<T> {
    /// What the link writes.
    pub encoded: T,
    /// The engineering value the device will decode from it.
    pub value: f64,
    /// The command was changed: outside the limits (clamped) or not finite (held).
    pub clamped: bool,
}

/// Limits, encoding, and the last command the device acknowledged.
#[derive(Debug, Clone)]
pub struct Actuator<E> {
    spec: E,
    u_min: f64,
    u_max: f64,
    /// The value sent in place of a NaN command: the last prepared one.
    hold: f64,
    acknowledged: Option<f64>,
}

/// The limits admit no value of the register's type.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("no {data_type} value of u decodes within [u_min, u_max] = [{u_min}, {u_max}] near {at}")]
pub struct Unrepresentable {
    /// The register's or node's data type.
    pub data_type: &'static str,
    /// Lower limit, engineering units.
    pub u_min: f64,
    /// Upper limit, engineering units.
    pub u_max: f64,
    /// The limit that failed.
    pub at: f64,
}

impl<E: Encoding> Actuator<E> {
    /// A guard for `spec` with limits `[u_min, u_max]` (validated: finite, ordered); `u0`
    /// is held if the very first command is NaN.
    pub fn new(spec: E, u_min: f64, u_max: f64, u0: f64) -> Result<Self, Unrepresentable> {
        for at in [u_min, u_max] {
            if spec.encode_within(at, u_min, u_max).is_none() {
                return Err(Unrepresentable {
                    data_type: spec.data_type(),
                    u_min,
                    u_max,
                    at,
                });
            }
        }
        Ok(Self {
            spec,
            u_min,
            u_max,
            hold: u0.clamp(u_min, u_max),
            acknowledged: None,
        })
    }

    /// What to write for command `u`: clamped to the limits (±∞ included), NaN replaced by
    /// the last prepared value.
    pub fn prepare(&mut self, u: f64) -> Prepared<E::Encoded> {
        let target = if u.is_nan() {
            self.hold
        } else {
            u.clamp(self.u_min, self.u_max)
        };
        let (encoded, value) = self
            .spec
            .encode_within(target, self.u_min, self.u_max)
            // The nearest limit is representable (checked in `new`).
            .or_else(|| {
                let nearest = if target - self.u_min < self.u_max - target {
                    self.u_min
                } else {
                    self.u_max
                };
                self.spec.encode_within(nearest, self.u_min, self.u_max)
            })
            .expect("both limits are representable (checked in Actuator::new)");
        self.hold = value;
        Prepared {
            encoded,
            value,
            clamped: u.is_nan() || target != u,
        }
    }

    /// The device acknowledged the write of `value`.
    pub fn acknowledged(&mut self, value: f64) {
        self.acknowledged = Some(value);
    }

    /// The value the device holds as far as the bridge knows: the last acknowledged write,
    /// or `fallback` before the first.
    pub fn applied_or(&self, fallback: f64) -> f64 {
        self.acknowledged.unwrap_or(fallback)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hil_common::modbus_map::{DataType, RegisterKind, SignalSpec, WordOrder};

    fn f32_reg() -> SignalSpec {
        SignalSpec {
            kind: RegisterKind::Holding,
            address: 0,
            data_type: DataType::F32,
            word_order: WordOrder::Big,
            scale: 1.0,
            offset: 0.0,
        }
    }

    #[test]
    fn nan_and_out_of_range_commands_never_reach_the_register() {
        let mut a = Actuator::new(f32_reg(), -2.0, 8.0, 0.5).unwrap();
        let p = a.prepare(f64::NAN);
        assert_eq!((p.value, p.clamped), (0.5, true));
        let p = a.prepare(3.25);
        assert_eq!((p.value, p.clamped), (3.25, false));
        assert_eq!(a.prepare(f64::NAN).value, 3.25, "NaN holds the last value");
        for (u, want) in [
            (9.0, 8.0),
            (f64::INFINITY, 8.0),
            (-1e300, -2.0),
            (f64::NEG_INFINITY, -2.0),
        ] {
            let p = a.prepare(u);
            assert_eq!((p.value, p.clamped), (want, true), "{u}");
        }
        assert_eq!(a.applied_or(7.0), 7.0);
        a.acknowledged(8.0);
        assert_eq!(a.applied_or(7.0), 8.0);
    }

    #[test]
    fn limits_between_two_counts_are_refused() {
        let mut s = f32_reg();
        s.data_type = DataType::I16;
        s.scale = 0.01;
        let e = Actuator::new(s, 0.001, 0.009, 0.0).unwrap_err();
        assert!(e.to_string().contains("i16"), "{e}");
    }
}
