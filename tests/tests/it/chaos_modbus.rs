//! A short chaos soak of a Modbus plant (`hil soak --chaos SEED --chaos-device CMD`, 20 s
//! at ×10, a 30 ms period) against `tools/cstr_device.py`, which the soak starts itself:
//! besides the controller and monitor kills, plant stops and malformed setpoints, the
//! device is killed and started again on its port, the link is dropped and stalled. Every
//! fault is injected and recovered from (a Modbus fault at the first good exchange after
//! it); every value written to the device's actuator register, over both of its lives, is
//! finite and inside [u_min, u_max]; the bridge reconnected; every sensor sample is
//! recorded or counted lost.

use hil_monitor::record::{Sample, read_file};
use hil_tests::device::{ensure_pymodbus, free_port, read_written};
use hil_tests::{StackDir, bin, workspace};
use serde_json::Value;
use std::collections::BTreeSet;
use std::process::Command;

fn json(path: &std::path::Path) -> Value {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap()
}

#[test]
fn a_modbus_chaos_soak_rides_through_device_restarts_and_link_faults() {
    ensure_pymodbus();
    let sd = StackDir::new("x", "chaosmb");
    let port = free_port();
    let scenario = sd.dir.join("scenario.toml");
    std::fs::write(
        &scenario,
        format!(
            "name = \"modbus-chaos\"\nsamples = 100\n\
             [controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10.0\n\
             [reference]\nsteps = [{{ t = 0.0, value = 1.0 }}, {{ t = 60.0, value = 2.0 }}]\n\
             [plant]\nkind = \"modbus\"\nx2_range = [-1.0, 8.0]\n\
             [plant.modbus]\nhost = \"127.0.0.1\"\nport = {port}\nunit_id = 1\ntimeout_ms = 10\n\
             backoff_initial_ms = 30\nbackoff_max_ms = 300\nu_min = -2.0\nu_max = 8.0\n\
             y = {{ kind = \"input\", address = 0, type = \"f32\", word_order = \"big\" }}\n\
             u = {{ kind = \"holding\", address = 0, type = \"f32\" }}\n\
             heartbeat = {{ kind = \"holding\", address = 10 }}\n"
        ),
    )
    .unwrap();
    let written = sd.dir.join("device-u.log");
    let device = format!(
        "exec python3 {} {port} --period 0.03 --substeps 10 --log {} --state {}",
        workspace().join("tools/cstr_device.py").display(),
        written.display(),
        sd.dir.join("device-state.json").display()
    );
    let out = sd.dir.join("soak");
    let o = Command::new(bin("hil"))
        .args(["soak", scenario.to_str().unwrap(), "--duration", "20s"])
        .args([
            "--time-scale",
            "10",
            "--chaos",
            "7",
            "--chaos-device",
            &device,
        ])
        .args(["--stack", sd.stack(), "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let (stdout, stderr) = (
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr),
    );
    assert!(o.status.success(), "{stdout}\n{stderr}");

    // Every fault injected and recovered from, the Modbus ones among them.
    let soak = json(&out.join("soak.json"));
    let faults = soak["chaos"]["faults"].as_array().unwrap();
    assert_eq!(faults.len(), 11, "{faults:?}");
    for f in faults {
        assert!(f["skipped"].is_null(), "{f}");
        let r = f["recovery_s"].as_f64();
        assert!(
            r.is_some_and(|r| (0.0..10.0).contains(&r)),
            "no recovery: {f}"
        );
    }
    let kinds: Vec<String> = faults.iter().map(|f| f["kind"].to_string()).collect();
    for kind in ["restart-device", "drop-link", "stall-link"] {
        assert_eq!(
            kinds.iter().filter(|k| k.contains(kind)).count(),
            1,
            "{kind}: {kinds:?}"
        );
    }
    let link = &soak["chaos"]["link"];
    assert_eq!(link["device"], format!("127.0.0.1:{port}"), "{link}");
    assert_eq!(link["device_starts"], 2, "{link}");
    assert!(link["connections"]["dropped"].as_u64() >= Some(1), "{link}");
    let md = std::fs::read_to_string(out.join("soak.md")).unwrap();
    assert!(md.contains("| restart-device |"), "{md}");

    // The actuator register: finite and inside [u_min, u_max] in both lives of the device.
    let u = read_written(&written);
    assert!(u.len() > 300, "{} writes", u.len());
    for (i, v) in u.iter().enumerate() {
        assert!(
            v.is_finite() && (-2.0..=8.0).contains(v),
            "write {i} to the actuator was {v}"
        );
    }
    // The bridge lost the device and reconnected (the restart, the drop, maybe the stall).
    let m = json(&out.join("modbus.json"));
    assert!(m["link"]["reconnects"].as_u64() >= Some(2), "{}", m["link"]);
    assert!(m["counters"]["failed_reads"].as_u64() > Some(0));

    // Sensor samples: recorded and lost together are every number the plant sent.
    let report = json(&out.join("report.json"));
    let mut seqs = BTreeSet::new();
    for r in read_file(&out.join("samples.bin")).unwrap() {
        if let Sample::Sensor(s) = r.sample {
            assert!(seqs.insert(s.seq), "sensor seq {} twice", s.seq);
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
    assert_eq!(seqs.len() as u64, max + 1, "sensor seqs 0..={max}");
    assert_eq!(report["resumes"].as_array().map(Vec::len), Some(2));
    assert_eq!(report["end_reason"], "end-of-run");
}
