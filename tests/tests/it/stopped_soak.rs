//! A soak stopped before its end, as a new user stops one: Ctrl-C, which the terminal sends
//! as SIGINT to the whole process group (`hil soak`, `hil run` and the stack's processes at
//! once). Its files describe the part that ran: how long it ran of the planned duration and
//! what stopped it, resources over the samples taken (never `0..0` file descriptors or a
//! maximum below the last value), and deadline misses whose causes add up to their total,
//! in `soak.md`, `soak.json` and the monitor's `report.json` alike.

use std::os::unix::process::CommandExt;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use hil_tests::{StackDir, bin};
use serde_json::Value;

/// The soak's process group, killed if the test fails before it ended.
struct Group(Child);

impl Drop for Group {
    fn drop(&mut self) {
        if let Ok(None) = self.0.try_wait() {
            // SAFETY: signals only the process group of our own child.
            unsafe { libc::kill(-(self.0.id() as i32), libc::SIGKILL) };
            let _ = self.0.wait();
        }
    }
}

fn json(path: &std::path::Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

fn u(v: &Value) -> u64 {
    v.as_u64().unwrap_or_else(|| panic!("not a count: {v}"))
}

#[test]
fn a_soak_stopped_by_ctrl_c_accounts_for_the_part_that_ran() {
    let sd = StackDir::new("r2", "soakint");
    let sc = sd.fig4_scenario(2000, "");
    let out = sd.dir.join("soak");
    let log = std::fs::File::create(sd.dir.join("soak.log")).unwrap();
    let child = Command::new(bin("hil"))
        .args(["soak", sc.to_str().unwrap(), "--duration", "60s"])
        .args(["--time-scale", "300", "--stack", sd.stack(), "--out"])
        .arg(&out)
        .stdout(log.try_clone().unwrap())
        .stderr(log)
        .stdin(Stdio::null())
        .process_group(0)
        .spawn()
        .expect("hil soak starts");
    let mut soak = Group(child);
    sd.wait_loop_running();
    std::thread::sleep(Duration::from_secs(4));
    // Ctrl-C: SIGINT to the whole group.
    // SAFETY: signals only the process group of our own child.
    unsafe { libc::kill(-(soak.0.id() as i32), libc::SIGINT) };
    let t0 = Instant::now();
    let status = loop {
        if let Some(st) = soak.0.try_wait().unwrap() {
            break st;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "hil soak did not end after SIGINT"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    let text = std::fs::read_to_string(sd.dir.join("soak.log")).unwrap();
    assert_eq!(status.code(), Some(130), "stopped by SIGINT: {text}");

    // How long it ran of what was planned, and why it stopped.
    let s = json(&out.join("soak.json"));
    assert_eq!(s["duration_s"].as_f64(), Some(60.0), "{s}");
    assert_eq!(s["stopped_by"], "SIGINT", "{s}");
    let ran = s["ran_s"].as_f64().unwrap();
    assert!((4.0..50.0).contains(&ran), "ran {ran} s: {s}");
    let warmup = s["warmup_s"].as_f64().unwrap();
    assert!(
        (warmup - 0.2 * ran).abs() < 1e-6,
        "warm-up {warmup} s of {ran} s"
    );
    let md = std::fs::read_to_string(out.join("soak.md")).unwrap();
    let first = md.lines().nth(2).unwrap_or_default();
    assert!(
        first.starts_with("Stopped by SIGINT after ") && first.contains("of the 60 s planned"),
        "{md}"
    );
    assert!(!md.contains("60 s of wall clock;"), "{md}");

    // Each process's figures are its own samples'.
    let procs = s["processes"].as_array().unwrap();
    assert_eq!(procs.len(), 3, "{s}");
    for p in procs {
        let fds = p["fds_range"].as_array().unwrap();
        assert!(u(&fds[0]) > 0 && u(&fds[0]) <= u(&fds[1]), "{p}");
        let (after, max, last) = (
            u(&p["rss_after_warmup_kib"]),
            u(&p["rss_max_kib"]),
            u(&p["rss_last_kib"]),
        );
        assert!(max >= last && max >= after && after > 0, "{p}");
        assert!(u(&p["samples"]) >= 2, "{p}");
    }

    // The misses add up to their total: the monitor waited for the plant's final stats.
    let r = json(&out.join("report.json"));
    // The monitor ends on the signal, or first on the `END_OF_RUN` tick that the plant
    // publishes as it stops on the same signal.
    assert!(
        r["end_reason"] == "signal" || r["end_reason"] == "end-of-run",
        "{}",
        r["end_reason"]
    );
    assert_eq!(r["processes"]["plant"]["final_seen"], true, "{r}");
    let by = &r["deadline_misses_by_cause"];
    assert_eq!(
        u(&r["deadline_misses"]),
        u(&by["plant_late"]) + u(&by["command_late"]),
        "{by}"
    );
    let t = &s["timing"];
    assert_eq!(t["deadline_misses"], r["deadline_misses"], "{t}");
    assert_eq!(t["unattributed"], 0, "{t}");
    assert!(
        md.contains(&format!(
            "{} deadline misses ({} plant late, {} command late)",
            u(&r["deadline_misses"]),
            u(&by["plant_late"]),
            u(&by["command_late"])
        )),
        "{md}"
    );
}
