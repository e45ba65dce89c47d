//! Registers ⇄ engineering values of one [`SignalSpec`]: the data type, the word order of
//! 32-bit types, and `engineering = raw · scale + offset` (the write inverts it).
//!
//! Pure functions, no I/O: the same code decodes a tick's measurement and the probe's
//! printout, and encodes the actuator command.

use hil_common::modbus_map::{DataType, SignalSpec, WordOrder};

/// The raw value (counts, or the f32 as read) of the registers of a signal.
///
/// `words` must hold at least `spec.data_type.words()` registers, lowest address first.
pub fn raw_from_words(spec: &SignalSpec, words: &[u16]) -> f64 {
    let join = || {
        let (hi, lo) = match spec.word_order {
            WordOrder::Big => (words[0], words[1]),
            WordOrder::Little => (words[1], words[0]),
        };
        (u32::from(hi) << 16) | u32::from(lo)
    };
    match spec.data_type {
        DataType::U16 => f64::from(words[0]),
        DataType::I16 => f64::from(words[0] as i16),
        DataType::U32 => f64::from(join()),
        DataType::I32 => f64::from(join() as i32),
        DataType::F32 => f64::from(f32::from_bits(join())),
    }
}

/// The engineering value of the registers of a signal.
pub fn decode(spec: &SignalSpec, words: &[u16]) -> f64 {
    spec.to_engineering(raw_from_words(spec, words))
}

/// The registers of a raw value that the type holds exactly (an integer in range for the
/// integer types, an f32 for f32), lowest address first; `len` of the array are used.
pub fn words_from_raw(spec: &SignalSpec, raw: f64) -> ([u16; 2], usize) {
    let split = |bits: u32| {
        let (hi, lo) = ((bits >> 16) as u16, bits as u16);
        match spec.word_order {
            WordOrder::Big => [hi, lo],
            WordOrder::Little => [lo, hi],
        }
    };
    match spec.data_type {
        DataType::U16 => ([raw as u16, 0], 1),
        DataType::I16 => ([raw as i16 as u16, 0], 1),
        DataType::U32 => (split(raw as u32), 2),
        DataType::I32 => (split(raw as i32 as u32), 2),
        DataType::F32 => (split((raw as f32).to_bits()), 2),
    }
}

/// A command ready for the actuator register.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Encoded {
    /// Registers to write, lowest address first (`len` used).
    pub words: [u16; 2],
    /// Number of registers (1 or 2).
    pub len: usize,
    /// The engineering value the device will decode from `words`.
    pub value: f64,
}

impl crate::field::actuator::Encoding for SignalSpec {
    type Encoded = Encoded;

    fn data_type(&self) -> &'static str {
        self.data_type.as_str()
    }

    fn encode_within(&self, value: f64, lo: f64, hi: f64) -> Option<(Encoded, f64)> {
        encode_within(self, value, lo, hi).map(|e| (e, e.value))
    }
}

impl Encoded {
    /// The registers to write.
    pub fn words(&self) -> &[u16] {
        &self.words[..self.len]
    }
}

/// Encode an engineering value known to lie in `[lo, hi]` so that the value the device
/// decodes lies in `[lo, hi]` too: of the raw values nearest to the exact one (rounded,
/// then the neighbours towards the inside), the first whose engineering value is inside.
/// `None` if no raw value of the type decodes into `[lo, hi]` near it.
pub fn encode_within(spec: &SignalSpec, value: f64, lo: f64, hi: f64) -> Option<Encoded> {
    let exact = spec.to_raw(value);
    let (raw_lo, raw_hi) = spec.data_type.raw_range();
    let candidates: [f64; 3] = match spec.data_type {
        DataType::F32 => {
            let f = exact as f32;
            [
                f64::from(f),
                f64::from(f.next_down()),
                f64::from(f.next_up()),
            ]
        }
        _ => [exact.round(), exact.floor(), exact.ceil()],
    };
    candidates
        .into_iter()
        .filter(|r| r.is_finite() && (raw_lo..=raw_hi).contains(r))
        .map(|r| {
            let (words, len) = words_from_raw(spec, r);
            Encoded {
                words,
                len,
                value: decode(spec, &words[..len]),
            }
        })
        .find(|e| (lo..=hi).contains(&e.value))
}

#[cfg(test)]
mod tests {
    use super::*;
    use hil_common::modbus_map::RegisterKind;

    fn spec(data_type: DataType, word_order: WordOrder, scale: f64, offset: f64) -> SignalSpec {
        SignalSpec {
            kind: RegisterKind::Holding,
            address: 0,
            data_type,
            word_order,
            scale,
            offset,
        }
    }

    #[test]
    fn thirty_two_bit_types_honour_the_word_order() {
        let big = spec(DataType::F32, WordOrder::Big, 1.0, 0.0);
        let little = spec(DataType::F32, WordOrder::Little, 1.0, 0.0);
        // 1.5f32 = 0x3FC0_0000.
        assert_eq!(words_from_raw(&big, 1.5), ([0x3FC0, 0x0000], 2));
        assert_eq!(words_from_raw(&little, 1.5), ([0x0000, 0x3FC0], 2));
        assert_eq!(decode(&big, &[0x3FC0, 0]), 1.5);
        assert_eq!(decode(&little, &[0, 0x3FC0]), 1.5);
        let i32_big = spec(DataType::I32, WordOrder::Big, 1.0, 0.0);
        assert_eq!(words_from_raw(&i32_big, -2.0), ([0xFFFF, 0xFFFE], 2));
        assert_eq!(decode(&i32_big, &[0xFFFF, 0xFFFE]), -2.0);
        let u32_little = spec(DataType::U32, WordOrder::Little, 1.0, 0.0);
        assert_eq!(
            decode(&u32_little, &[0x0001, 0x0002]),
            f64::from(0x0002_0001u32)
        );
    }

    #[test]
    fn sixteen_bit_types_scale_and_offset() {
        // A 4-20 mA style channel: 0..=27648 counts for 0..=100 °C.
        let t = spec(DataType::U16, WordOrder::Big, 100.0 / 27648.0, 0.0);
        assert!((decode(&t, &[27648]) - 100.0).abs() < 1e-12);
        let s = spec(DataType::I16, WordOrder::Big, 0.01, -5.0);
        assert_eq!(raw_from_words(&s, &[0xFF38]), -200.0);
        assert!((decode(&s, &[0xFF38]) - -7.0).abs() < 1e-12);
        let e = encode_within(&s, -7.0, -10.0, 10.0).unwrap();
        assert_eq!(e.words(), &[0xFF38]);
    }

    #[test]
    fn encoding_never_leaves_the_limits() {
        // 8.0005 is 8000.5 counts at 0.001: rounding up would decode 8.001 > u_max.
        let s = spec(DataType::I16, WordOrder::Big, 0.001, 0.0);
        let e = encode_within(&s, 8.0005, -2.0, 8.0005).unwrap();
        assert!(e.value <= 8.0005, "{e:?}");
        assert_eq!(e.words(), &[8000]);
        // A negative scale: more counts, lower value.
        let n = spec(DataType::I16, WordOrder::Big, -0.001, 0.0);
        let e = encode_within(&n, 1.0005, 0.0, 1.0005).unwrap();
        assert!(e.value <= 1.0005 && e.value >= 1.0, "{e:?}");
        // f32: 0.1 rounds up to 0.10000000149; the value sent is the f32 below it.
        let f = spec(DataType::F32, WordOrder::Big, 1.0, 0.0);
        let e = encode_within(&f, 0.1, -1.0, 0.1).unwrap();
        assert!(e.value <= 0.1 && e.value > 0.0999999, "{e:?}");
        // Nothing of the type decodes into a range narrower than one count away from it.
        assert!(encode_within(&s, 0.0004, 0.0003, 0.0004).is_none());
    }
}
