//! `hil top`: a live terminal view of one running stack.
//!
//! ```text
//! hil top [--stack NAME] [--window-s N] [--hz F]
//! hil top --once [--json] [--stack NAME]
//! ```
//!
//! The view, its keys and its drawing are in `hil_launch::watch` (`state`, `app`,
//! `render`); this file only opens the stack, runs the terminal and the refresh loop. The
//! view only subscribes, without listeners, at normal priority (`watch::live`). `--once`
//! listens for one to three seconds (until two stats samples of the plant and of the
//! controller came, so their rates are known) and prints one snapshot: as text, the live
//! view's sections without the chart (`watch::text`), or as JSON with `--json`.

use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use hil_common::clock::now_ns;
use hil_common::services::StackNames;
use hil_launch::watch::app::{Action, App};
use hil_launch::watch::discover::{self, StackStatus};
use hil_launch::watch::live::{LiveSource, SetpointSink, WatchSource};
use hil_launch::watch::procfs;
use hil_launch::watch::render;
use hil_launch::watch::state::{Batch, NodeSeen, ProcState, StackMeta, StackView};
use hil_launch::watch::text;
use ratatui::crossterm::event::{self, Event, KeyEventKind};

/// How long `--once` listens at most, and how often process readings are taken.
const ONCE_WAIT: Duration = Duration::from_millis(3000);
const PROC_EVERY: Duration = Duration::from_secs(1);

/// Arguments of `hil top`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Stack to watch (default: `hil` if it runs, else the first running stack).
    #[arg(long)]
    pub stack: Option<String>,
    /// Print one snapshot and exit.
    #[arg(long)]
    pub once: bool,
    /// With `--once`: the snapshot as one JSON object.
    #[arg(long, requires = "once")]
    pub json: bool,
    /// Sliding window of the latency percentiles, seconds (1 to 3600).
    #[arg(long, default_value_t = 10)]
    pub window_s: u32,
    /// Refresh rate of the view, Hz (0.5 to 30).
    #[arg(long, default_value_t = 4.0)]
    pub hz: f64,
}

fn running_stacks() -> anyhow::Result<Vec<StackMeta>> {
    Ok(discover::entries()?
        .into_iter()
        .filter(|e| e.status == StackStatus::Running)
        .map(|e| e.meta)
        .collect())
}

fn pick(stacks: &[StackMeta], want: Option<&str>) -> anyhow::Result<usize> {
    let list = || {
        if stacks.is_empty() {
            "none".to_string()
        } else {
            stacks
                .iter()
                .map(|m| m.stack.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    match want {
        Some(name) => {
            StackNames::new(name).context("--stack")?;
            stacks
                .iter()
                .position(|m| m.stack == name)
                .with_context(|| {
                    format!(
                        "--stack {name}: no stack `{name}` runs on this host; running stacks: {}",
                        list()
                    )
                })
        }
        None => stacks
            .iter()
            .position(|m| m.stack == super::run::DEFAULT_STACK)
            .or(if stacks.is_empty() { None } else { Some(0) })
            .with_context(|| "no stack runs on this host (start one with `hil run`)".to_string()),
    }
}

/// The loop's nodes of `names` with their /proc readings; the tools attached to the stack
/// (this `hil top`, other watchers, `hil ls`) are left out.
fn read_processes(names: &StackNames) -> Vec<(NodeSeen, Option<procfs::ProcReading>)> {
    discover::nodes_of(names)
        .unwrap_or_default()
        .into_iter()
        .filter(|n| hil_common::transport::is_loop_node(&n.role))
        .map(|n| {
            let r = (n.state == ProcState::Alive)
                .then(|| procfs::read(n.pid))
                .flatten();
            (n, r)
        })
        .collect()
}

/// One watched stack: its view and, while attached, its subscriptions.
struct Watched {
    names: StackNames,
    view: StackView,
    source: Option<LiveSource>,
    last_proc: Option<Instant>,
}

impl Watched {
    fn open(meta: StackMeta, role: &str, window_s: u32) -> anyhow::Result<Self> {
        let names = StackNames::new(&meta.stack)?;
        let source = LiveSource::open(&names, role)
            .with_context(|| format!("cannot watch stack `{}`", names.stack()))?;
        Ok(Self {
            names,
            view: StackView::new(meta, window_s),
            source: Some(source),
            last_proc: None,
        })
    }

    /// Drain, read the processes once a second, and let go of the stack when its loop is
    /// gone (so the watcher never keeps a finished stack's services alive), re-attach when
    /// a plant of the same stack is alive again.
    fn tick(&mut self, role: &str, batch: &mut Batch) -> anyhow::Result<()> {
        if let Some(src) = &mut self.source {
            batch.clear();
            src.drain(batch)?;
            self.view.ingest(batch, now_ns());
        }
        if self.last_proc.is_none_or(|t| t.elapsed() >= PROC_EVERY) {
            self.last_proc = Some(Instant::now());
            let procs = read_processes(&self.names);
            let loop_alive = procs.iter().any(|(n, _)| {
                n.state == ProcState::Alive
                    && matches!(n.role.as_str(), "plant" | "controller" | "monitor")
            });
            let plant_alive = procs
                .iter()
                .any(|(n, _)| n.state == ProcState::Alive && n.role == "plant");
            self.view.update_processes(&procs, now_ns());
            if self.source.is_some() && !loop_alive {
                self.source = None;
            } else if self.source.is_none() && plant_alive {
                self.source = LiveSource::open(&self.names, role).ok();
            }
        }
        Ok(())
    }
}

/// A sink for when the view is detached from its stack.
struct Detached;

impl SetpointSink for Detached {
    fn send(&mut self, _value: f64) -> anyhow::Result<()> {
        bail!("the stack is not running")
    }
}

/// Entry point of `hil top`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    if !(1..=3600).contains(&args.window_s) {
        bail!("--window-s {}: must be 1 to 3600 seconds", args.window_s);
    }
    if !(args.hz.is_finite() && (0.5..=30.0).contains(&args.hz)) {
        bail!("--hz {}: must be 0.5 to 30", args.hz);
    }
    let stacks = running_stacks()?;
    let mut current = pick(&stacks, args.stack.as_deref())?;
    let role = format!("top-{}", std::process::id());
    let mut w = Watched::open(stacks[current].clone(), &role, args.window_s)?;
    let mut batch = Batch::default();
    if args.once {
        let t0 = Instant::now();
        w.tick(&role, &mut batch)?;
        while t0.elapsed() < ONCE_WAIT
            && !(w.view.has_rates_of_both() && t0.elapsed() >= PROC_EVERY)
        {
            std::thread::sleep(Duration::from_millis(50));
            w.tick(&role, &mut batch)?;
        }
        let snap = w.view.snapshot(now_ns());
        if args.json {
            println!("{}", serde_json::to_string(&snap)?);
        } else {
            print!("{}", text::snapshot_text(&snap));
        }
        return Ok(ExitCode::SUCCESS);
    }

    let period = Duration::from_secs_f64(1.0 / args.hz);
    let mut app = App::default();
    let mut terminal = ratatui::try_init().context("cannot set up the terminal")?;
    let result = (|| -> anyhow::Result<()> {
        loop {
            w.tick(&role, &mut batch)?;
            let live = w.view.snapshot(now_ns());
            terminal.draw(|f| {
                let shown = app.shown(&live).clone();
                render::draw(f, &app, &shown);
            })?;
            let until = Instant::now() + period;
            while let Some(left) = until.checked_duration_since(Instant::now()) {
                if !event::poll(left)? {
                    break;
                }
                let Event::Key(key) = event::read()? else {
                    continue;
                };
                if key.kind != KeyEventKind::Press {
                    continue;
                }
                let action = match w.source.as_mut() {
                    Some(src) => app.on_key(key, src),
                    None => app.on_key(key, &mut Detached),
                };
                match action {
                    Action::Quit => return Ok(()),
                    Action::NextStack => {
                        let stacks = running_stacks()?;
                        if let Some(i) = (1..=stacks.len())
                            .map(|d| (current + d) % stacks.len())
                            .find(|&i| stacks[i].stack != w.names.stack())
                            .or(stacks.iter().position(|m| m.stack == w.names.stack()))
                        {
                            current = i;
                            drop(w.source.take());
                            w = Watched::open(stacks[i].clone(), &role, args.window_s)?;
                            app = App::default();
                        }
                    }
                    Action::None => {}
                }
                break;
            }
        }
    })();
    ratatui::restore();
    result?;
    Ok(ExitCode::SUCCESS)
}
