//! A monitor stopped (SIGSTOP) for less than `[monitor] stall_tolerance_s` loses nothing; one
//! stopped for longer loses the oldest samples of the stall, and the report counts exactly
//! those: the recorded sequence numbers and the report's `lost_ranges` are disjoint and
//! together every number the publisher sent.

use hil_common::clock::now_ns;
use hil_monitor::record::{Sample, read_file};
use hil_tests::{StackDir, bin, find_pid};
use serde_json::Value;
use std::collections::BTreeSet;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

/// Resumes a stopped process even when the test fails half-way.
struct Stopped(i32);

impl Stopped {
    fn stop(pid: i32) -> Self {
        // SAFETY: kill(2) on the test's own monitor.
        unsafe { libc::kill(pid, libc::SIGSTOP) };
        Self(pid)
    }
}

impl Drop for Stopped {
    fn drop(&mut self) {
        // SAFETY: as above.
        unsafe { libc::kill(self.0, libc::SIGCONT) };
    }
}

/// Every sequence number recorded for one service, and its lost ranges in the report.
/// Returns (lost, published).
fn check_accounting(name: &str, seqs: &BTreeSet<u64>, report: &Value) -> (u64, u64) {
    let lost: Vec<(u64, u64)> = report["lost_ranges"][name]["ranges"]
        .as_array()
        .map(|a| {
            a.iter()
                .map(|r| (r[0].as_u64().unwrap(), r[1].as_u64().unwrap()))
                .collect()
        })
        .unwrap_or_default();
    assert_eq!(report["lost_ranges"][name]["more"].as_u64().unwrap_or(0), 0);
    let mut all = seqs.clone();
    let mut n_lost = 0;
    for &(a, b) in &lost {
        for s in a..=b {
            assert!(all.insert(s), "{name}: seq {s} is both recorded and lost");
            n_lost += 1;
        }
    }
    let max = *all.last().unwrap();
    assert_eq!(
        all.len() as u64,
        max + 1,
        "{name}: recorded and lost together must be 0..={max}"
    );
    assert_eq!(report["services"][name]["lost"].as_u64().unwrap(), n_lost);
    (n_lost, max + 1)
}

#[test]
fn a_stall_within_the_tolerance_loses_nothing_and_a_longer_one_counts_its_losses() {
    let sd = StackDir::new("s", "stall");
    // 1 ms per tick; a 5 s tolerance is a 5,064-sample queue.
    let scenario = sd.fig4_scenario(14_000, "[monitor]\nstall_tolerance_s = 5.0\n");
    let out = sd.dir.join("run");
    let mut run = Command::new(bin("hil"))
        .args(["run", scenario.to_str().unwrap(), "--time-scale", "300"])
        .args(["--stack", sd.stack(), "--out", out.to_str().unwrap()])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let monitor = loop {
        // The plant starts last: once it runs, the loop is on.
        if find_pid("hil-plant", sd.stack()).is_some()
            && let Some(p) = find_pid("hil-monitor", sd.stack())
        {
            break p;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "the stack never started"
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    std::thread::sleep(Duration::from_millis(800));

    let short = (now_ns(), {
        let _s = Stopped::stop(monitor);
        std::thread::sleep(Duration::from_secs(2));
        now_ns()
    });
    std::thread::sleep(Duration::from_millis(800));
    let long = (now_ns(), {
        let _s = Stopped::stop(monitor);
        std::thread::sleep(Duration::from_secs(8));
        now_ns()
    });

    while run.try_wait().unwrap().is_none() {
        assert!(
            t0.elapsed() < Duration::from_secs(120),
            "hil run never ended"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let o = run.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();

    let recs = read_file(&out.join("samples.bin")).unwrap();
    let mut sensor = BTreeSet::new();
    let mut command = BTreeSet::new();
    let mut t_pub = std::collections::BTreeMap::new();
    for r in &recs {
        match r.sample {
            Sample::Sensor(s) => {
                sensor.insert(s.seq);
                t_pub.insert(s.seq, s.t_pub_ns);
            }
            Sample::Command(c) => {
                command.insert(c.seq);
            }
            _ => {}
        }
    }
    let (lost_sensor, published) = check_accounting("sensor", &sensor, &report);
    assert_eq!(published, 14_000, "the plant publishes one sample per tick");
    let (lost_command, _) = check_accounting("command", &command, &report);
    eprintln!("lost in the 8 s stop: {lost_sensor} sensor samples, {lost_command} commands");
    // 8 s stopped against a 5 s queue: about 3,000 of each were lost ...
    assert!(lost_sensor > 1000, "{lost_sensor} sensor samples lost");
    assert!(lost_command > 1000, "{lost_command} commands lost");
    // ... all of them in the long stop: the oldest samples of a stall are the ones
    // dropped, so each gap starts right after the last sample drained before the stop and
    // ends with one published during it; none in or after the short stop.
    let margin = 500_000_000;
    for r in report["lost_ranges"]["sensor"]["ranges"]
        .as_array()
        .unwrap()
    {
        let (a, b) = (r[0].as_u64().unwrap(), r[1].as_u64().unwrap());
        let before = t_pub[&(a - 1)];
        let after = t_pub[&(b + 1)];
        assert!(
            before > short.1 && before + margin >= long.0 && before <= long.1,
            "gap {a}..={b} opens at {before} ns; short stop {short:?}, long stop {long:?}"
        );
        assert!(
            after >= long.0 && after <= long.1,
            "gap {a}..={b} closes at {after} ns, outside the long stop {long:?}"
        );
    }
}

#[test]
fn a_tolerance_beyond_the_queue_limit_is_refused_before_anything_starts() {
    let sd = StackDir::new("s", "toolong");
    let scenario = sd.fig4_scenario(100, "[monitor]\nstall_tolerance_s = 100.0\n");
    let o = Command::new(bin("hil"))
        .args(["run", scenario.to_str().unwrap(), "--time-scale", "300"])
        .args(["--stack", sd.stack(), "--out"])
        .arg(sd.dir.join("run"))
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("field `monitor.stall_tolerance_s` = 100")
            && stderr.contains("100064 samples")
            && stderr.contains("at most 65536"),
        "{stderr}"
    );
    assert!(find_pid("hil-monitor", sd.stack()).is_none());
    // The same tolerance in real time (0.3 s per tick) is 334 samples: accepted.
    let sc = hil_common::Scenario::from_file(&scenario).unwrap();
    assert_eq!(
        hil_common::services::monitor_queue(&sc.monitor, Some(0.3)),
        Ok(4096)
    );
}

#[test]
fn a_monitor_restarted_after_the_loop_ended_ends_by_itself_and_keeps_the_record() {
    // `hil run` restarts a killed monitor with `--resume`; when that happens just as the
    // run ends, the new monitor subscribes after the plant's last samples. Here it is
    // started after the loop is gone, on the record of a monitor killed at tick 200: it
    // must end (the loop is gone), not wait for ever for an END_OF_RUN it cannot see.
    let sd = StackDir::new("s", "lategone");
    let scenario = sd.fig4_scenario(300, "");
    let out = sd.dir.join("run");
    let run = Command::new(bin("hil"))
        .args(["run", scenario.to_str().unwrap(), "--time-scale", "100"])
        .args(["--stack", sd.stack(), "--out", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(run.status.success(), "{run:?}");
    let before: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(before["end_reason"], "end-of-run");
    // What a monitor killed at tick 200 had recorded: the record without its end.
    let kept: Vec<_> = read_file(&out.join("samples.bin"))
        .unwrap()
        .into_iter()
        .filter(|r| match r.sample {
            Sample::Sensor(s) => s.k < 200,
            Sample::Command(c) => c.k < 200,
            _ => false,
        })
        .collect();
    let mut w = hil_monitor::record::RecordWriter::create(&out.join("samples.bin")).unwrap();
    for r in &kept {
        w.write(r).unwrap();
    }
    w.flush().unwrap();
    drop(w);

    let t0 = Instant::now();
    let mut monitor = Command::new(bin("hil-monitor"))
        .args(["--scenario", out.join("scenario.toml").to_str().unwrap()])
        .args(["--stack", sd.stack(), "--out", out.to_str().unwrap()])
        .args(["--time-scale", "100", "--resume"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let status = loop {
        if let Some(st) = monitor.try_wait().unwrap() {
            break st;
        }
        if t0.elapsed() > Duration::from_secs(90) {
            let _ = monitor.kill();
            panic!("the resumed monitor still waits 90 s after the loop was gone");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let o = monitor.wait_with_output().unwrap();
    assert!(
        status.success(),
        "{status}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let after: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    assert_eq!(after["end_reason"], "loop-gone", "{after}");
    // The record is the killed monitor's, kept whole: 200 ticks, nothing added.
    assert_eq!(
        read_file(&out.join("samples.bin")).unwrap().len(),
        kept.len()
    );
    assert_eq!(kept.len(), 400);
    assert_eq!(after["samples"], 200, "{after}");
    assert_eq!(after["expected_samples"], 300, "{after}");
}
