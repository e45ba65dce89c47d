//! The sizes a user types on the command line: refused at once with exit code 2 and a
//! message naming the field, the flag, the value and the limit; the largest allowed ones
//! designed in bounded time.

use hil_tests::{bin, workspace};
use std::process::Command;
use std::time::{Duration, Instant};

/// `hil ARGS`: exit code, stderr, and how long it took.
fn hil(args: &[&str]) -> (Option<i32>, String, Duration) {
    let t = Instant::now();
    let out = Command::new(bin("hil")).args(args).output().unwrap();
    (
        out.status.code(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
        t.elapsed(),
    )
}

fn refused(args: &[&str], needles: &[&str]) {
    let (code, err, took) = hil(args);
    assert_eq!(code, Some(2), "{args:?}: exit code {code:?}, stderr: {err}");
    for n in needles {
        assert!(err.contains(n), "{args:?}: `{n}` missing from: {err}");
    }
    assert!(
        took < Duration::from_secs(10),
        "{args:?} took {took:?} to be refused"
    );
}

#[test]
fn horizons_beyond_the_limits_are_refused_with_exit_code_2() {
    // The user's reports: an abort allocating 320 GB, and minutes in the analysis.
    refused(
        &["design", "--law", "gpc", "--ny", "200000", "--lambda", "1"],
        &[
            "field `controller.ny` (--ny) = 200000: at most 20000",
            "MAX_GPC_NY",
        ],
    );
    refused(
        &[
            "design", "--law", "uhpc", "--ny", "10000000", "--lambda", "1",
        ],
        &[
            "field `controller.ny` (--ny) = 10000000: at most 1000000",
            "MAX_NY",
        ],
    );
    refused(
        &[
            "design",
            "--law",
            "uhpc",
            "--ny",
            "18446744073709551615",
            "--lambda",
            "1",
        ],
        &["controller.ny", "(--ny)", "18446744073709551615"],
    );
    // GPC's Ny·Nu, Nu defaulting to Ny.
    refused(
        &["design", "--law", "gpc", "--ny", "2000", "--lambda", "1"],
        &[
            "field `controller.nu` (--nu) = 2000: at most 500",
            "Nu defaults to Ny",
        ],
    );
    refused(
        &[
            "design", "--law", "gpc", "--ny", "20000", "--nu", "51", "--lambda", "1",
        ],
        &[
            "field `controller.nu` (--nu) = 51: at most 50",
            "MAX_GPC_NY_NU",
        ],
    );
}

#[test]
fn a_model_file_beyond_the_limits_is_refused() {
    let dir = std::env::temp_dir().join(format!("hil-limits-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let a: Vec<String> = std::iter::once("1.0".to_string())
        .chain((0..25).map(|_| "0.0".to_string()))
        .collect();
    let big = dir.join("big.toml");
    std::fs::write(&big, format!("a = [{}]\nb = [0.1]\n", a.join(", "))).unwrap();
    refused(
        &["design", "--law", "gmv", "--model", big.to_str().unwrap()],
        &["field `model.a` = order 25 (26 coefficients): at most order 20"],
    );
    let late = dir.join("late.toml");
    std::fs::write(&late, "a = [1.0, -0.5]\nb = [0.1]\nd = 1000\n").unwrap();
    refused(
        &["design", "--law", "gmv", "--model", late.to_str().unwrap()],
        &["field `model.d` = 1000: at most 100"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn identification_orders_beyond_the_limit_are_refused() {
    let dir = std::env::temp_dir().join(format!("hil-limits-id-{}", std::process::id()));
    let sc = workspace().join("scenarios/identify.toml");
    refused(
        &[
            "identify",
            sc.to_str().unwrap(),
            "--na",
            "1000",
            "--out",
            dir.to_str().unwrap(),
        ],
        &["field `na` (--na) = 1000: at most 20"],
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_largest_allowed_horizons_are_designed() {
    for args in [
        &[
            "design", "--law", "uhpc", "--ny", "1000000", "--lambda", "1",
        ][..],
        &[
            "design", "--law", "gpc", "--ny", "20000", "--nu", "50", "--lambda", "1",
        ][..],
        &["design", "--law", "gpc", "--ny", "1000", "--lambda", "1"][..],
    ] {
        let (code, err, took) = hil(args);
        assert_eq!(code, Some(0), "{args:?}: {err}");
        // About a second at most on the development machine; generous for a loaded CI.
        assert!(took < Duration::from_secs(30), "{args:?} took {took:?}");
    }
}

#[test]
fn waits_a_user_types_are_bounded_before_they_become_deadlines() {
    // Each was accepted and then panicked in Duration::from_secs_f64 (or overflowed the
    // deadline it was added to): refused at once now, with the limit.
    let dir = std::env::temp_dir().join(format!("hil-limits-wait-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let sc = workspace().join("scenarios/demo.toml");
    refused(
        &[
            "soak",
            sc.to_str().unwrap(),
            "--duration",
            "1s",
            "--every",
            "1e300",
            "--stack",
            "limits-every",
            "--out",
            dir.join("soak").to_str().unwrap(),
        ],
        &["field `--every` = 1", "in (0, 3600]"],
    );
    refused(
        &[
            "setpoint",
            "1.0",
            "--timeout-s",
            "1e300",
            "--stack",
            "limits-sp",
        ],
        &["--timeout-s 1", "in (0, 3600]"],
    );
    let launch = dir.join("launch.toml");
    std::fs::write(
        &launch,
        format!(
            "stack = \"limits-ready\"\nscenario = \"{}\"\nready_timeout_s = 1e300\n",
            sc.display()
        ),
    )
    .unwrap();
    refused(
        &[
            "run",
            launch.to_str().unwrap(),
            "--out",
            dir.join("run").to_str().unwrap(),
        ],
        &["field `ready_timeout_s`", "(MAX_LAUNCH_WAIT_S)"],
    );
    assert!(
        !dir.join("run").exists(),
        "nothing written for a refused launch"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
