//! `hil probe opc.tcp://…`: read the map's nodes once (data type, value, status code, source
//! and server timestamps, and the round trip), or list the children of a node (`--browse`)
//! so that a user can find the ids. Nothing is written: `u` and the heartbeat are read back.
//! A session that cannot be opened is tried again, up to `--attempts` times, after the
//! map's first backoff; each failed attempt is named on stderr. Exit 0 when every node read
//! Good with the map's data type (or the browse answered), 1 otherwise.

use std::path::Path;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use hil_common::opcua_map::{DEFAULT_APPLICATION_URI, DEFAULT_CONNECT_TIMEOUT_MS, OpcuaSpec};
use hil_plant::opcua::codec::node_id;
use hil_plant::opcua::inspect::{Inspector, NodeRead};
use hil_plant::opcua::session::{Opener, Security, Target};

use super::Args;

fn load_map(path: &Path) -> anyhow::Result<OpcuaSpec> {
    super::plant_table(
        path,
        "opcua",
        |sc| sc.plant.opcua,
        |text, origin| {
            let mut spec = OpcuaSpec::from_toml_str(text, origin)?;
            spec.resolve(path.parent().unwrap_or_else(|| Path::new("")));
            Ok(spec)
        },
    )
}

/// Open a session, trying again after a failure; `Err` is the last failure, said.
fn open(
    opener: &Opener,
    timeout: Duration,
    attempts: u32,
    wait: Duration,
) -> Result<Inspector, String> {
    let mut attempt = 1;
    loop {
        match Inspector::open(opener, timeout) {
            Ok(i) => return Ok(i),
            Err(e) if attempt < attempts => {
                eprintln!("hil probe: attempt {attempt} of {attempts}: {e}; trying again");
                std::thread::sleep(wait);
                attempt += 1;
            }
            Err(e) => return Err(format!("{e} (attempt {attempt} of {attempts})")),
        }
    }
}

fn line(name: &str, r: &NodeRead, conv: Option<(f64, f64)>, want: Option<&str>) -> (String, bool) {
    let mismatch = want.filter(|w| *w != r.data_type);
    let mut s = format!(
        "{name:<10} {:<32} {:<8} {:<22} {}",
        r.node.to_string(),
        r.data_type,
        r.value,
        r.status
    );
    if let Some(w) = mismatch {
        s += &format!("  DATA TYPE: the map says {w}");
    }
    if let Some(t) = &r.source_timestamp {
        s += &format!("  source {t}");
    }
    if let Some(t) = &r.server_timestamp {
        s += &format!("  server {t}");
    }
    if let (Some((scale, offset)), Some(v)) = (conv, r.number) {
        s += &format!(
            "  →  {name} = {}  (scale {scale}, offset {offset})",
            v * scale + offset
        );
    }
    (s, r.good && mismatch.is_none())
}

/// `hil probe opc.tcp://…`.
pub fn run(args: &Args) -> anyhow::Result<ExitCode> {
    let endpoint = args.device.trim();
    let spec = match &args.map {
        Some(m) => {
            let mut s = load_map(m)?;
            s.endpoint = endpoint.to_string();
            s.validate(endpoint, "")?;
            Some(s)
        }
        None => None,
    };
    if spec.is_none() && args.browse.is_none() {
        bail!(
            "command line: field `--map` = (missing): give the map whose nodes to read, or --browse NODE to list a node's children"
        );
    }
    let pki = tempfile::Builder::new().prefix("hil-probe-pki").tempdir()?;
    let (opener, timeout_ms, backoff_ms) = match &spec {
        Some(s) => (
            Opener::new(s, Security::of(s)?, pki.path()).map_err(anyhow::Error::msg)?,
            s.timeout_ms,
            s.backoff_initial_ms,
        ),
        None => (
            Opener::with(
                &Target {
                    endpoint,
                    application_uri: DEFAULT_APPLICATION_URI,
                    connect_timeout_ms: DEFAULT_CONNECT_TIMEOUT_MS,
                    request_timeout_ms: DEFAULT_CONNECT_TIMEOUT_MS,
                },
                (None, None),
                Security::none(),
                pki.path(),
            )
            .map_err(anyhow::Error::msg)?,
            1000.0,
            500.0,
        ),
    };
    // A probe is not a tick: a slow server still answers the question within a second.
    let timeout = Duration::from_secs_f64(timeout_ms.max(1000.0) / 1e3);
    println!(
        "endpoint {endpoint} ({}), timeout {} ms",
        opener.security().label(),
        timeout.as_millis()
    );
    let inspector = match open(
        &opener,
        timeout,
        args.attempts,
        Duration::from_secs_f64(backoff_ms / 1e3),
    ) {
        Ok(i) => i,
        // The server did not answer or refused the session: a failed probe, not bad input.
        Err(e) => {
            eprintln!("hil probe: {e}");
            return Ok(ExitCode::from(1));
        }
    };
    if let Some(node) = &args.browse {
        let id =
            node_id(node).with_context(|| format!("command line: field `--browse` = {node:?}"))?;
        let children = inspector.browse(&id).map_err(anyhow::Error::msg)?;
        println!("{} children of {id}:", children.len());
        for c in children {
            println!(
                "  {:<34} {:<24} {:<10} {}",
                c.node,
                c.browse_name,
                c.class,
                c.data_type.unwrap_or_default()
            );
        }
        return Ok(ExitCode::SUCCESS);
    }
    let spec = spec.context("checked above: a map")?;
    let mut signals = vec![
        (
            "y",
            spec.y.node.clone(),
            Some((spec.y.scale, spec.y.offset)),
            None,
        ),
        (
            "u",
            spec.u.node.clone(),
            Some((spec.u.scale, spec.u.offset)),
            spec.u.data_type.map(|t| t.as_str()),
        ),
    ];
    match &spec.heartbeat {
        Some(h) => signals.push(("heartbeat", h.node.clone(), None, Some("UInt16"))),
        None => println!("the map has no heartbeat node: the server cannot notice a dead bridge"),
    }
    let ids = signals
        .iter()
        .map(|(name, n, _, _)| node_id(n).with_context(|| format!("field `{name}.node` = {n:?}")))
        .collect::<anyhow::Result<Vec<_>>>()?;
    let (reads, took) = inspector.read(&ids).map_err(anyhow::Error::msg)?;
    let mut failed = 0;
    for ((name, _, conv, want), r) in signals.iter().zip(&reads) {
        let (text, ok) = line(name, r, *conv, *want);
        println!("{text}");
        failed += usize::from(!ok);
    }
    println!(
        "limits     u in [{}, {}] (engineering units)",
        spec.u_min, spec.u_max
    );
    println!(
        "round trip {:.0} µs for {} reads",
        took.as_secs_f64() * 1e6,
        ids.len()
    );
    Ok(if failed == 0 {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
