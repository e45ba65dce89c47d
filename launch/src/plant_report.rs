//! The plant's own account of a run merged into `report.json` and `report.md` after the
//! run: for an FMU plant, `fmu.json` (what ran, the plant step's cost, how it ended).
//!
//! The plant process writes `fmu.json` as it exits, which can be after the monitor wrote
//! its report, so `hil run` merges the two once every process has ended.

use std::path::Path;

use anyhow::Context;
use serde_json::Value;

/// Merge `dir/fmu.json` into `dir/report.json` (`plant`) and `dir/report.md` (a "Plant"
/// section); nothing to do when either is missing.
pub fn merge(dir: &Path) -> anyhow::Result<bool> {
    let fmu_p = dir.join(hil_plant::fmu::REPORT_FILE);
    let report_p = dir.join("report.json");
    if !fmu_p.is_file() || !report_p.is_file() {
        return Ok(false);
    }
    let read = |p: &Path| -> anyhow::Result<Value> {
        let t =
            std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
        serde_json::from_str(&t).with_context(|| format!("{} is not JSON", p.display()))
    };
    let fmu = read(&fmu_p)?;
    let mut report = read(&report_p)?;
    let mut plant = serde_json::Map::new();
    plant.insert("kind".into(), "fmu".into());
    if let Some(o) = fmu.as_object() {
        plant.extend(o.clone());
    }
    report["plant"] = Value::Object(plant);
    std::fs::write(&report_p, serde_json::to_string_pretty(&report)? + "\n")
        .with_context(|| format!("cannot write {}", report_p.display()))?;
    let md_p = dir.join("report.md");
    if md_p.is_file() {
        let mut md = std::fs::read_to_string(&md_p)?;
        md.push_str(&markdown(&fmu));
        std::fs::write(&md_p, md).with_context(|| format!("cannot write {}", md_p.display()))?;
    }
    Ok(true)
}

/// The "Plant: FMU" section of `report.md`.
pub fn markdown(fmu: &Value) -> String {
    let s = |k: &str| fmu[k].as_str().unwrap_or("—").to_string();
    let step = &fmu["plant_step_us"];
    let n = |v: &Value| v.as_f64().unwrap_or(0.0);
    let record = fmu["record"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(Value::as_str)
                .map(|r| format!("`{r}`"))
                .collect::<Vec<_>>()
                .join(", ")
        })
        .filter(|r| !r.is_empty())
        .unwrap_or_else(|| "none".into());
    let mut out = format!(
        "\n## Plant: FMU\n\n| | |\n|---|---|\n| model | {} (`{}`) |\n| FMI version | {} |\n| generating tool | {} |\n| GUID / instantiation token | `{}` |\n| file | `{}` |\n| SHA-256 | `{}` |\n| u → | `{}` |\n| y ← | `{}` |\n| recorded (fmu_outputs.csv) | {record} |\n| DoStep calls per period | {} of {} s |\n\n",
        s("model_name"),
        s("model_identifier"),
        s("fmi_version"),
        s("generation_tool"),
        s("guid"),
        s("file"),
        s("sha256"),
        s("input"),
        s("output"),
        fmu["steps_per_period"].as_u64().unwrap_or(1),
        n(&fmu["step_size_s"]),
    );
    out.push_str(&format!(
        "Plant step (the DoStep calls of one tick), µs:\n\n| p50 | p99 | p99.9 | max | ticks | slower than the period |\n|---:|---:|---:|---:|---:|---:|\n| {:.1} | {:.1} | {:.1} | {:.1} | {} | {} |\n",
        n(&step["p50"]),
        n(&step["p99"]),
        n(&step["p999"]),
        n(&step["max"]),
        step["count"].as_u64().unwrap_or(0),
        fmu["steps_slower_than_period"].as_u64().unwrap_or(0),
    ));
    if let Some(f) = fmu["failure"].as_object() {
        out.push_str(&format!(
            "\n**The FMU failed at tick {}**: {} returned {}{}. Under FMI an instance cannot go on after an error: the run ended there.\n",
            f.get("k").and_then(Value::as_u64).unwrap_or(0),
            f.get("function").and_then(Value::as_str).unwrap_or("?"),
            f.get("status").and_then(Value::as_str).unwrap_or("?"),
            f.get("last_log")
                .and_then(Value::as_str)
                .map(|l| format!("; the FMU's last message: {l}"))
                .unwrap_or_default()
        ));
    }
    out
}
