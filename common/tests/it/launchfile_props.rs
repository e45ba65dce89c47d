//! Property tests of the launch-file parser: `LaunchFile::from_toml_str` never panics. Whatever
//! the text (arbitrary, TOML-like, a valid launch file with any value in any numeric or
//! string field, or a valid one mutated character by character), it returns a launch file
//! or a `ConfigError` naming the file; an accepted one is written back (`to_toml`) and read
//! again unchanged.

use crate::support::template;

use std::path::Path;

use hil_common::launchfile::{LaunchFile, MAX_LAUNCH_WAIT_S};
use proptest::prelude::*;

/// A valid launch file covering every key but `[hosts]`; each `@` is a value slot.
const TEMPLATE: &str = r#"stack = @
scenario = @
ready_timeout_s = @
[time]
mode = @
scale = @
[rt]
policy = "other"
timer_slack_ns = @
lock_memory = false
required = false
[[process]]
name = "controller"
binary = @
args = [@, @]
restart = @
max_restarts = @
restart_backoff_s = @
[[process]]
name = "plant"
[process.rt]
timer_slack_ns = @
cpus = [@]
[[process]]
name = "monitor"
ready_services = [@]
"#;

/// Values that make the template valid, slot by slot.
const VALID: &[&str] = &[
    "\"rig1\"",
    "\"fig4.toml\"",
    "5.0",
    "\"scaled\"",
    "300",
    "1000",
    "\"hil-controller\"",
    "\"--wake\"",
    "\"busy\"",
    "\"on-failure\"",
    "3",
    "0.2",
    "50",
    "0",
    "\"ready/monitor\"",
];

/// A value for any slot: numbers of every kind (including ones TOML refuses), strings,
/// arrays, booleans.
fn value() -> impl Strategy<Value = String> {
    prop_oneof![
        any::<i64>().prop_map(|v| v.to_string()),
        any::<u64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
        prop::sample::select(vec![
            "0",
            "-1",
            "1e308",
            "-1e308",
            "1e-320",
            "nan",
            "inf",
            "-inf",
            "+inf",
            "0.0",
            "-0.0",
            "4294967296",
            "18446744073709551616",
            "1_000",
            "0x10",
            "true",
            "[]",
            "\"\"",
            "\"realtime\"",
            "\"lockstep\"",
            "\"scaled\"",
            "\"never\"",
            "\"fifo\"",
            "\"../../etc/passwd\"",
            "\"a/b\"",
            "\"--scenario\"",
            "\"x\"",
        ])
        .prop_map(String::from),
        "\"[ -~]{0,60}\"",
        "\"[a-z0-9_/.-]{0,80}\"",
    ]
}

fn slots() -> usize {
    template::slots(TEMPLATE)
}

fn fill(values: &[String]) -> String {
    template::fill(TEMPLATE, values)
}

/// The parser's answer: an error naming the file, or a launch file that survives its own
/// round trip.
fn parse(text: &str) {
    match LaunchFile::from_toml_str(text, "prop.toml", Path::new("/base")) {
        Err(e) => {
            let msg = e.to_string();
            assert!(
                msg.starts_with("prop.toml"),
                "the error names the file: {msg}"
            );
        }
        Ok(l) => {
            assert!(!l.processes.is_empty());
            // Every wait becomes a deadline: bounded (the backoff is doubled up to 2^16
            // times), so that no Duration or Instant overflows.
            for w in [l.ready_timeout_s, l.peer_timeout_s] {
                assert!(w.is_finite() && w > 0.0 && w <= MAX_LAUNCH_WAIT_S, "{w}");
            }
            for p in &l.processes {
                let b = p.restart.backoff_s;
                assert!(
                    b.is_finite() && (0.0..=MAX_LAUNCH_WAIT_S).contains(&b),
                    "{b}"
                );
                assert!(std::time::Duration::try_from_secs_f64(b * 65536.0).is_ok());
            }
            let back = l.to_toml(&l.scenario.display().to_string());
            let again = LaunchFile::from_toml_str(&back, "back.toml", Path::new("/base"))
                .unwrap_or_else(|e| panic!("the written launch file is refused: {e}\n{back}"));
            assert_eq!(again, l, "{back}");
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn arbitrary_text_never_panics(text in any::<String>()) {
        parse(&text);
    }

    #[test]
    fn toml_like_text_never_panics(
        text in "(stack = \"[a-z0-9_-]{0,50}\"\n|scenario = \"[a-z./]{0,12}\"\n|[a-z_]{1,16} = ([0-9eE.+-]{1,12}|\"[a-z/-]{0,8}\"|\\[[0-9\", a-z-]{0,20}\\]|true)\n|\\[(time|rt|process.rt)\\]\n|\\[\\[process\\]\\]\nname = \"(plant|controller|monitor|x)\"\n){0,20}"
    ) {
        parse(&text);
        parse(&format!("stack = \"s\"\nscenario = \"a.toml\"\n{text}"));
    }

    #[test]
    fn any_value_in_any_field_never_panics(values in prop::collection::vec(value(), slots())) {
        parse(&fill(&values));
    }

    #[test]
    fn a_valid_launch_file_with_a_few_values_replaced_never_panics(
        changes in prop::collection::vec((any::<prop::sample::Index>(), value()), 1..4),
    ) {
        let mut values: Vec<String> = VALID.iter().map(|s| s.to_string()).collect();
        for (at, v) in changes {
            let k = at.index(values.len());
            values[k] = v;
        }
        parse(&fill(&values));
    }

    #[test]
    fn a_mutated_valid_launch_file_never_panics(
        edits in template::edits(8),
    ) {
        let values: Vec<String> = VALID.iter().map(|s| s.to_string()).collect();
        parse(&template::edited(&fill(&values), &edits));
    }
}

#[test]
fn the_template_is_valid_with_its_values() {
    assert_eq!(slots(), VALID.len());
    let values: Vec<String> = VALID.iter().map(|s| s.to_string()).collect();
    let text = fill(&values);
    let l = LaunchFile::from_toml_str(&text, "ok.toml", Path::new("/base"))
        .unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(l.processes.len(), 3);
    parse(&text);
}
