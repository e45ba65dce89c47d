//! A short chaos soak (`hil soak --chaos SEED`, 20 s at 1 ms per tick, fixed seed): two
//! controller kills, two monitor kills, two plant stops, two bursts of malformed setpoints.
//! Every fault is listed with its tick and recovery; the killed monitor came back on the
//! same samples.bin, so the one report covers the whole run; every sensor sample the plant
//! published is recorded or counted lost by sequence number; no non-finite or out-of-range
//! value reached the actuator; every malformed setpoint was refused; the loop resumed after
//! every fault.

use hil_monitor::record::{Sample, read_file};
use hil_tests::{StackDir, bin};
use serde_json::Value;
use std::collections::BTreeSet;
use std::process::Command;

#[test]
fn a_chaos_soak_loses_nothing_uncounted_and_recovers_from_every_fault() {
    let sd = StackDir::new("c", "chaos");
    let scenario = sd.fig4_scenario(2000, "[plant]\nu_range = [-2.0, 8.0]\n");
    let out = sd.dir.join("soak");
    let o = Command::new(bin("hil"))
        .args(["soak", scenario.to_str().unwrap(), "--duration", "20s"])
        .args([
            "--time-scale",
            "300",
            "--chaos",
            "7",
            "--stack",
            sd.stack(),
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(o.status.success(), "{stdout}\n{stderr}");

    // Every fault injected, with its tick and a recovery.
    let soak: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("soak.json")).unwrap()).unwrap();
    assert_eq!(soak["chaos"]["seed"], 7);
    let faults = soak["chaos"]["faults"].as_array().unwrap();
    assert_eq!(faults.len(), 8, "{faults:?}");
    for f in faults {
        assert!(f["skipped"].is_null(), "{f}");
        assert!(f["tick"].as_u64().is_some(), "{f}");
        let r = f["recovery_s"].as_f64();
        assert!(
            r.is_some_and(|r| (0.0..5.0).contains(&r)),
            "the loop did not resume: {f}"
        );
    }
    let kinds: Vec<String> = faults.iter().map(|f| f["kind"].to_string()).collect();
    assert_eq!(
        kinds
            .iter()
            .filter(|k| k.contains("kill-controller"))
            .count(),
        2
    );
    assert_eq!(kinds.iter().filter(|k| k.contains("stop-plant")).count(), 2);
    assert_eq!(
        kinds.iter().filter(|k| k.contains("kill-monitor")).count(),
        2
    );
    let md = std::fs::read_to_string(out.join("soak.md")).unwrap();
    assert!(
        md.contains("## Chaos (seed 7)")
            && md.contains("| kill-controller |")
            && md.contains("| kill-monitor |"),
        "{md}"
    );

    // Sensor samples: recorded and lost together are every number the plant sent.
    let report: Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("report.json")).unwrap()).unwrap();
    let recs = read_file(&out.join("samples.bin")).unwrap();
    let mut seqs = BTreeSet::new();
    let (mut applied, mut commands) = (0u64, 0u64);
    for r in &recs {
        match r.sample {
            Sample::Sensor(s) => {
                assert!(seqs.insert(s.seq), "sensor seq {} twice", s.seq);
                // The actuator: finite and within plant.u_range, whatever came in.
                assert!(
                    s.u_applied.is_finite() && (-2.0..=8.0).contains(&s.u_applied),
                    "u_applied = {} at k = {}",
                    s.u_applied,
                    s.k
                );
                applied += 1;
            }
            Sample::Command(_) => commands += 1,
            _ => {}
        }
    }
    for r in report["lost_ranges"]["sensor"]["ranges"]
        .as_array()
        .cloned()
        .unwrap_or_default()
    {
        for s in r[0].as_u64().unwrap()..=r[1].as_u64().unwrap() {
            assert!(seqs.insert(s), "seq {s} both recorded and lost");
        }
    }
    let max = *seqs.last().unwrap();
    assert_eq!(
        seqs.len() as u64,
        max + 1,
        "sensor seqs 0..={max} not all accounted for"
    );
    assert_eq!(
        report["services"]["sensor"]["received"].as_u64().unwrap()
            + report["services"]["sensor"]["lost"].as_u64().unwrap(),
        max + 1
    );
    assert!(
        applied > 10_000 && commands > 10_000,
        "{applied} {commands}"
    );
    // The monitor was back within its restart window each time (hil_common::services::
    // MONITOR_RESTART_S, 2 s; it takes well under a second): the history it took covered the
    // outage, and no sensor sample, command or stats sample is lost.
    let period_ticks = |s: f64| (s / 0.001).ceil() as u64;
    let monitor_back_in_time = faults
        .iter()
        .filter(|f| f["kind"].to_string().contains("kill-monitor"))
        .all(|f| f["recovery_s"].as_f64().unwrap() < 1.5);
    if monitor_back_in_time {
        assert_eq!(report["lost_samples"], 0, "{}", report["lost_ranges"]);
    } else {
        eprintln!("a monitor took over 1.5 s to come back; losses are not asserted: {faults:?}");
    }
    // The ticks no controller answered lie inside the two controller outages, and are not
    // lost samples but commands never produced.
    let outages: Vec<(u64, u64)> = faults
        .iter()
        .filter(|f| f["kind"].to_string().contains("kill-controller"))
        .map(|f| {
            let k = f["tick"].as_u64().unwrap();
            (k, k + period_ticks(f["recovery_s"].as_f64().unwrap() + 1.0))
        })
        .collect();
    let np = &report["commands_not_produced"];
    assert!(np["ticks"].as_u64().unwrap() > 0, "{np}");
    let mut np_ticks = 0;
    for r in np["ranges"].as_array().unwrap() {
        let (a, b) = (r[0].as_u64().unwrap(), r[1].as_u64().unwrap());
        np_ticks += b - a + 1;
        assert!(
            outages
                .iter()
                .any(|&(k, end)| a + 50 >= k && a <= end && b <= end),
            "not-produced ticks {a}..={b} outside the controller outages {outages:?}"
        );
    }
    assert_eq!(np["ticks"].as_u64(), Some(np_ticks), "{np}");
    // The controller was restarted twice; its commands are counted per instance.
    assert_eq!(
        report["services"]["command"]["restarts"], 2,
        "{}",
        report["services"]
    );
    // Both bursts (5 values each) refused by the controller, none applied.
    assert_eq!(
        report["processes"]["controller"]["totals"]["rejected_inputs"], 10,
        "{}",
        report["processes"]["controller"]
    );
    assert_eq!(report["diverged_at_s"], Value::Null);

    // The monitor came back twice on the same record, and its report is the whole run's:
    // from tick 0 (recorded by the first monitor) to END_OF_RUN (by the last).
    let resumes = report["resumes"].as_array().expect("report.json resumes");
    assert_eq!(resumes.len(), 2, "{resumes:?}");
    assert!(resumes[0]["records"].as_u64().unwrap() > 0);
    assert!(resumes[1]["records"].as_u64() > resumes[0]["records"].as_u64());
    assert_eq!(
        report["end_reason"], "end-of-run",
        "{}",
        report["end_reason"]
    );
    assert!(seqs.contains(&0));
    let first_k = recs.iter().find_map(|r| match r.sample {
        Sample::Sensor(s) => Some(s.k),
        _ => None,
    });
    assert_eq!(first_k, Some(0));
    let monitor = soak["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["process"] == "hil-monitor")
        .unwrap();
    assert_eq!(monitor["pids"].as_array().unwrap().len(), 3, "{monitor}");
    assert!(stdout.contains("monitor restarted"), "{stdout}");
}

#[test]
fn a_chaos_device_without_a_modbus_plant_is_refused_before_anything_starts() {
    let sd = StackDir::new("c", "chaosdev");
    let scenario = sd.fig4_scenario(100, "");
    let out = sd.dir.join("soak");
    let o = Command::new(bin("hil"))
        .args(["soak", scenario.to_str().unwrap(), "--duration", "2s"])
        .args(["--chaos", "1", "--chaos-device", "sleep 60", "--stack"])
        .arg(sd.stack())
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{stderr}");
    assert!(
        stderr.contains("field `--chaos-device` = \"sleep 60\": needs a scenario whose plant is kind = \"modbus\""),
        "{stderr}"
    );
    assert!(!out.exists(), "a refused soak wrote {}", out.display());
    // Without --chaos it is refused by the command line itself.
    let o = Command::new(bin("hil"))
        .args(["soak", scenario.to_str().unwrap(), "--duration", "2s"])
        .args(["--chaos-device", "sleep 60"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--chaos"));
}
