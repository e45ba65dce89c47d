//! `hil bench jitter`, run as a user would: the JSON contract and the bad-input refusals.
//! No timing is asserted (the suite runs on shared machines).

use std::process::{Command, Output};

fn hil(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hil"))
        .args(args)
        .output()
        .expect("run hil")
}

#[test]
fn json_counts_every_tick_and_orders_the_percentiles() {
    let out = hil(&[
        "bench",
        "jitter",
        "--period-us",
        "1000",
        "--duration",
        "300ms",
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert_eq!(text.trim().lines().count(), 1, "one JSON object: {text}");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(v["count"].as_u64(), Some(300), "{v}");
    assert_eq!(v["period_us"].as_f64(), Some(1000.0), "{v}");
    assert_eq!(v["duration_s"].as_f64(), Some(0.3), "{v}");
    let f = |k: &str| v[k].as_f64().unwrap_or_else(|| panic!("{k} missing: {v}"));
    let ordered = [
        f("p50_us"),
        f("p90_us"),
        f("p99_us"),
        f("p999_us"),
        f("max_us"),
    ];
    assert!(
        ordered.windows(2).all(|w| w[0] <= w[1]),
        "p50 <= p90 <= p99 <= p99.9 <= max: {v}"
    );
    assert!(
        f("min_us") <= f("mean_us") && f("mean_us") <= f("max_us"),
        "{v}"
    );
    assert!(v["overruns"].as_u64().unwrap() <= 300, "{v}");
    assert!(v["timer_slack_ns"].is_u64(), "{v}");
}

#[test]
fn the_table_names_the_figures() {
    let out = hil(&[
        "bench",
        "jitter",
        "--period-us",
        "500",
        "--duration",
        "20ms",
    ]);
    assert!(out.status.success());
    let text = String::from_utf8(out.stdout).unwrap();
    for w in [
        "40 ticks of 500 µs",
        "p50",
        "p99.9",
        "max",
        "mean",
        "40 wake-ups",
        "overruns",
    ] {
        assert!(text.contains(w), "{w} missing:\n{text}");
    }
}

/// `hil bench jitter ARGS` exits with code 2 and a message containing every one of `want`.
fn refused(args: &[&str], want: &[&str]) {
    let mut a = vec!["bench", "jitter"];
    a.extend(args);
    let out = hil(&a);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
    assert!(out.stdout.is_empty(), "{args:?}: nothing measured");
    for w in want {
        assert!(err.contains(w), "{args:?}: `{w}` missing from: {err}");
    }
}

#[test]
fn bad_input_is_refused_with_exit_code_2() {
    refused(&["--period-us", "0"], &["--period-us 0", "at least 1 µs"]);
    refused(
        &["--period-us", "10000001"],
        &["--period-us 10000001", "10000000 µs"],
    );
    refused(
        &["--period-us", "1000", "--duration", "500us"],
        &["--duration", "500us", "500ms"],
    );
    refused(
        &["--period-us", "1000", "--duration", "0.5ms"],
        &[
            "--duration 500µs",
            "shorter than one period",
            "--period-us 1000",
        ],
    );
    refused(
        &["--duration", "1e30s"],
        &["--duration", "1e30s", "18446744073 s"],
    );
    refused(
        &["--duration", "1e10s"],
        &["--duration 10000000000s", "9223372036 s"],
    );
    refused(&["--duration", "-1s"], &["--duration", "-1s"]);
    refused(&["--period-us", "-5"], &["--period-us", "-5"]);
}
