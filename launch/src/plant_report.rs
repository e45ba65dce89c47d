//! The plant's own account of a run merged into `report.json` (`plant`, with its `kind`) and
//! `report.md` (a "Plant" section) after the run: for an FMU plant, `fmu.json` (what ran,
//! the plant step's cost, how it ended); for a Modbus plant, `modbus.json` (the device, the
//! bridge's reads and writes, the link's connects and timeouts, the round trips); for an
//! OPC UA plant, `opcua.json` (the same, with the statuses and ages of y).
//!
//! The plant process writes these as it exits, which can be after the monitor wrote its
//! report, so `hil run` merges them once every process has ended.

use std::path::Path;

use anyhow::Context;
use serde_json::Value;

/// The Modbus bridge's exit report in the run directory (written by `hil-plant`).
pub const MODBUS_REPORT_FILE: &str = "modbus.json";

/// Merge the plant's account (`dir/fmu.json`, `dir/modbus.json` or `dir/opcua.json`) into `dir/report.json`
/// (`plant`) and `dir/report.md` (a "Plant" section); nothing to do when either is missing.
pub fn merge(dir: &Path) -> anyhow::Result<bool> {
    let report_p = dir.join("report.json");
    let (kind, account_p, section): (&str, _, fn(&Value) -> String) = {
        let fmu = dir.join(hil_plant::fmu::REPORT_FILE);
        let modbus = dir.join(MODBUS_REPORT_FILE);
        let opcua = dir.join(hil_plant::opcua::REPORT_FILE);
        if fmu.is_file() {
            ("fmu", fmu, markdown)
        } else if modbus.is_file() {
            ("modbus", modbus, modbus_markdown)
        } else if opcua.is_file() {
            ("opcua", opcua, opcua_markdown)
        } else {
            return Ok(false);
        }
    };
    if !report_p.is_file() {
        return Ok(false);
    }
    let read = |p: &Path| -> anyhow::Result<Value> {
        let t =
            std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
        serde_json::from_str(&t).with_context(|| format!("{} is not JSON", p.display()))
    };
    let account = read(&account_p)?;
    let mut report = read(&report_p)?;
    let mut plant = serde_json::Map::new();
    plant.insert("kind".into(), kind.into());
    if let Some(o) = account.as_object() {
        plant.extend(o.clone());
    }
    report["plant"] = Value::Object(plant);
    std::fs::write(&report_p, serde_json::to_string_pretty(&report)? + "\n")
        .with_context(|| format!("cannot write {}", report_p.display()))?;
    let md_p = dir.join("report.md");
    if md_p.is_file() {
        let mut md = std::fs::read_to_string(&md_p)?;
        md.push_str(&section(&account));
        std::fs::write(&md_p, md).with_context(|| format!("cannot write {}", md_p.display()))?;
    }
    Ok(true)
}

/// The "Plant: Modbus device" section of `report.md`, from `modbus.json`: the device, the
/// bridge's counters (ticks), the link's (connections), the round trips (µs).
pub fn modbus_markdown(m: &Value) -> String {
    let n = |v: &Value| v.as_u64().unwrap_or(0);
    let f = |v: &Value| v.as_f64().unwrap_or(0.0);
    let (c, l, r) = (&m["counters"], &m["link"], &m["round_trip_us"]);
    let ticks = n(&c["ticks"]);
    let mut out = format!(
        "\n## Plant: Modbus device\n\nThe plant is the device `{}` (unit {}) over Modbus TCP; these are the bridge's counts (`modbus.json`).\n\n\
         | field link | |\n|---|---:|\n\
         | ticks | {ticks} |\n| good reads | {} |\n| failed reads (link down, timeout, exception) | {} |\n\
         | out-of-range reads | {} |\n| failed writes (command, heartbeat) | {} |\n\
         | commands clamped by the bridge | {} |\n| Modbus exceptions | {} |\n\
         | connects | {} |\n| reconnects | {} |\n| failed connects | {} |\n\
         | connection losses | {} |\n| timeouts | {} |\n\
         | last error | {} |\n",
        m["device"].as_str().unwrap_or("?"),
        n(&m["unit_id"]),
        n(&c["good_reads"]),
        n(&c["failed_reads"]),
        n(&c["out_of_range_reads"]),
        n(&c["failed_writes"]),
        n(&c["clamped_commands"]),
        n(&c["exceptions"]),
        n(&l["connects"]),
        n(&l["reconnects"]),
        n(&l["failed_connects"]),
        n(&l["connection_losses"]),
        n(&l["timeouts"]),
        c["last_error"]
            .as_str()
            .map_or("none".into(), |e| e.replace('|', "\\|")),
    );
    out.push_str(&format!(
        "\nRound trip of a tick's exchange (write u, read y, write the heartbeat), µs:\n\n| p50 | p99 | max | exchanges |\n|---:|---:|---:|---:|\n| {:.0} | {:.0} | {:.0} | {} |\n",
        f(&r["p50"]),
        f(&r["p99"]),
        f(&r["max"]),
        n(&r["count"]),
    ));
    out
}

/// The "Plant: OPC UA server" section of `report.md`, from `opcua.json`.
pub fn opcua_markdown(m: &Value) -> String {
    let n = |v: &Value| v.as_u64().unwrap_or(0);
    let f = |v: &Value| v.as_f64().unwrap_or(0.0);
    let (c, l, r, a) = (
        &m["counters"],
        &m["link"],
        &m["round_trip_us"],
        &m["value_age_us"],
    );
    let statuses = m["statuses"]
        .as_object()
        .map(|o| {
            o.iter()
                .map(|(k, v)| format!("{k} {}", n(v)))
                .collect::<Vec<_>>()
                .join(", ")
        })
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "none".into());
    format!(
        "\n## Plant: OPC UA server\n\nThe plant is the server `{}` ({}); these are the field plant's counts (`opcua.json`).\n\n\
         | field link | |\n|---|---:|\n\
         | ticks | {} |\n| good reads | {} |\n| failed reads (link down, timeout, refusal) | {} |\n\
         | doubtful reads (Bad, Uncertain, older than {} ms) | {} |\n| out-of-range reads | {} |\n\
         | failed writes (command, heartbeat) | {} |\n| commands clamped by the bridge | {} |\n\
         | connects | {} |\n| reconnects | {} |\n| failed connects | {} |\n\
         | connection losses | {} |\n| timeouts | {} |\n| statuses of y | {statuses} |\n\
         | last error | {} |\n\
         \nRound trip of a tick's exchange (write u and the heartbeat, read y) and age of y, µs:\n\n\
         | | p50 | p99 | max | count |\n|---|---:|---:|---:|---:|\n\
         | round trip | {:.0} | {:.0} | {:.0} | {} |\n| age of y | {:.0} | {:.0} | {:.0} | {} |\n",
        m["endpoint"].as_str().unwrap_or("?"),
        m["security"].as_str().unwrap_or("?"),
        n(&c["ticks"]),
        n(&c["good_reads"]),
        n(&c["failed_reads"]),
        f(&m["max_age_ms"]),
        n(&c["doubtful_reads"]),
        n(&c["out_of_range_reads"]),
        n(&c["failed_writes"]),
        n(&c["clamped_commands"]),
        n(&l["connects"]),
        n(&l["reconnects"]),
        n(&l["failed_connects"]),
        n(&l["connection_losses"]),
        n(&l["timeouts"]),
        c["last_error"]
            .as_str()
            .map_or("none".into(), |e| e.replace('|', "\\|")),
        f(&r["p50"]),
        f(&r["p99"]),
        f(&r["max"]),
        n(&r["count"]),
        f(&a["p50"]),
        f(&a["p99"]),
        f(&a["max"]),
        n(&a["count"]),
    )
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_modbus_plant_is_named_with_its_field_link_counters() {
        let d = std::env::temp_dir().join(format!("hil-plant-report-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(
            d.join(MODBUS_REPORT_FILE),
            r#"{"device": "127.0.0.1:5020", "unit_id": 1,
                "counters": {"ticks": 700, "good_reads": 0, "failed_reads": 700, "out_of_range_reads": 0,
                             "failed_writes": 700, "clamped_commands": 0, "exceptions": 0,
                             "last_error": "k = 699: connection refused | os error 111"},
                "link": {"connects": 0, "reconnects": 0, "failed_connects": 9, "connection_losses": 0, "timeouts": 0},
                "round_trip_us": {"p50": 0, "p99": 0, "max": 0, "count": 0},
                "command_write_us": {"p50": 0, "p99": 0, "max": 0, "count": 0}}"#,
        )
        .unwrap();
        std::fs::write(
            d.join("report.json"),
            r#"{"samples": 700, "plant_kind": "modbus"}"#,
        )
        .unwrap();
        std::fs::write(d.join("report.md"), "# Run report: hw\n").unwrap();
        assert!(merge(&d).unwrap());
        let r: Value =
            serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
        assert_eq!(r["plant"]["kind"], "modbus");
        assert_eq!(r["plant"]["counters"]["failed_reads"], 700);
        assert_eq!(r["samples"], 700);
        let md = std::fs::read_to_string(d.join("report.md")).unwrap();
        for needle in [
            "## Plant: Modbus device",
            "The plant is the device `127.0.0.1:5020` (unit 1) over Modbus TCP",
            "| good reads | 0 |",
            "| failed reads (link down, timeout, exception) | 700 |",
            "| failed connects | 9 |",
            "| last error | k = 699: connection refused \\| os error 111 |",
        ] {
            assert!(md.contains(needle), "missing `{needle}` in\n{md}");
        }
        // Without a report there is nothing to merge into.
        std::fs::remove_file(d.join("report.json")).unwrap();
        assert!(!merge(&d).unwrap());
        std::fs::remove_dir_all(&d).unwrap();
    }
}
