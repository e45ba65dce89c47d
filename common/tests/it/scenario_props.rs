//! Property tests of the scenario parser: `Scenario::from_toml_str` never panics. Whatever
//! the text (arbitrary, or a valid scenario mutated, or a valid scenario with any number in
//! any numeric field), it returns a scenario or a `ConfigError` naming the origin.

use crate::support::template;

use template::{fill, slots};

use hil_common::Scenario;
use proptest::prelude::*;

/// Valid scenarios covering every numeric field; each `@` is a number slot.
const TEMPLATES: &[&str] = &[
    r#"name = "t"
ts = @
samples = @
seed = @

[model]
a = [1.0, @, @]
b = [@, @]
c = [1.0, @, @]
d = @
incremental = true

[controller]
law = "uhpc"
ny = @
lambda = @
allow_unstable = true
limits = { u_min = @, u_max = @, du_max = @ }

[plant]
kind = "cstr-rk4"
params = { da = @, phi = @, b = @, beta = @ }
x0 = [@, @]
u0 = @
substeps = @
x1_range = [@, @]
x2_range = [@, @]
u_range = [@, @]
overrun = "skip"
watchdog = { periods = @, safe_value = @ }

[reference]
steps = [{ t = @, value = @ }, { t = @, value = @ }]

[[events]]
kind = "load"
t = @
value = @

[[events]]
kind = "load"
t = @
fraction_of_setpoint = @

[[events]]
kind = "noise"
t = @
variance = @

[[events]]
kind = "param_change"
t = @
da = @
phi = @
b = @
beta = @

[excitation]
amplitude = @
hold = @
seed = @
open_loop = true
offset = @
"#,
    r#"samples = @
[controller]
law = "gpc"
ny = @
nu = @
lambda = @
"#,
    r#"ts = @
[controller]
law = "pid"
kp = @
ki = @
kd = @
tf = @
"#,
    r#"[controller]
law = "gmv"
lambda = @
[plant]
kind = "modbus"
x2_range = [@, @]
u0 = @
[plant.modbus]
host = "127.0.0.1"
port = @
unit_id = @
timeout_ms = @
backoff_initial_ms = @
backoff_max_ms = @
u_min = @
u_max = @
y = { kind = "input", address = @, type = "u16", scale = @, offset = @ }
u = { kind = "holding", address = @, type = "f32", word_order = "little" }
heartbeat = { kind = "holding", address = @ }
"#,
];

/// A float as TOML writes it (`nan`, `inf`, or Rust's `{:?}`, which keeps a `.` or an `e`).
fn toml_float(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf".into() } else { "-inf".into() }
    } else {
        format!("{v:?}")
    }
}

/// Any number a user could type: floats of every size and sign, non-finite ones, integers
/// of every size (also beyond i64, which TOML cannot hold), and the edges.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<f64>().prop_map(toml_float),
        (-1e3f64..1e3).prop_map(toml_float),
        any::<i64>().prop_map(|v| v.to_string()),
        (-10i64..1000).prop_map(|v| v.to_string()),
        any::<u64>().prop_map(|v| v.to_string()),
        prop::sample::select(vec![
            "0",
            "-0",
            "0.0",
            "-0.0",
            "1",
            "-1",
            "nan",
            "inf",
            "-inf",
            "1e308",
            "-1e308",
            "5e-324",
            "4294967295",
            "4294967296",
            "18446744073709551615",
            "1e400",
            "0x10",
        ])
        .prop_map(String::from),
    ]
}

/// Numbers that make each template valid, slot by slot.
const VALID: &[&[&str]] = &[
    &[
        "0.3", "100", "1", "-1.8419", "0.8422", "0.09", "-0.0888", "-0.0681", "-0.0401", "1", "18",
        "10.0", "-2.0", "8.0", "1.0", "0.072", "20.0", "8.0", "0.3", "0.0", "0.0", "0.0", "10",
        "-0.5", "1.5", "-50.0", "50.0", "-2.0", "8.0", "5", "0.0", "0.0", "1.0", "150.0", "3.0",
        "244.0", "0.5", "250.0", "0.2", "0.0", "0.005", "300.0", "0.072", "20.0", "8.0", "0.3",
        "0.2", "4", "3", "0.0",
    ],
    &["100", "12", "3", "1.0"],
    &["0.3", "1.0", "0.5", "0.1", "0.2"],
    &[
        "15.0",
        "-1.0",
        "8.0",
        "0.0",
        "502",
        "1",
        "50",
        "100",
        "5000",
        "-2.0",
        "8.0",
        "0",
        "0.000325521",
        "-1.0",
        "100",
        "110",
    ],
];

fn valid_numbers() -> Vec<Vec<String>> {
    VALID
        .iter()
        .map(|n| n.iter().map(|s| s.to_string()).collect())
        .collect()
}

/// The parser's answer: Ok, or an error that names the origin.
fn parse(text: &str) {
    if let Err(e) = Scenario::from_toml_str(text, "prop.toml") {
        let msg = e.to_string();
        assert!(
            msg.starts_with("prop.toml"),
            "the error names the file: {msg}"
        );
    }
}

fn template_and_numbers() -> impl Strategy<Value = (usize, Vec<String>)> {
    (0..TEMPLATES.len()).prop_flat_map(|i| {
        (
            Just(i),
            prop::collection::vec(number(), slots(TEMPLATES[i])),
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn arbitrary_text_never_panics(text in any::<String>()) {
        parse(&text);
    }

    #[test]
    fn toml_like_text_never_panics(
        text in "([a-z_]{1,12} = ([0-9eE.+-]{1,12}|\"[a-z]{0,6}\"|\\[[0-9., -]{0,20}\\]|true)\n|\\[[a-z_.]{1,16}\\]\n|\\[\\[events\\]\\]\nkind = \"(load|noise|param_change)\"\n){0,24}"
    ) {
        parse(&text);
        parse(&format!("[controller]\nlaw = \"uhpc\"\nny = 6\n{text}"));
    }

    #[test]
    fn any_number_in_any_numeric_field_never_panics((i, numbers) in template_and_numbers()) {
        parse(&fill(TEMPLATES[i], &numbers));
    }

    #[test]
    fn a_valid_scenario_with_a_few_numbers_replaced_never_panics(
        i in 0..TEMPLATES.len(),
        changes in prop::collection::vec((any::<prop::sample::Index>(), number()), 1..4),
    ) {
        // Every other field valid, so that the validation reaches the replaced ones.
        let mut numbers = valid_numbers().swap_remove(i);
        for (at, v) in changes {
            let k = at.index(numbers.len());
            numbers[k] = v;
        }
        parse(&fill(TEMPLATES[i], &numbers));
    }

    #[test]
    fn a_mutated_valid_scenario_never_panics(
        i in 0..TEMPLATES.len(),
        edits in template::edits(8),
    ) {
        // Start from the template with ordinary numbers, then delete, replace or insert
        // characters anywhere.
        let ones = vec!["1".to_string(); slots(TEMPLATES[i])];
        parse(&template::edited(&fill(TEMPLATES[i], &ones), &edits));
    }
}

#[test]
fn the_templates_are_valid_with_ordinary_numbers() {
    // The property tests above start from valid scenarios: check that they are, with
    // numbers that satisfy every rule.
    let ok = valid_numbers();
    for (t, numbers) in TEMPLATES.iter().zip(&ok) {
        assert_eq!(slots(t), numbers.len(), "{t}");
        let text = fill(t, numbers);
        if let Err(e) = Scenario::from_toml_str(&text, "ok.toml") {
            panic!("{e}\n{text}");
        }
    }
}
