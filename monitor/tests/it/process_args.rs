//! The monitor process refuses bad arguments before touching shared memory. (Also makes
//! `cargo test` build the `hil-monitor` binary that the end-to-end tests run.)

use std::process::Command;

fn monitor(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_hil-monitor"))
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn bad_arguments_are_refused_with_the_value() {
    let sc = format!("{}/../scenarios/fig4.toml", env!("CARGO_MANIFEST_DIR"));
    let dir = std::env::temp_dir().join(format!("hil-monitor-args-{}", std::process::id()));
    let out = monitor(&[
        "--scenario",
        &sc,
        "--stack",
        "no spaces!",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("no spaces!"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let out = monitor(&[
        "--scenario",
        "/nonexistent.toml",
        "--stack",
        "ok",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent.toml"));
    assert!(monitor(&["--help"]).status.success());
    let _ = std::fs::remove_dir_all(&dir);
}
