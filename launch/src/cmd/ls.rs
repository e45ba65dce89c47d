//! `hil ls`: the stacks running on this host.
//!
//! ```text
//! hil ls [--json]
//! hil ls --clean STACK
//! ```
//!
//! From iceoryx2 discovery (each stack's domain under `/tmp/hil-iox/`, its nodes and
//! services) and the stacks' own `stats` service, not from `ps`: per stack its status, time
//! mode and period, law, the loop's processes with PID and state, the tools attached to it
//! (`hil top`, `hil ls`, progress lines, `hil setpoint`), ticks done/expected and misses so
//! far. A stack with no live node but dead nodes or services left is `stale`, listed with
//! the command that removes them (`hil ls --clean STACK`, which refuses while a node lives).
//!
//! Exit codes: 0 listed, or cleaned; 1 `--clean` of a stack that has nothing on this host
//! (no node, service or file: a misspelt name, say; the stacks there are named), or whose
//! dead nodes' resources could not all be removed; 2 bad input, or `--clean` of a stack
//! that runs.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use hil_common::clock::now_ns;
use hil_common::services::StackNames;
use hil_common::transport::{alive_nodes, is_loop_node, remove_domain, remove_stale_nodes};
use hil_launch::watch::discover::{self, StackEntry, StackStatus};
use hil_launch::watch::live::{LiveSource, WatchSource};
use hil_launch::watch::state::{Batch, NodeSeen, ProcState, StackView};
use serde::Serialize;

/// How long `hil ls` listens for the stats of a running stack (they come about once a second).
const STATS_WAIT: Duration = Duration::from_millis(1500);

/// Arguments of `hil ls`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Print one JSON object `{"stacks": [...]}` instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Remove what the dead processes of stale stack STACK left behind, then exit.
    #[arg(long, value_name = "STACK")]
    pub clean: Option<String>,
}

#[derive(Debug, Serialize)]
struct ProcessOut {
    role: String,
    pid: i32,
    state: ProcState,
}

impl ProcessOut {
    fn of(n: &NodeSeen) -> Self {
        Self {
            role: n.role.clone(),
            pid: n.pid,
            state: n.state,
        }
    }
}

#[derive(Debug, Serialize)]
struct StackOut {
    stack: String,
    status: StackStatus,
    time_mode: String,
    time_scale: Option<f64>,
    period_s: Option<f64>,
    law: Option<String>,
    ticks_done: Option<u64>,
    ticks_expected: Option<u64>,
    deadline_misses: Option<u64>,
    watchdog_trips: Option<u64>,
    /// The loop's processes: plant, controller, monitor, the bridge's nodes.
    processes: Vec<ProcessOut>,
    /// Tools attached to the stack for a while: `hil ls`, `hil top`, progress lines,
    /// `hil setpoint` (node `<tool>-<pid>`).
    attached: Vec<ProcessOut>,
    services: Vec<String>,
    /// Files of a stale stack's domain.
    files: usize,
    clean: Option<String>,
}

/// Entry point of `hil ls`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    if let Some(stack) = &args.clean {
        return clean(stack);
    }
    let entries = discover::entries()?;
    let stats = gather_stats(&entries);
    let out: Vec<StackOut> = entries
        .into_iter()
        .zip(stats)
        .map(|(e, st)| {
            let snap = st.map(|mut v| v.snapshot(now_ns()));
            let (processes, attached) = e
                .nodes
                .iter()
                .map(ProcessOut::of)
                .partition(|p| is_loop_node(&p.role));
            StackOut {
                stack: e.meta.stack.clone(),
                status: e.status,
                time_mode: e.meta.time_mode.clone(),
                time_scale: e.meta.time_scale,
                period_s: e.meta.period_s,
                law: e.meta.law.clone(),
                ticks_done: snap.as_ref().map(|s| s.ticks_done),
                ticks_expected: e.meta.ticks_expected,
                deadline_misses: snap.as_ref().map(|s| s.counters.deadline_misses),
                watchdog_trips: snap.as_ref().map(|s| s.counters.watchdog_trips),
                processes,
                attached,
                services: e.services.clone(),
                files: e.files,
                clean: e.clean.clone(),
            }
        })
        .collect();
    if args.json {
        println!("{}", serde_json::json!({ "stacks": out }));
        return Ok(ExitCode::SUCCESS);
    }
    if out.is_empty() {
        println!("hil ls: no stack on this host");
        return Ok(ExitCode::SUCCESS);
    }
    for s in &out {
        let mode = match (s.time_mode.as_str(), s.time_scale, s.period_s) {
            ("scaled", Some(n), Some(p)) => format!("scaled ×{n}, {:.3} ms period", p * 1e3),
            ("real-time", _, Some(p)) => format!("real time, {p} s period"),
            (m, _, _) => m.to_string(),
        };
        let ticks = match (s.ticks_done, s.ticks_expected) {
            (Some(d), Some(e)) => format!("tick {d}/{e}"),
            (Some(d), None) => format!("tick {d}"),
            _ => "no stats yet".into(),
        };
        let misses = s
            .deadline_misses
            .map(|m| format!(", {m} misses"))
            .unwrap_or_default();
        match s.status {
            StackStatus::Running => println!(
                "{}  running  {mode}  law {}  {ticks}{misses}",
                s.stack,
                s.law.as_deref().unwrap_or("?")
            ),
            StackStatus::Stale => println!(
                "{}  stale  (no live process; {} services, {} files left) clean with: {}",
                s.stack,
                s.services.len(),
                s.files,
                s.clean.as_deref().unwrap_or("")
            ),
        }
        for p in &s.processes {
            let state = match p.state {
                ProcState::Alive => "alive",
                ProcState::Dead => "dead",
                ProcState::Gone => "gone",
            };
            println!("    {:<14} pid {:<8} {state}", p.role, p.pid);
        }
        if !s.attached.is_empty() {
            let tools: Vec<String> = s
                .attached
                .iter()
                .map(|p| format!("{} (pid {})", p.role, p.pid))
                .collect();
            println!("    attached: {}", tools.join(", "));
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Listen to the stats of every running stack at once, until each has heard from its plant
/// and controller (or [`STATS_WAIT`] passed). `None` for stale stacks and unreachable ones.
fn gather_stats(entries: &[StackEntry]) -> Vec<Option<StackView>> {
    let role = format!("ls-{}", std::process::id());
    let mut sources: Vec<Option<(LiveSource, StackView)>> = entries
        .iter()
        .map(|e| {
            if e.status != StackStatus::Running {
                return None;
            }
            let names = StackNames::new(&e.meta.stack).ok()?;
            let src = LiveSource::open_stats(&names, &role).ok()?;
            Some((src, StackView::new(e.meta.clone(), 10)))
        })
        .collect();
    let t0 = Instant::now();
    let mut batch = Batch::default();
    while t0.elapsed() < STATS_WAIT {
        let mut all = true;
        for (src, view) in sources.iter_mut().flatten() {
            batch.clear();
            if src.drain(&mut batch).is_ok() {
                view.ingest(&batch, now_ns());
            }
            all &= view.has_stats_of_both();
        }
        if all {
            break;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    sources.into_iter().map(|s| s.map(|(_, v)| v)).collect()
}

fn clean(stack: &str) -> anyhow::Result<ExitCode> {
    let names = StackNames::new(stack).context("--clean")?;
    if let Some(n) = alive_nodes(&names)?.first() {
        bail!(
            "--clean {stack}: stack `{stack}` is not stale: node `{}` (pid {}) is alive",
            n.name,
            n.pid
        );
    }
    if discover::entry(&names)?.is_none() && discover::domain_files(&names).is_empty() {
        let here: Vec<String> = discover::entries()?
            .iter()
            .map(|e| {
                let status = match e.status {
                    StackStatus::Running => "running",
                    StackStatus::Stale => "stale",
                };
                format!("{} ({status})", e.meta.stack)
            })
            .collect();
        eprintln!(
            "hil ls: --clean {stack}: stack `{stack}` has nothing to clean on this host: no node, service or file of it ({} or /dev/shm/{}*); stacks on this host: {}",
            names.iox_root_path(),
            names.iox_prefix(),
            if here.is_empty() {
                "none".to_string()
            } else {
                here.join(", ")
            }
        );
        return Ok(ExitCode::from(1));
    }
    let report = remove_stale_nodes(&names)?;
    for n in &report.removed {
        println!(
            "hil ls: removed the resources of dead node `{}` (pid {})",
            n.name, n.pid
        );
    }
    for (n, why) in &report.failed {
        eprintln!(
            "hil ls: could not remove the resources of dead node `{}` (pid {}): {why}",
            n.name, n.pid
        );
    }
    remove_domain(&names);
    println!("hil ls: stack `{stack}` cleaned");
    Ok(if report.failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
