//! The plant process refuses bad arguments before touching shared memory. (Also makes
//! `cargo test` build the `hil-plant` binary that the end-to-end tests run.)

use std::process::Command;

fn plant(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hil-plant"))
        .args(args)
        .output()
        .unwrap()
}

fn scenario() -> String {
    format!("{}/../scenarios/fig4.toml", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn bad_arguments_are_refused_with_the_value() {
    let out = plant(&[
        "--scenario",
        &scenario(),
        "--stack",
        "no spaces!",
        "--lockstep",
    ]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("no spaces!"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = plant(&[
        "--scenario",
        &scenario(),
        "--stack",
        "ok",
        "--time-scale",
        "-3",
    ]);
    assert!(!out.status.success());
    let out = plant(&["--scenario", "/nonexistent.toml", "--stack", "ok"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent.toml"));
    assert!(plant(&["--help"]).status.success());
}
