//! Property tests of the model file (`hil design --model FILE`, the file `hil identify`
//! writes): `ModelSpec::from_model_file_str` and then `Carma::from_spec` never panic.
//! Whatever the text (arbitrary, a valid model in any of its three forms with any value in
//! any field, or mutated), the answer is a model or an error naming the file or the field;
//! an accepted model has finite coefficients and orders and delay within the limits.

#[path = "../../../common/tests/it/support/template.rs"]
mod template;

use template::{fill, slots};

use hil_common::scenario::ModelSpec;
use hil_controller::Carma;
use hil_controller::limits::{MAX_DELAY, MAX_MODEL_ORDER};
use proptest::prelude::*;

/// The three forms of a model file; each `@` is a value slot.
const TEMPLATES: &[&str] = &[
    "a = [1.0, @, @]\nb = [@, @]\nc = [1.0, @]\nd = @\nincremental = @\n",
    "# identified\n[model]\na = [@, @]\nb = [@]\nc = [@, @, @]\nd = @\n",
    "samples = 10\n[model]\na = [1.0, @]\nb = [@, @, @]\nd = @\n[controller]\nlaw = \"gmv\"\nlambda = @\n",
];

/// Values that make each template valid.
const VALID: &[&[&str]] = &[
    &[
        "-1.8419", "0.8422", "0.09", "-0.0888", "-0.0681", "1", "true",
    ],
    &["1.0", "-0.9", "0.1", "1.0", "-0.5", "0.06", "2"],
    &["-0.9", "0.1", "0.05", "0.0", "1", "10.0"],
];

fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => (-3.0f64..3.0).prop_map(|v| format!("{v:?}")),
        2 => any::<f64>().prop_map(|v| format!("{v:?}")),
        1 => any::<i64>().prop_map(|v| v.to_string()),
        1 => any::<u64>().prop_map(|v| v.to_string()),
        1 => prop::sample::select(vec![
            "0", "0.0", "-0.0", "1e308", "-1e308", "1e-320", "nan", "inf", "-inf", "true",
            "false", "\"1\"", "[]", "[1.0, 2.0]", "101", "21", "9223372036854775807",
            "18446744073709551616",
        ])
        .prop_map(String::from),
    ]
}

fn parse(text: &str) {
    match ModelSpec::from_model_file_str(text, "prop.toml") {
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.starts_with("prop.toml"),
                "the error names the file: {msg}"
            );
        }
        Ok(spec) => {
            for p in [&spec.a, &spec.b, &spec.c] {
                assert!(p.iter().all(|v| v.is_finite()), "{spec:?}");
                assert!(p.len() <= MAX_MODEL_ORDER + 1, "{spec:?}");
            }
            assert!(spec.d <= MAX_DELAY, "{spec:?}");
            if let Err(e) = Carma::from_spec(&spec) {
                assert!(e.to_string().contains("field `model."), "{e}");
            }
        }
    }
}

fn template_and_values() -> impl Strategy<Value = (usize, Vec<String>)> {
    (0..TEMPLATES.len())
        .prop_flat_map(|i| (Just(i), prop::collection::vec(value(), slots(TEMPLATES[i]))))
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn arbitrary_text_never_panics(text in any::<String>()) {
        parse(&text);
    }

    #[test]
    fn toml_like_text_never_panics(
        text in "(([abcd]|incremental|[a-z_]{1,8}) = ([0-9eE.+-]{1,10}|\\[[0-9eE., +-]{0,40}\\]|true|\"[a-z]{0,4}\")\n|\\[(model|controller)\\]\n){0,12}"
    ) {
        parse(&text);
    }

    #[test]
    fn any_value_in_any_field_never_panics((i, values) in template_and_values()) {
        parse(&fill(TEMPLATES[i], &values));
    }

    #[test]
    fn a_valid_model_with_a_few_values_replaced_never_panics(
        i in 0..TEMPLATES.len(),
        changes in prop::collection::vec((any::<prop::sample::Index>(), value()), 1..3),
    ) {
        let mut values: Vec<String> = VALID[i].iter().map(|s| s.to_string()).collect();
        for (at, v) in changes {
            let k = at.index(values.len());
            values[k] = v;
        }
        parse(&fill(TEMPLATES[i], &values));
    }

    #[test]
    fn a_mutated_valid_model_never_panics(
        i in 0..TEMPLATES.len(),
        edits in template::edits(6),
    ) {
        let values: Vec<String> = VALID[i].iter().map(|s| s.to_string()).collect();
        parse(&template::edited(&fill(TEMPLATES[i], &values), &edits));
    }

    #[test]
    fn long_coefficient_lists_are_refused_by_order(n in 0usize..200, v in -1.0f64..1.0) {
        // Lists are bounded by the order limit, whatever their length in the file.
        let list = vec![format!("{v:?}"); n].join(", ");
        let text = format!("a = [1.0, {list}]\nb = [{list}]\nd = 1\n");
        parse(&text);
        if n > MAX_MODEL_ORDER + 1 {
            let e = ModelSpec::from_model_file_str(&text, "prop.toml").unwrap_err().to_string();
            prop_assert!(e.contains("at most order 20"), "{}", e);
        }
    }
}

#[test]
fn the_templates_are_valid_with_their_values() {
    for (t, values) in TEMPLATES.iter().zip(VALID) {
        assert_eq!(slots(t), values.len(), "{t}");
        let values: Vec<String> = values.iter().map(|s| s.to_string()).collect();
        let text = fill(t, &values);
        let spec = ModelSpec::from_model_file_str(&text, "ok.toml")
            .unwrap_or_else(|e| panic!("{e}\n{text}"));
        Carma::from_spec(&spec).unwrap_or_else(|e| panic!("{e}\n{text}"));
    }
}
