//! `hil probe modbus://HOST[:PORT] --map FILE`: read the mapped signals of a Modbus device
//! once and print raw registers and engineering values, to commission a register map by
//! hand.
//!
//! The URL's host and port replace the map's. Nothing is written: `u` and
//! the heartbeat are read back from their holding registers. A batch that failed on the link
//! (no answer within the map's `timeout_ms`, connection refused or broken) is tried again,
//! up to `--attempts` times, after the map's backoff; each failed attempt is named on
//! stderr, stdout shows the last. Exit 0 when every read of an attempt succeeded, 1
//! otherwise.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use hil_common::modbus_map::{DataType, ModbusSpec, SignalSpec, WordOrder};
use hil_plant::field::backoff::Backoff;
use hil_plant::modbus::codec::{decode, raw_from_words};
use hil_plant::modbus::link::{Link, LinkError, Op, OpError};

use super::Args;

/// Standard Modbus TCP port.
const MODBUS_PORT: u16 = 502;

/// What one batch of reads returned.
type Results = Vec<Result<Vec<u16>, OpError>>;

/// Run `ops` once the link's backoff allows an attempt (a link taken down by the previous
/// attempt refuses a batch until then); returns the results and how long that batch took.
fn run_when_ready(link: &mut Link, ops: &[Op]) -> (Results, Duration) {
    loop {
        let t0 = Instant::now();
        let results = link.run(ops);
        match results.first() {
            Some(Err(OpError::Link(LinkError::Backoff { retry_in_ms, .. }))) => {
                std::thread::sleep(Duration::from_secs_f64(retry_in_ms / 1e3 + 1e-3));
            }
            _ => return (results, t0.elapsed()),
        }
    }
}

/// The link error of a batch worth another attempt, if any.
fn link_failure(results: &Results) -> Option<&LinkError> {
    results.iter().find_map(|r| match r {
        Err(OpError::Link(e)) => Some(e),
        _ => None,
    })
}

/// `modbus://HOST[:PORT]` → (host, port).
fn parse_device(url: &str) -> anyhow::Result<(String, u16)> {
    let Some(rest) = url.strip_prefix("modbus://") else {
        bail!("device `{url}`: expected modbus://HOST[:PORT]");
    };
    let rest = rest.trim_end_matches('/');
    let (host, port) = match rest.rsplit_once(':') {
        Some((h, p)) if !h.is_empty() && !p.contains(']') => {
            let port: u16 = p
                .parse()
                .ok()
                .filter(|&p| p > 0)
                .with_context(|| format!("device `{url}`: port `{p}` is not 1..=65535"))?;
            (h, port)
        }
        _ => (rest, MODBUS_PORT),
    };
    let host = host.trim_start_matches('[').trim_end_matches(']');
    if host.is_empty() {
        bail!("device `{url}`: no host");
    }
    Ok((host.to_string(), port))
}

/// The map in `path` (see [`super::plant_table`]).
fn load_map(path: &std::path::Path) -> anyhow::Result<ModbusSpec> {
    super::plant_table(
        path,
        "modbus",
        |sc| sc.plant.modbus,
        |text, origin| Ok(ModbusSpec::from_toml_str(text, origin)?),
    )
}

fn describe(spec: &SignalSpec) -> String {
    let r = spec.registers();
    let regs = if r.len() == 1 {
        format!("{}", r.start)
    } else {
        format!("{}..={}", r.start, r.end - 1)
    };
    let order = match (spec.data_type.words(), spec.word_order) {
        (1, _) => "",
        (_, WordOrder::Big) => " big",
        (_, WordOrder::Little) => " little",
    };
    format!(
        "{:<8} {:<8} {}{}",
        spec.kind.as_str(),
        regs,
        spec.data_type.as_str(),
        order
    )
}

/// `hil probe modbus://…`.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let (host, port) = parse_device(&args.device)?;
    let Some(map) = &args.map else {
        bail!(
            "command line: field `--map` = (missing): a Modbus probe reads the signals of a register map (a scenario, a launch file or a map file)"
        );
    };
    if args.browse.is_some() {
        bail!(
            "command line: field `--browse`: lists the children of an OPC UA node; a Modbus device has no address space to browse"
        );
    }
    let mut spec = load_map(map)?;
    spec.host = host;
    spec.port = port;
    spec.validate(&args.device, "")?;
    let ms = |v: f64| Duration::from_secs_f64(v / 1e3);
    let mut link = Link::new(
        &spec.host,
        spec.port,
        spec.unit_id,
        ms(spec.timeout_ms),
        Backoff::new(ms(spec.backoff_initial_ms), ms(spec.backoff_max_ms)),
    )?;
    let mut signals = vec![("y", spec.y), ("u", spec.u)];
    match spec.heartbeat {
        Some(h) => signals.push((
            "heartbeat",
            SignalSpec {
                kind: h.kind,
                address: h.address,
                data_type: DataType::U16,
                word_order: WordOrder::Big,
                scale: 1.0,
                offset: 0.0,
            },
        )),
        None => {
            println!("the map has no heartbeat register: the device cannot notice a dead bridge")
        }
    }
    let ops: Vec<Op> = signals
        .iter()
        .map(|(_, s)| Op::Read {
            kind: s.kind,
            address: s.address,
            count: s.data_type.words(),
        })
        .collect();
    println!(
        "device {} unit {}, timeout {} ms",
        link.addr(),
        spec.unit_id,
        spec.timeout_ms
    );
    let mut attempt = 1;
    let (results, elapsed_us) = loop {
        let (results, took) = run_when_ready(&mut link, &ops);
        let elapsed_us = took.as_secs_f64() * 1e6;
        match link_failure(&results) {
            Some(e) if attempt < args.attempts => {
                eprintln!(
                    "hil probe: attempt {attempt} of {}: {e}; trying again",
                    args.attempts
                );
                attempt += 1;
            }
            _ => break (results, elapsed_us),
        }
    };
    let mut failed = 0;
    for ((name, s), result) in signals.iter().zip(results) {
        let head = format!("{name:<10} {}", describe(s));
        match result {
            Ok(words) if words.len() == usize::from(s.data_type.words()) => {
                let hex: Vec<String> = words.iter().map(|w| format!("0x{w:04X}")).collect();
                println!(
                    "{head:<40} raw [{}] = {}  →  {} = {}  (scale {}, offset {})",
                    hex.join(" "),
                    raw_from_words(s, &words),
                    name,
                    decode(s, &words),
                    s.scale,
                    s.offset
                );
            }
            Ok(words) => {
                failed += 1;
                println!(
                    "{head:<40} answered {} registers, {} expected",
                    words.len(),
                    s.data_type.words()
                );
            }
            Err(e) => {
                failed += 1;
                println!("{head:<40} FAILED: {e}");
            }
        }
    }
    println!(
        "limits     u in [{}, {}] (engineering units)",
        spec.u_min, spec.u_max
    );
    println!("round trip {elapsed_us:.0} µs for {} reads", ops.len());
    if attempt > 1 {
        eprintln!(
            "hil probe: {} on attempt {attempt} of {}",
            if failed == 0 { "answered" } else { "failed" },
            args.attempts
        );
    }
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shipped(name: &str) -> std::path::PathBuf {
        std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../scenarios")
            .join(name)
    }

    #[test]
    fn the_map_comes_from_a_launch_file_a_scenario_or_a_map_file() {
        let from_scenario = load_map(&shipped("hw/cstr_device.toml")).unwrap();
        let from_launch = load_map(&shipped("hw/cstr_device-launch.toml")).unwrap();
        assert_eq!(from_launch, from_scenario);
        assert_eq!((from_launch.port, from_launch.timeout_ms), (5020, 10.0));
        // A launch file of an emulated plant says which scenario has no map.
        let e = load_map(&shipped("launch/rig1.toml"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("rig1.toml: its scenario")
                && e.contains("fig4.toml has no [plant.modbus] table (plant kind `cstr`)"),
            "{e}"
        );
    }

    #[test]
    fn device_urls() {
        assert_eq!(
            parse_device("modbus://127.0.0.1:5020").unwrap(),
            ("127.0.0.1".into(), 5020)
        );
        assert_eq!(
            parse_device("modbus://plc.local").unwrap(),
            ("plc.local".into(), 502)
        );
        assert_eq!(
            parse_device("modbus://[::1]:1502").unwrap(),
            ("::1".into(), 1502)
        );
        for bad in ["tcp://x:1", "modbus://", "modbus://h:0", "modbus://h:http"] {
            assert!(parse_device(bad).is_err(), "{bad}");
        }
    }
}
