//! The Modbus register codec (`hil_plant::modbus::codec`): any registers decode without a
//! panic, and an engineering value encoded within limits decodes within them, with the
//! register count of its type.

use hil_common::modbus_map::{DataType, RegisterKind, SignalSpec, WordOrder};
use hil_plant::modbus::codec::{decode, encode_within, raw_from_words, words_from_raw};

use crate::bytes::Bytes;

/// A signal (type, word order, scale, offset) and registers from the bytes; then a value
/// and limits to encode within.
pub fn codec(data: &[u8]) {
    let mut b = Bytes::new(data);
    let data_type = match b.u8() % 5 {
        0 => DataType::U16,
        1 => DataType::I16,
        2 => DataType::U32,
        3 => DataType::I32,
        _ => DataType::F32,
    };
    let word_order = if data_type.words() == 2 && b.u8() % 2 == 1 {
        WordOrder::Little
    } else {
        WordOrder::Big
    };
    let spec = SignalSpec {
        kind: RegisterKind::Holding,
        address: 0,
        data_type,
        word_order,
        scale: b.number(),
        offset: b.number(),
    };
    let words = [b.u16(), b.u16()];
    let n = data_type.words() as usize;
    let raw = raw_from_words(&spec, &words[..n]);
    let _ = decode(&spec, &words[..n]);
    // Registers → raw → registers gives the same registers (but NaN f32 payloads).
    if !raw.is_nan() {
        let (back, len) = words_from_raw(&spec, raw);
        assert_eq!(len, n, "{data_type:?} uses {n} registers");
        assert_eq!(&back[..len], &words[..n], "raw {raw} of {data_type:?}");
    }
    // Only a signal the map validator accepts is ever encoded.
    if spec.validate("fuzz.toml", "u").is_err() {
        return;
    }
    let (value, lo, hi) = (b.number(), b.number(), b.number());
    if let Some(e) = encode_within(&spec, value, lo, hi) {
        assert_eq!(e.len, n, "{data_type:?} uses {n} registers");
        assert!(
            (lo..=hi).contains(&e.value),
            "{value} encoded as {:?} decodes to {}, outside [{lo}, {hi}]",
            e.words(),
            e.value
        );
        assert_eq!(
            decode(&spec, e.words()).to_bits(),
            e.value.to_bits(),
            "the value announced is the one the device decodes"
        );
    }
}
