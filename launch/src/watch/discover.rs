//! The stacks on this host: their iceoryx2 domains under `/tmp/hil-iox/`, the nodes and
//! services in each (iceoryx2 discovery), and what the plant's command line says about the
//! scenario and the time mode.

use std::path::Path;

use hil_common::scenario::Scenario;
use hil_common::services::{IOX_ROOT, StackNames};
use hil_common::time_mode::TimeMode;
use hil_common::transport::{alive_nodes, dead_nodes, service_names};
use serde::Serialize;

use super::procfs;
use super::state::{NodeSeen, ProcState, StackMeta};

/// Whether anything of a stack runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum StackStatus {
    /// At least one of its nodes is alive.
    Running,
    /// No node is alive, but dead nodes or services are left behind.
    Stale,
}

/// One stack as iceoryx2 discovery shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StackEntry {
    /// Running or stale.
    pub status: StackStatus,
    /// Scenario and time mode (from the plant's command line).
    pub meta: StackMeta,
    /// Its nodes, alive and dead.
    #[serde(skip)]
    pub nodes: Vec<NodeSeen>,
    /// Its services (full names).
    pub services: Vec<String>,
    /// The command that removes what a stale stack left (`None` while it runs).
    pub clean: Option<String>,
    /// Files of a stale stack's domain (its `/dev/shm` files and root path); 0 while it
    /// runs.
    pub files: usize,
}

/// The names of the stacks that have a domain on this host, sorted.
pub fn stack_names() -> Vec<StackNames> {
    let mut out: Vec<StackNames> = std::fs::read_dir(IOX_ROOT)
        .map(|d| {
            d.flatten()
                .filter(|e| e.path().is_dir())
                .filter_map(|e| StackNames::new(&e.file_name().to_string_lossy()).ok())
                .collect()
        })
        .unwrap_or_default();
    out.sort_by(|a, b| a.stack().cmp(b.stack()));
    out
}

/// The nodes of one stack, alive first.
pub fn nodes_of(names: &StackNames) -> anyhow::Result<Vec<NodeSeen>> {
    let mut nodes: Vec<NodeSeen> = alive_nodes(names)?
        .into_iter()
        .map(|n| NodeSeen {
            role: n.name,
            pid: n.pid,
            state: ProcState::Alive,
        })
        .collect();
    nodes.extend(dead_nodes(names)?.into_iter().map(|n| NodeSeen {
        role: n.name,
        pid: n.pid,
        state: ProcState::Dead,
    }));
    Ok(nodes)
}

/// The files of the stack's iceoryx2 domain: its `/dev/shm` files and its root path.
pub fn domain_files(names: &StackNames) -> Vec<std::path::PathBuf> {
    let mut out: Vec<std::path::PathBuf> = std::fs::read_dir("/dev/shm")
        .map(|d| {
            d.flatten()
                .filter(|e| names.owns_shm_file(&e.file_name().to_string_lossy()))
                .map(|e| e.path())
                .collect()
        })
        .unwrap_or_default();
    let root = std::path::PathBuf::from(names.iox_root_path());
    if root.exists() {
        out.push(root);
    }
    out
}

/// One stack; `None` when its domain holds nothing (no node, no service, no file). A
/// domain with files but no live node (what a process killed by a signal leaves, or an
/// old build's tools) is stale.
pub fn entry(names: &StackNames) -> anyhow::Result<Option<StackEntry>> {
    let nodes = nodes_of(names)?;
    let services = service_names(names)?;
    let running = nodes.iter().any(|n| n.state == ProcState::Alive);
    let files = if running {
        0
    } else {
        domain_files(names).len()
    };
    if !running && nodes.is_empty() && services.is_empty() && files == 0 {
        return Ok(None);
    }
    let meta = nodes
        .iter()
        .find(|n| n.role == "plant" && n.state == ProcState::Alive)
        .map(|n| meta_from_cmdline(names.stack(), &procfs::cmdline(n.pid)))
        .unwrap_or_else(|| StackMeta {
            stack: names.stack().into(),
            time_mode: "unknown".into(),
            ..Default::default()
        });
    Ok(Some(StackEntry {
        status: if running {
            StackStatus::Running
        } else {
            StackStatus::Stale
        },
        clean: (!running).then(|| format!("hil ls --clean {}", names.stack())),
        meta,
        nodes,
        services,
        files,
    }))
}

/// Every stack with something in its domain.
pub fn entries() -> anyhow::Result<Vec<StackEntry>> {
    let mut out = Vec::new();
    for n in stack_names() {
        if let Some(e) = entry(&n)? {
            out.push(e);
        }
    }
    Ok(out)
}

fn flag_value<'a>(args: &'a [String], flag: &str) -> Option<&'a str> {
    let eq = format!("{flag}=");
    args.iter().enumerate().find_map(|(i, a)| {
        if a == flag {
            args.get(i + 1).map(String::as_str)
        } else {
            a.strip_prefix(&eq)
        }
    })
}

/// What a plant's command line (`hil-plant --scenario FILE --stack S [--time-scale N |
/// --lockstep] ...`) says: the time mode and, from the scenario file, Ts, the law and the
/// ticks to run. Unreadable parts stay `None`.
pub fn meta_from_cmdline(stack: &str, args: &[String]) -> StackMeta {
    let scale = flag_value(args, "--time-scale").and_then(|v| v.parse::<f64>().ok());
    let lockstep = args.iter().any(|a| a == "--lockstep");
    let (time_mode, time_scale) = match (lockstep, scale) {
        (true, _) => ("lockstep", None),
        (false, Some(s)) => ("scaled", Some(s)),
        (false, None) => ("real-time", Some(1.0)),
    };
    let scenario = flag_value(args, "--scenario").map(str::to_string);
    let sc = scenario
        .as_deref()
        .and_then(|p| Scenario::from_file(Path::new(p)).ok());
    let ts_s = sc.as_ref().map(|s| s.ts);
    StackMeta {
        stack: stack.into(),
        time_mode: time_mode.into(),
        time_scale,
        period_s: ts_s
            .zip(time_scale)
            .and_then(|(ts, s)| TimeMode::Scaled(s).period_s(ts)),
        ts_s,
        law: sc.as_ref().map(|s| s.controller.law.as_str().to_string()),
        ticks_expected: sc.as_ref().map(|s| s.samples),
        scenario,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plant_command_line_gives_the_time_mode_and_scenario() {
        let dir = std::env::temp_dir().join(format!("hil-discover-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let sc = dir.join("scenario.toml");
        std::fs::write(
            &sc,
            "samples = 500\n[controller]\nlaw = \"gpc\"\nny = 6\nlambda = 4\n",
        )
        .unwrap();
        let args: Vec<String> = [
            "hil-plant",
            "--scenario",
            sc.to_str().unwrap(),
            "--stack",
            "s",
            "--time-scale",
            "100",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        let m = meta_from_cmdline("s", &args);
        assert_eq!(m.time_mode, "scaled");
        assert_eq!(m.law.as_deref(), Some("gpc"));
        assert_eq!(m.ticks_expected, Some(500));
        assert!((m.period_s.unwrap() - 0.003).abs() < 1e-12);
        let m = meta_from_cmdline("s", &["hil-plant".into(), "--lockstep".into()]);
        assert_eq!(
            (m.time_mode.as_str(), m.period_s, m.law),
            ("lockstep", None, None)
        );
        let m = meta_from_cmdline("s", &["--time-scale=300".into()]);
        assert_eq!(m.time_scale, Some(300.0));
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
