//! The fuzz campaigns of `fuzz/` in the suite: every target for 60 s (`HIL_FUZZ_SECONDS`
//! overrides it) with `cargo +nightly fuzz run <target> -- -max_total_time=60`, from the
//! seeds and the corpus kept under `fuzz/corpus/` by earlier runs. Ignored by the suite
//! (ten campaigns and a nightly build with sanitizers do not fit its 20 minutes, and a
//! campaign that finds a new input is not a result a commit gives twice): run it with
//! `-- --ignored`. Skipped, with a message, where the nightly toolchain or cargo-fuzz is
//! missing. The kept crash inputs run on stable in `fuzz-bodies/tests/it/regressions.rs`
//! everywhere.

use std::process::{Command, Stdio};

use hil_fuzz_bodies::TARGETS;
use hil_tests::workspace;

/// Seconds per target.
fn seconds() -> u64 {
    match std::env::var("HIL_FUZZ_SECONDS") {
        Ok(s) => s
            .parse()
            .unwrap_or_else(|_| panic!("HIL_FUZZ_SECONDS = {s:?}: expected whole seconds")),
        Err(_) => 60,
    }
}

/// `cargo` (the rustup proxy from PATH, which understands `+nightly`), without the
/// variables the enclosing `cargo test` set for this test (they would steer the inner build).
fn cargo() -> Command {
    let mut c = Command::new("cargo");
    for (k, _) in std::env::vars_os() {
        let k = k.to_string_lossy().into_owned();
        if (k.starts_with("CARGO") && k != "CARGO_HOME") || k.starts_with("RUSTUP_TOOLCHAIN") {
            c.env_remove(k);
        }
    }
    c.current_dir(workspace());
    c
}

/// Why the campaigns cannot run here, if they cannot.
fn missing_tool() -> Option<&'static str> {
    let ok = |args: &[&str]| {
        cargo()
            .args(args)
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .status()
            .is_ok_and(|s| s.success())
    };
    if !ok(&["+nightly", "--version"]) {
        return Some("no nightly toolchain (`rustup toolchain install nightly`)");
    }
    if !ok(&["+nightly", "fuzz", "--version"]) {
        return Some("no cargo-fuzz (`cargo install cargo-fuzz`)");
    }
    None
}

#[test]
#[ignore = "fuzz campaigns take 10+ minutes; run with `cargo test --release -p hil-tests --test it fuzz:: -- --ignored`"]
fn every_fuzz_target_runs_a_campaign_without_a_crash() {
    if let Some(why) = missing_tool() {
        eprintln!("skipped: the fuzz campaigns need nightly and cargo-fuzz: {why}");
        return;
    }
    let secs = seconds();
    for t in TARGETS {
        let corpus = format!("fuzz/corpus/{}", t.name);
        let seeds = format!("fuzz/seeds/{}", t.name);
        std::fs::create_dir_all(workspace().join(&corpus)).expect("corpus directory");
        let out = cargo()
            .args(["+nightly", "fuzz", "run", t.name, &corpus, &seeds, "--"])
            .arg(format!("-max_total_time={secs}"))
            .args(["-timeout=10", "-rss_limit_mb=2048", "-print_final_stats=1"])
            .output()
            .expect("cargo fuzz runs");
        let err = String::from_utf8_lossy(&out.stderr);
        let tail: Vec<&str> = err.lines().rev().take(40).collect();
        let tail: Vec<&str> = tail.into_iter().rev().collect();
        assert!(
            out.status.success(),
            "fuzz target {} failed ({}); the crashing input is under fuzz/artifacts/{}/: \
             fix the bug, then keep the input in fuzz/regressions/{}/\n{}",
            t.name,
            out.status,
            t.name,
            t.name,
            tail.join("\n")
        );
        let runs = err
            .lines()
            .find_map(|l| l.strip_prefix("stat::number_of_executed_units:"))
            .map(str::trim)
            .unwrap_or("?");
        eprintln!("fuzz target {}: {secs} s, {runs} inputs, no crash", t.name);
    }
}
