//! Property tests of the Modbus codec (`hil_plant::modbus::codec`) and the actuator guard:
//! every raw value a type holds round-trips through its registers, every engineering value
//! of a raw value in range is encoded back to it, out-of-range values are refused, and no
//! input (NaN, infinities, any scale, offset or limits) panics or leaves the limits.

use hil_common::modbus_map::{DataType, RegisterKind, SignalSpec, WordOrder};
use hil_plant::field::actuator::Actuator;
use hil_plant::modbus::codec::{decode, encode_within, raw_from_words, words_from_raw};
use proptest::prelude::*;

fn data_type() -> impl Strategy<Value = DataType> {
    prop::sample::select(vec![
        DataType::U16,
        DataType::I16,
        DataType::U32,
        DataType::I32,
        DataType::F32,
    ])
}

fn word_order() -> impl Strategy<Value = WordOrder> {
    prop::sample::select(vec![WordOrder::Big, WordOrder::Little])
}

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

/// A raw value the type holds: an integer of its range, or any finite f32.
fn raw_in_range(t: DataType) -> BoxedStrategy<f64> {
    match t {
        DataType::U16 => any::<u16>().prop_map(f64::from).boxed(),
        DataType::I16 => any::<i16>().prop_map(f64::from).boxed(),
        DataType::U32 => any::<u32>().prop_map(f64::from).boxed(),
        DataType::I32 => any::<i32>().prop_map(f64::from).boxed(),
        DataType::F32 => any::<f32>()
            .prop_filter("finite", |v| v.is_finite())
            .prop_map(f64::from)
            .boxed(),
    }
}

/// A raw value the type cannot hold.
fn raw_out_of_range(t: DataType) -> BoxedStrategy<f64> {
    let (lo, hi) = t.raw_range();
    match t {
        DataType::F32 => prop_oneof![
            (1.0f64..1e10).prop_map(move |k| hi * (1.0 + 1e-6) * k),
            (1.0f64..1e10).prop_map(move |k| lo * (1.0 + 1e-6) * k),
        ]
        .boxed(),
        _ => prop_oneof![
            (1u32..1_000_000).prop_map(move |k| hi + f64::from(k)),
            (1u32..1_000_000).prop_map(move |k| lo - f64::from(k)),
        ]
        .boxed(),
    }
}

/// A scale of either sign between 1e-6 and 1e6 in magnitude.
fn scale() -> impl Strategy<Value = f64> {
    (-6.0f64..6.0, any::<bool>()).prop_map(|(e, neg)| {
        let s = 10f64.powf(e);
        if neg { -s } else { s }
    })
}

fn any_f64() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        (-1e6f64..1e6),
        prop::sample::select(vec![
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MAX,
            f64::MIN,
            f64::MIN_POSITIVE,
            5e-324,
        ]),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn every_raw_value_in_range_round_trips_through_its_registers(
        (t, raw) in data_type().prop_flat_map(|t| (Just(t), raw_in_range(t))),
        order in word_order(),
    ) {
        let order = if t.words() == 1 { WordOrder::Big } else { order };
        let s = spec(t, order, 1.0, 0.0);
        let (words, len) = words_from_raw(&s, raw);
        prop_assert_eq!(len, usize::from(t.words()));
        prop_assert_eq!(raw_from_words(&s, &words[..len]).to_bits(), raw.to_bits());
        // The other word order reads the two words swapped.
        if len == 2 {
            let other = spec(t, if order == WordOrder::Big { WordOrder::Little } else { WordOrder::Big }, 1.0, 0.0);
            prop_assert_eq!(raw_from_words(&other, &[words[1], words[0]]).to_bits(), raw.to_bits());
        }
    }

    #[test]
    fn every_engineering_value_of_a_raw_value_in_range_is_encoded_back_to_it(
        (t, raw) in data_type().prop_flat_map(|t| (Just(t), raw_in_range(t))),
        order in word_order(),
        scale in scale(),
        offset in -1e6f64..1e6,
    ) {
        let order = if t.words() == 1 { WordOrder::Big } else { order };
        // f32: a large offset would drown the digits of a small raw value in the inverse.
        let offset = if t == DataType::F32 { 0.0 } else { offset };
        let s = spec(t, order, scale, offset);
        let v = s.to_engineering(raw);
        prop_assume!(v.is_finite());
        let e = encode_within(&s, v, v, v);
        prop_assert!(e.is_some(), "{:?}: {} (raw {}) not encoded", s, v, raw);
        let e = e.unwrap();
        prop_assert_eq!(e.value, v);
        prop_assert_eq!(decode(&s, e.words()), v);
        prop_assert_eq!(raw_from_words(&s, e.words()), raw);
    }

    #[test]
    fn values_whose_raw_value_is_out_of_range_are_refused(
        (t, raw) in data_type().prop_flat_map(|t| (Just(t), raw_out_of_range(t))),
        order in word_order(),
        scale in scale(),
        offset in -1e3f64..1e3,
    ) {
        let order = if t.words() == 1 { WordOrder::Big } else { order };
        let s = spec(t, order, scale, offset);
        let v = s.to_engineering(raw);
        prop_assume!(v.is_finite());
        prop_assert_eq!(encode_within(&s, v, v, v), None, "{:?}: raw {} accepted", s, raw);
    }

    #[test]
    fn no_input_panics_and_nothing_encoded_leaves_the_limits(
        t in data_type(),
        order in word_order(),
        scale in any_f64(),
        offset in any_f64(),
        value in any_f64(),
        a in any_f64(),
        b in any_f64(),
        w0 in any::<u16>(),
        w1 in any::<u16>(),
    ) {
        let s = spec(t, order, scale, offset);
        let _ = decode(&s, &[w0, w1]);
        let _ = words_from_raw(&s, value);
        let (lo, hi) = if a <= b { (a, b) } else { (b, a) };
        if let Some(e) = encode_within(&s, value, lo, hi) {
            prop_assert!((lo..=hi).contains(&e.value), "{:?} outside [{}, {}]", e, lo, hi);
            prop_assert_eq!(decode(&s, e.words()).to_bits(), e.value.to_bits());
            prop_assert_eq!(e.words().len(), usize::from(t.words()));
        }
    }

    #[test]
    fn the_actuator_never_writes_outside_its_limits(
        t in data_type(),
        order in word_order(),
        scale in scale(),
        offset in -1e3f64..1e3,
        a in -1e4f64..1e4,
        width in 1e-6f64..1e4,
        u0 in any_f64(),
        commands in prop::collection::vec(any_f64(), 1..16),
    ) {
        let (u_min, u_max) = (a, a + width);
        let s = spec(t, order, scale, offset);
        // Limits that no register value decodes into are refused, not panicked on.
        let Ok(mut act) = Actuator::new(s, u_min, u_max, u0) else { return Ok(()) };
        for u in commands {
            let p = act.prepare(u);
            prop_assert!(
                (u_min..=u_max).contains(&p.value),
                "{} → {:?} outside [{}, {}]", u, p, u_min, u_max
            );
            prop_assert!(p.value.is_finite());
        }
    }
}
