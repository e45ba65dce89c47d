//! Property tests of the Modbus map parser: `ModbusSpec::from_toml_str` never panics, on
//! arbitrary text or on a valid map with any number, type, word order or table in any
//! field; what it accepts satisfies the rules its validation states.

use crate::support::template;

use hil_common::modbus_map::{MAX_LINK_MS, ModbusSpec, RegisterKind};
use proptest::prelude::*;

/// A float as TOML writes it.
fn toml_float(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{v:?}")
    }
}

fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(toml_float),
        (-1e4f64..1e4).prop_map(toml_float),
        any::<i64>().prop_map(|v| v.to_string()),
        (-2i64..70_000).prop_map(|v| v.to_string()),
        prop::sample::select(vec![
            "0",
            "-0.0",
            "1",
            "-1",
            "255",
            "256",
            "65535",
            "65536",
            "nan",
            "inf",
            "-inf",
            "1e300",
            "86400000",
            "86400000.5",
            "5e-324",
        ])
        .prop_map(String::from),
    ]
}

fn kind() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec![
        "input",
        "holding",
        "coil",
        "discrete_input",
        "register",
    ])
}

fn data_type() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec!["u16", "i16", "u32", "i32", "f32", "f64"])
}

fn word_order() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec!["big", "little", "middle"])
}

/// The fields of a map, each optional one present or not.
#[derive(Debug, Clone)]
struct Map {
    numbers: Vec<Option<String>>,
    kinds: [&'static str; 3],
    types: [&'static str; 2],
    orders: [Option<&'static str>; 2],
}

const NUMERIC: [&str; 14] = [
    "port",
    "unit_id",
    "timeout_ms",
    "backoff_initial_ms",
    "backoff_max_ms",
    "u_min",
    "u_max",
    "y.address",
    "y.scale",
    "y.offset",
    "u.address",
    "u.scale",
    "u.offset",
    "heartbeat.address",
];

impl Map {
    fn text(&self) -> String {
        let mut top = String::from("host = \"127.0.0.1\"\n");
        let mut tables: [String; 3] = Default::default();
        for (name, v) in NUMERIC.iter().zip(&self.numbers) {
            let Some(v) = v else { continue };
            match name.split_once('.') {
                None => top.push_str(&format!("{name} = {v}\n")),
                Some((t, f)) => {
                    let i = ["y", "u", "heartbeat"]
                        .iter()
                        .position(|x| *x == t)
                        .unwrap();
                    tables[i].push_str(&format!("{f} = {v}\n"));
                }
            }
        }
        for (i, t) in ["y", "u", "heartbeat"].iter().enumerate() {
            top.push_str(&format!("[{t}]\nkind = \"{}\"\n", self.kinds[i]));
            if i < 2 {
                top.push_str(&format!("type = \"{}\"\n", self.types[i]));
                if let Some(o) = self.orders[i] {
                    top.push_str(&format!("word_order = \"{o}\"\n"));
                }
            }
            top.push_str(&tables[i]);
        }
        top
    }
}

fn map() -> impl Strategy<Value = Map> {
    (
        prop::collection::vec(prop::option::weighted(0.8, number()), NUMERIC.len()),
        [kind(), kind(), kind()],
        [data_type(), data_type()],
        [
            prop::option::of(word_order()),
            prop::option::of(word_order()),
        ],
    )
        .prop_map(|(numbers, kinds, types, orders)| Map {
            numbers,
            kinds,
            types,
            orders,
        })
}

/// A valid map: y an input f32 at 0, u a holding i16 at 0 with 0.001 per count, heartbeat
/// at holding 10.
fn valid() -> Map {
    let n = |s: &str| Some(s.to_string());
    Map {
        numbers: vec![
            n("5020"),
            n("1"),
            n("20"),
            n("50"),
            n("1000"),
            n("-2.0"),
            n("8.0"),
            n("0"),
            None,
            None,
            n("0"),
            n("0.001"),
            None,
            n("10"),
        ],
        kinds: ["input", "holding", "holding"],
        types: ["f32", "i16"],
        orders: [None, None],
    }
}

/// Parse; an error names the file; an accepted map keeps the rules of `validate`.
fn check(text: &str) {
    match ModbusSpec::from_toml_str(text, "map.toml") {
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.starts_with("map.toml"),
                "the error names the file: {msg}"
            );
        }
        Ok(m) => {
            assert!(m.port != 0, "{m:?}");
            for v in [m.timeout_ms, m.backoff_initial_ms, m.backoff_max_ms] {
                assert!(v.is_finite() && v > 0.0 && v <= MAX_LINK_MS, "{m:?}");
            }
            assert!(m.backoff_initial_ms <= m.backoff_max_ms, "{m:?}");
            assert!(m.u_min.is_finite() && m.u_max.is_finite() && m.u_min < m.u_max);
            assert_eq!(m.u.kind, RegisterKind::Holding);
            assert_eq!(m.heartbeat.unwrap().kind, RegisterKind::Holding);
            for s in [&m.y, &m.u] {
                assert!(s.scale.is_finite() && s.scale != 0.0 && s.offset.is_finite());
                assert!(s.registers().end <= 1 << 16);
                assert!(matches!(
                    s.kind,
                    RegisterKind::Input | RegisterKind::Holding
                ));
            }
            // The limits are representable in u's raw type.
            for v in [m.u_min, m.u_max] {
                let (lo, hi) = m.u.data_type.raw_range();
                assert!((lo..=hi).contains(&m.u.to_raw(v).round()), "{m:?}");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn arbitrary_text_never_panics(text in any::<String>()) {
        check(&text);
    }

    #[test]
    fn any_field_value_never_panics(m in map()) {
        check(&m.text());
    }

    #[test]
    fn a_valid_map_with_one_field_changed_never_panics(
        at in 0..NUMERIC.len(),
        v in prop::option::weighted(0.9, number()),
        k in kind(),
        t in data_type(),
        which in 0usize..3,
    ) {
        let mut m = valid();
        m.numbers[at] = v;
        check(&m.text());
        let mut m = valid();
        m.kinds[which] = k;
        if which < 2 {
            m.types[which] = t;
        }
        check(&m.text());
    }

    #[test]
    fn a_mutated_valid_map_never_panics(
        edits in template::edits(8),
    ) {
        check(&template::edited(&valid().text(), &edits));
    }
}

#[test]
fn the_valid_map_is_valid_and_its_optional_knobs_may_go() {
    let text = valid().text();
    ModbusSpec::from_toml_str(&text, "map.toml").unwrap_or_else(|e| panic!("{e}\n{text}"));
    let mut m = valid();
    for i in 0..5 {
        m.numbers[i] = None; // port, unit_id, timeout_ms, backoff_initial_ms, backoff_max_ms
    }
    let s = ModbusSpec::from_toml_str(&m.text(), "map.toml").unwrap();
    assert_eq!(
        (
            s.port,
            s.unit_id,
            s.timeout_ms,
            s.backoff_initial_ms,
            s.backoff_max_ms
        ),
        (502, 1, 50.0, 100.0, 5000.0)
    );
}
