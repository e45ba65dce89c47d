//! The monitor host's report of a stack split across hosts: its bridge's account
//! (`bridge.json`) merged into `report.json` and `report.md` after the run.
//!
//! `report.json` gets `latency.network_hop_us` (per sample kind the monitor's host
//! received: the hop from the origin bridge to this host, on this host's clock after the
//! offset correction) and `network` (the whole `bridge.json`: counts and drops by cause,
//! the origin hosts' shared-memory hop, each peer's clock offset with its uncertainty and
//! outages). The other hosts' `bridge.json` stay in their own run directories; the
//! commands' network hop, for instance, is measured on the plant's host.
//!
//! When plant and controller run on different hosts, the monitor's sensor-to-command
//! latency (`command.t_send_ns − sensor.t_pub_ns`) subtracts stamps of two clocks. The merge
//! recomputes it from `samples.bin` with each stamp moved to this host's clock by the
//! offset estimate of its time (the bridge's `clock_series`, interpolated), and replaces
//! `latency.sensor_to_command_us` with it; the raw figure is kept as
//! `latency.sensor_to_command_raw_us` and the bound on the correction's error (the sum of
//! the two offsets' uncertainties) as `latency.sensor_to_command_clock_uncertainty_us`.

use std::path::Path;

use anyhow::Context;
use serde_json::Value;

/// Where the stamps of the sensor and of the command were made, seen from the monitor's
/// host: `None` for this host, or the peer host's name.
#[derive(Debug, Clone, Default)]
pub struct StampHosts {
    /// The plant's host.
    pub plant: Option<String>,
    /// The controller's host.
    pub controller: Option<String>,
}

/// One peer's offset over time: (local ns, offset ns, uncertainty ns), in time order.
type Series = Vec<(u64, i64, u64)>;

fn series_of(bridge: &Value, host: &str) -> Series {
    bridge["peers"][host]["clock_series"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|e| Some((e[0].as_u64()?, e[1].as_i64()?, e[2].as_u64()?)))
                .collect()
        })
        .unwrap_or_default()
}

/// The offset at local time `t` (peer clock − local), interpolated between the two entries
/// around it (the first or last one outside the series), with its uncertainty.
pub fn offset_at(series: &[(u64, i64, u64)], t: u64) -> Option<(i64, u64)> {
    let i = series.partition_point(|e| e.0 <= t);
    match (i.checked_sub(1).map(|j| series[j]), series.get(i)) {
        (Some(a), Some(b)) if b.0 > a.0 => {
            let f = (t - a.0) as f64 / (b.0 - a.0) as f64;
            let off = a.1 as f64 + f * (b.1 - a.1) as f64;
            Some((off.round() as i64, a.2.max(b.2)))
        }
        (Some(a), _) => Some((a.1, a.2)),
        (None, Some(b)) => Some((b.1, b.2)),
        (None, None) => None,
    }
}

/// The sensor-to-command latency of `dir/samples.bin` with each stamp on this host's clock.
fn corrected_sensor_to_command(
    dir: &Path,
    bridge: &Value,
    hosts: &StampHosts,
) -> anyhow::Result<Option<(hil_common::histogram::Summary, f64, u64)>> {
    use hil_common::histogram::{LatencyHistogram, Unit};
    use hil_monitor::record::Sample;
    if hosts.plant == hosts.controller {
        return Ok(None);
    }
    let series = |h: &Option<String>| h.as_deref().map(|h| series_of(bridge, h));
    let (sp, sc) = (series(&hosts.plant), series(&hosts.controller));
    let to_local = |s: &Option<Series>, t: u64| -> Option<(i128, u64)> {
        match s {
            None => Some((t as i128, 0)),
            Some(s) => {
                // The stamp is on the peer's clock; its local time is about t − offset.
                let (o, u) = offset_at(s, t)?;
                let local = t as i128 - o as i128;
                let (o, u2) = offset_at(s, local.max(0) as u64)?;
                Some((t as i128 - o as i128, u.max(u2)))
            }
        }
    };
    let records = match hil_monitor::record::read_file(&dir.join("samples.bin")) {
        Ok(r) => r,
        Err(_) => return Ok(None),
    };
    let mut pub_at = std::collections::HashMap::new();
    let mut hist = LatencyHistogram::new(hil_common::histogram::DEFAULT_MAX_NS);
    let mut worst_u = 0u64;
    let mut skipped = 0u64;
    for r in &records {
        match r.sample {
            Sample::Sensor(s) => {
                pub_at.insert(s.k, s.t_pub_ns);
            }
            Sample::Command(c) => {
                let Some(&t_pub) = pub_at.get(&c.k) else {
                    continue;
                };
                match (to_local(&sp, t_pub), to_local(&sc, c.t_send_ns)) {
                    (Some((p, up)), Some((s, us))) => {
                        worst_u = worst_u.max(up + us);
                        let d = (s - p).clamp(i64::MIN as i128, i64::MAX as i128) as i64;
                        hist.record_signed(d);
                    }
                    _ => skipped += 1,
                }
            }
            _ => {}
        }
    }
    Ok(Some((
        hist.summary(Unit::Us),
        worst_u as f64 * 1e-3,
        skipped,
    )))
}

/// Merge `dir/bridge.json` into `dir/report.json` and `dir/report.md` (see the module
/// docs); nothing to do when either is missing.
pub fn merge(dir: &Path, hosts: &StampHosts) -> anyhow::Result<bool> {
    let (bridge_p, report_p) = (dir.join("bridge.json"), dir.join("report.json"));
    if !bridge_p.is_file() || !report_p.is_file() {
        return Ok(false);
    }
    let read = |p: &Path| -> anyhow::Result<Value> {
        let t =
            std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
        serde_json::from_str(&t).with_context(|| format!("{} is not JSON", p.display()))
    };
    let mut bridge = read(&bridge_p)?;
    let mut report = read(&report_p)?;
    let moved = classify_link_outages(&mut report, &mut bridge, hosts.plant.is_none());
    let mut hops = serde_json::Map::new();
    if let Some(rx) = bridge["received"].as_object() {
        for (k, r) in rx {
            hops.insert(k.clone(), r["network_hop_us"].clone());
        }
    }
    let corrected = corrected_sensor_to_command(dir, &bridge, hosts)?;
    if let Some(lat) = report.get_mut("latency").and_then(Value::as_object_mut) {
        lat.insert("network_hop_us".into(), Value::Object(hops));
        if let Some((summary, u_us, skipped)) = &corrected {
            if let Some(raw) = lat.get("sensor_to_command_us").cloned() {
                lat.insert("sensor_to_command_raw_us".into(), raw);
            }
            lat.insert(
                "sensor_to_command_us".into(),
                serde_json::to_value(summary)?,
            );
            lat.insert(
                "sensor_to_command_clock_uncertainty_us".into(),
                (*u_us).into(),
            );
            lat.insert(
                "sensor_to_command_uncorrected_rows".into(),
                (*skipped).into(),
            );
        }
    }
    report["network"] = bridge.clone();
    std::fs::write(&report_p, serde_json::to_string_pretty(&report)? + "\n")
        .with_context(|| format!("cannot write {}", report_p.display()))?;
    let md_p = dir.join("report.md");
    if md_p.is_file() {
        let mut md = std::fs::read_to_string(&md_p)?;
        if moved > 0
            && let Ok(w) = serde_json::from_value::<hil_monitor::recorder::TripCauses>(
                report["watchdog_trips_by_cause"].clone(),
            )
        {
            md = md
                .lines()
                .map(|l| {
                    if l.starts_with("| watchdog trips |") {
                        hil_monitor::report::watchdog_row(&w)
                    } else {
                        l.to_string()
                    }
                })
                .collect::<Vec<_>>()
                .join("\n")
                + "\n";
        }
        md.push_str(&markdown(&bridge));
        if let Some((c, u_us, _)) = &corrected {
            md.push_str(&format!(
                "\nSensor to command across the two hosts, each stamp moved to this host's clock: p50 {:.0} µs, p99 {:.0} µs, max {:.0} µs over {} ticks, exact to within ±{:.0} µs (the two clock offsets' uncertainties); the latency table above subtracts stamps of two clocks.\n",
                c.p50, c.p99, c.max, c.count, u_us
            ));
        }
        std::fs::write(&md_p, md).with_context(|| format!("cannot write {}", md_p.display()))?;
    }
    Ok(true)
}

/// The bridges' outage record against the run: an outage of a peer that began once the
/// plant had published its last sample and never ended is that host's end of the run, not
/// an outage, and is dropped from the record (kept as `departed_at_end_ns`). With the plant
/// on this host (its stamps and the outages are of this host's clock), a watchdog trip
/// whose miss run overlaps an outage is moved from `controller_stall` or `unexplained` to
/// `link` (a plant stall stays one); an outage counts from a link lease
/// ([`LINK_LEASE_MS`](hil_common::launchfile::LINK_LEASE_MS)) before the bridge recorded
/// it, as the bridge notices a cut that much later. Returns how many trips were moved.
fn classify_link_outages(report: &mut Value, bridge: &mut Value, plant_here: bool) -> u64 {
    let run_end = report["last_sensor_pub_ns"].as_u64();
    let mut spans: Vec<(u64, u64)> = Vec::new();
    if let Some(peers) = bridge["peers"].as_object_mut() {
        for p in peers.values_mut() {
            let Some(list) = p["outages"].as_array().cloned() else {
                continue;
            };
            let (mut kept, mut departed) = (Vec::new(), None);
            for o in list {
                let lost = o["lost_ns"].as_u64().unwrap_or(0);
                let back = o["back_ns"].as_u64();
                if back.is_none() && run_end.is_some_and(|end| lost >= end) {
                    departed = Some(lost);
                } else {
                    // The bridge noticed the loss up to a link lease after the cut.
                    let lease_ns = hil_common::launchfile::LINK_LEASE_MS * 1_000_000;
                    spans.push((lost.saturating_sub(lease_ns), back.unwrap_or(u64::MAX)));
                    kept.push(o);
                }
            }
            p["outages"] = Value::Array(kept);
            if let Some(t) = departed {
                p["departed_at_end_ns"] = t.into();
            }
        }
    }
    if !plant_here || spans.is_empty() {
        return 0;
    }
    let w = &mut report["watchdog_trips_by_cause"];
    let Some(windows) = w["windows"].as_array_mut() else {
        return 0;
    };
    let mut moved: Vec<String> = Vec::new();
    for t in windows.iter_mut() {
        let (from, to) = (
            t["from_ns"].as_u64().unwrap_or(0),
            t["to_ns"].as_u64().unwrap_or(0),
        );
        let cause = t["cause"].as_str().unwrap_or("").to_string();
        if (cause == "controller_stall" || cause == "unexplained")
            && spans.iter().any(|&(lost, back)| lost < to && from < back)
        {
            t["cause"] = "link".into();
            moved.push(cause);
        }
    }
    for cause in &moved {
        let n = w[cause.as_str()].as_u64().unwrap_or(0);
        w[cause.as_str()] = n.saturating_sub(1).into();
    }
    let link = w["link"].as_u64().unwrap_or(0) + moved.len() as u64;
    w["link"] = link.into();
    moved.len() as u64
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or(0.0)
}

fn count(v: &Value) -> u64 {
    v.as_u64().unwrap_or(0)
}

/// The "Across hosts" section of `report.md`.
pub fn markdown(bridge: &Value) -> String {
    let mut s = format!(
        "\n## Across hosts (the bridge of {})\n\n| kind received | forwarded | malformed | oversized | wrong kind | repeated | network hop p50 / p99 / max (µs) | origin shared memory p50 / p99 (µs) |\n|---|---:|---:|---:|---:|---:|---|---|\n",
        bridge["host"].as_str().unwrap_or("?")
    );
    if let Some(rx) = bridge["received"].as_object() {
        for (k, r) in rx {
            let h = &r["network_hop_us"];
            let o = &r["origin_shm_hop_us"];
            s.push_str(&format!(
                "| {k} | {} | {} | {} | {} | {} | {:.0} / {:.0} / {:.0} | {:.0} / {:.0} |\n",
                count(&r["forwarded"]),
                count(&r["malformed"]),
                count(&r["oversized"]),
                count(&r["wrong_kind"]),
                count(&r["repeated"]),
                num(&h["p50"]),
                num(&h["p99"]),
                num(&h["max"]),
                num(&o["p50"]),
                num(&o["p99"]),
            ));
        }
    }
    s.push_str(
        "\n| kind sent | forwarded | dropped: queue full | put errors |\n|---|---:|---:|---:|\n",
    );
    if let Some(tx) = bridge["sent"].as_object() {
        for (k, c) in tx {
            s.push_str(&format!(
                "| {k} | {} | {} | {} |\n",
                count(&c["forwarded"]),
                count(&c["dropped_queue_full"]),
                count(&c["put_errors"])
            ));
        }
    }
    s.push_str("\n| peer | clock offset (ms, peer − here) | uncertainty (µs) | exchanges | outages |\n|---|---:|---:|---:|---:|\n");
    if let Some(peers) = bridge["peers"].as_object() {
        for (h, p) in peers {
            s.push_str(&format!(
                "| {h} | {:+.3} | {:.1} | {} | {} |\n",
                num(&p["clock_offset_ns"]) * 1e-6,
                num(&p["clock_uncertainty_ns"]) * 1e-3,
                count(&p["clock_exchanges"]),
                p["outages"].as_array().map_or(0, Vec::len)
            ));
        }
    }
    s.push_str(
        "\nThe network hop runs from the origin host's bridge to this host's, on this host's clock (the peer's stamps moved by the estimated offset, so each hop is exact to within the offset's uncertainty). Sensor-to-command latencies that span two hosts mix two clocks; see docs/multihost.md.\n",
    );
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trips_in_a_link_outage_are_the_links_and_a_peers_end_is_no_outage() {
        let mut report: Value = serde_json::from_str(
            r#"{"last_sensor_pub_ns": 10000,
                "watchdog_trips_by_cause": {"trips": 3, "plant_stall": 1, "controller_stall": 1,
                  "unexplained": 1, "unclassified": 0, "windows": [
                    {"from_ns": 1000, "to_ns": 1200, "cause": "controller_stall"},
                    {"from_ns": 1100, "to_ns": 1300, "cause": "plant_stall"},
                    {"from_ns": 5000, "to_ns": 5200, "cause": "unexplained"}]}}"#,
        )
        .unwrap();
        let mut bridge: Value = serde_json::from_str(
            r#"{"peers": {"target": {"outages": [
                {"lost_ns": 900, "back_ns": 1500},
                {"lost_ns": 10500, "back_ns": null}]}}}"#,
        )
        .unwrap();
        // The plant on another host: its stamps are another clock, nothing is moved.
        let (mut r2, mut b2) = (report.clone(), bridge.clone());
        assert_eq!(classify_link_outages(&mut r2, &mut b2, false), 0);
        assert_eq!(
            b2["peers"]["target"]["outages"].as_array().unwrap().len(),
            1
        );
        assert_eq!(classify_link_outages(&mut report, &mut bridge, true), 1);
        let w = &report["watchdog_trips_by_cause"];
        assert_eq!(
            (
                w["controller_stall"].as_u64(),
                w["plant_stall"].as_u64(),
                w["unexplained"].as_u64(),
                w["link"].as_u64()
            ),
            (Some(0), Some(1), Some(1), Some(1))
        );
        assert_eq!(w["windows"][0]["cause"], "link");
        let p = &bridge["peers"]["target"];
        assert_eq!(p["outages"].as_array().unwrap().len(), 1, "{p}");
        assert_eq!(p["departed_at_end_ns"], 10500);
    }

    #[test]
    fn the_offset_is_interpolated_between_estimates_and_held_outside() {
        let s = vec![(1_000, 100, 5), (2_000, 300, 7)];
        assert_eq!(offset_at(&s, 1_500), Some((200, 7)));
        assert_eq!(offset_at(&s, 1_000), Some((100, 7)));
        assert_eq!(offset_at(&s, 500), Some((100, 5)));
        assert_eq!(offset_at(&s, 9_000), Some((300, 7)));
        assert_eq!(offset_at(&[], 9_000), None);
    }

    #[test]
    fn the_markdown_names_every_kind_and_peer() {
        let b: Value = serde_json::from_str(
            r#"{"host":"sim-pc","received":{"command":{"forwarded":5,"malformed":2,"oversized":0,"wrong_kind":0,"repeated":1,
            "network_hop_us":{"p50":80,"p99":300,"max":900},"origin_shm_hop_us":{"p50":10,"p99":40}}},
            "sent":{"sensor":{"forwarded":6,"dropped_queue_full":0,"put_errors":0}},
            "peers":{"target":{"clock_offset_ns":1500000,"clock_uncertainty_ns":40000,"clock_exchanges":9,"outages":[{}]}}}"#,
        )
        .unwrap();
        let md = markdown(&b);
        // The first column is the sample kind, labelled as such.
        assert!(
            md.contains("| kind received | forwarded | malformed |"),
            "{md}"
        );
        assert!(
            md.contains("| kind sent | forwarded | dropped: queue full |"),
            "{md}"
        );
        assert!(
            md.contains("| command | 5 | 2 | 0 | 0 | 1 | 80 / 300 / 900 | 10 / 40 |"),
            "{md}"
        );
        assert!(md.contains("| sensor | 6 | 0 | 0 |"), "{md}");
        assert!(md.contains("| target | +1.500 | 40.0 | 9 | 1 |"), "{md}");
    }
}
