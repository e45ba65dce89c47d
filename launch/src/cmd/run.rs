//! `hil run`: start, supervise and stop a whole stack from one file.
//!
//! ```text
//! hil run LAUNCH_OR_SCENARIO.toml [--time-scale N | --lockstep] [--out DIR] [--stack NAME]
//!         [--rt fifo:50 | rr:N | other] [--cpus 0,1] [--lock-memory] [--timer-slack-ns N] [--rt-required]
//!         [--floor 2s]
//! ```
//!
//! The file is a launch file (see `hil_common::launchfile`) or a bare scenario; a bare
//! scenario runs the three standard binaries found next to `hil`, on stack `hil` unless
//! `--stack` says otherwise. Command-line flags override the file; the real-time flags
//! apply to plant and controller (the monitor and `hil run` itself keep their normal
//! priority unless the monitor's `[process.rt]` says otherwise), and every real-time setting
//! is checked before anything starts.
//!
//! Sequence: create the run directory (`runs/<UTC date-time>-<pid>/` or `--out`; a `--out`
//! that holds a previous run's files is cleared of them first, and the console says which,
//! see `supervise::run_dir`), copy the launch file and the scenario into it (`scenario.toml`; `run.toml` is the effective launch
//! and can be run again), remove the iceoryx2 resources of dead nodes of this stack, refuse
//! to start if a node of the loop is alive (waiting a few seconds for tools attached to the
//! stack, `hil ls` or `hil top`, to let go), remove whatever else of the stack's iceoryx2
//! domain is left, then start monitor, controller and plant (see `supervise::stack`); at
//! the end remove the domain again (unless a node of it, e.g. `hil setpoint`, is alive), so
//! that no file of the stack stays in /dev/shm or under its root path. The run ends with one
//! summary line on stdout (`supervise::outcome`: samples of expected, lost, misses by cause,
//! watchdog trips, divergence, ISE, the report's path), which the progress line's last state
//! shows too. Exit code: 0 when the scenario completed, every process exited 0 and enough of
//! its ticks had a good sensor sample (`[monitor] min_good_fraction`); 128 + signal when
//! interrupted; 1 when a process failed, or when the run completed with fewer good samples
//! (the one-line reason on stderr); 3 (4) when the loop completed
//! but output was lost to a full file system (to a run directory that is read-only or
//! gone): a log, or files of the monitor (`hil_common::exit_code`).

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use hil_common::Scenario;
use hil_common::launchfile::{LaunchFile, kind_note, looks_like_launch_file};
use hil_common::rt::RtArgs;
use hil_common::services::StackNames;
use hil_common::time_mode::TimeModeArgs;
use hil_common::transport::{
    ATTACHED_GRACE, DomainCleanup, ShutdownFlag, remove_domain, remove_domain_if_idle,
    remove_stale_nodes, wait_until_free,
};

use crate::supervise;
use crate::supervise::stack::{Ending, StackRun};

/// Stack name used for a bare scenario without `--stack`.
pub const DEFAULT_STACK: &str = "hil";

/// Arguments of `hil run`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Launch file, or a bare scenario file (TOML).
    pub file: PathBuf,
    /// Time mode (overrides the launch file's `[time]`).
    #[command(flatten)]
    pub time: TimeModeArgs,
    /// Run directory (default: runs/<date-time>-<pid>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Stack name (overrides the launch file's `stack`; default for a bare scenario: `hil`).
    #[arg(long)]
    pub stack: Option<String>,
    /// Run this host's part of a stack split across hosts (a launch file with `[hosts]`):
    /// its processes and its bridge.
    #[arg(long)]
    pub host: Option<String>,
    /// Real-time settings of plant and controller (override the launch file's `[rt]`).
    #[command(flatten)]
    pub rt: RtArgs,
    /// Measure the host's timer floor for this long (e.g. 2s) right before the run, with the
    /// plant's real-time settings, into report.json `host_floor_us`.
    #[arg(long, value_parser = hil_common::duration::parse_duration)]
    pub floor: Option<std::time::Duration>,
    /// The monitor's restart policy for this run, over the file's (not a flag: `hil soak
    /// --chaos` sets it, since it kills the monitor).
    #[arg(skip)]
    pub monitor_restart: Option<hil_common::launchfile::RestartPolicy>,
    /// Label of the progress line on a terminal (`hil identify` names its experiment);
    /// not a flag.
    #[arg(skip)]
    pub label: String,
}

/// The launch described by the file and the flags.
fn effective_launch(args: &Args) -> anyhow::Result<(LaunchFile, bool)> {
    let origin = args.file.display().to_string();
    let text = hil_common::config::read::read_config(&args.file, &origin)?;
    let is_launch = looks_like_launch_file(&text);
    let mut launch = if is_launch {
        let base = args.file.parent().unwrap_or_else(|| Path::new("."));
        LaunchFile::from_toml_str(&text, &origin, base)
            .map_err(|e| anyhow::anyhow!("{e}\n{}", kind_note(true, &text)))?
    } else {
        // A bare scenario: refused as a scenario (and said so) before anything else.
        Scenario::from_toml_str(&text, &origin)
            .map_err(|e| anyhow::anyhow!("{e}\n{}", kind_note(false, &text)))?;
        LaunchFile::for_scenario(&args.file, args.stack.as_deref().unwrap_or(DEFAULT_STACK))?
    };
    if let Some(stack) = &args.stack {
        StackNames::new(stack).with_context(|| "--stack".to_string())?;
        launch.stack = stack.clone();
    }
    if let Some(mode) = args.time.chosen()? {
        launch.time = mode;
    }
    if let Some(policy) = args.monitor_restart {
        for p in launch
            .processes
            .iter_mut()
            .filter(|p| p.role == hil_common::launchfile::Role::Monitor)
        {
            p.restart = policy;
        }
    }
    launch
        .resolve_rt(&args.rt.to_table())
        .map_err(|e| anyhow::anyhow!("real-time settings: {e}"))?;
    Ok((launch, is_launch))
}

/// The host of `role` if it is not `here` (`None`: the same host, or a stack of one host).
fn launch_host_of(
    launch: &LaunchFile,
    role: hil_common::launchfile::Role,
    here: &Option<String>,
) -> Option<String> {
    let h = launch.process(role).host.clone();
    if h == *here { None } else { h }
}

/// How long `hil run` waits at its end for tools still attached to the stack before it
/// leaves the domain to the last of them.
const END_ATTACHED_WAIT: std::time::Duration = std::time::Duration::from_secs(2);

/// Entry point of `hil run`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    let shutdown = ShutdownFlag::install()?;
    let (launch, is_launch) = effective_launch(&args)?;
    let part = supervise::hosts::HostPart::of(&launch, args.host.as_deref())?;
    let names = match &part {
        Some(p) => p.names(&launch.stack)?,
        None => StackNames::new(&launch.stack)?,
    };
    let hil_dir = std::env::current_exe()
        .context("cannot locate the running hil executable")?
        .parent()
        .map(Path::to_path_buf)
        .context("the hil executable has no directory")?;
    // The whole launch is checked before anything starts (scenario and design, plant kind
    // against time mode, a device's timing, every binary), naming the user's files.
    let origin = crate::preflight::Origin {
        file: &args.file,
        is_launch,
    };
    let sc = crate::preflight::check(&launch, &origin, &hil_dir)?;
    // ... and the monitor's queues for its stall tolerance at this time mode.
    hil_common::services::monitor_queue(&sc.monitor, launch.time.period_s(sc.ts))
        .map_err(|e| anyhow::anyhow!("{}: {e}", launch.scenario.display()))?;

    let cleanup = remove_stale_nodes(&names)?;
    for n in &cleanup.removed {
        println!(
            "hil run: removed the stale resources of dead node `{}` (pid {})",
            n.name, n.pid
        );
    }
    for (n, why) in &cleanup.failed {
        eprintln!(
            "hil run: could not remove the resources of dead node `{}` (pid {}): {why}",
            n.name, n.pid
        );
    }
    wait_until_free(&names, ATTACHED_GRACE, |attached| {
        println!(
            "hil run: waiting up to {} s for {attached}, attached to stack `{}`, to let go",
            ATTACHED_GRACE.as_secs(),
            names.stack()
        );
    })?;
    // No node is alive: start from an empty domain, so that no leftover file of the stack's
    // name (iceoryx2's world-writable node counter, say) is attached to.
    if let Some((path, e)) = remove_domain(&names).into_iter().next() {
        bail!(
            "cannot remove {}: {e}; it is a leftover of stack `{}` (another user's?): remove it or choose another --stack",
            path.display(),
            names.stack()
        );
    }
    // A --out directory of a previous run is cleared of its files (not of the new run's
    // inputs, nor of files no run writes), so that the two runs' files never mix.
    let run_dir = supervise::run_dir::create(args.out.as_deref(), &[&args.file, &launch.scenario])?;
    let dir = run_dir.path;
    if !run_dir.cleared.is_empty() {
        println!(
            "hil run: {} held a previous run: removed its {} files first ({})",
            dir.display(),
            run_dir.cleared.len(),
            run_dir.cleared.join(", ")
        );
    }
    if is_launch {
        let name = args
            .file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "launch.toml".into());
        supervise::run_dir::copy_in(&dir, &args.file, &name)?;
    }
    let scenario = supervise::run_dir::copy_in(&dir, &launch.scenario, "scenario.toml")?;
    supervise::run_dir::rebase_scenario_copy(&scenario, &launch.scenario)?;
    std::fs::write(dir.join("run.toml"), launch.to_toml("scenario.toml"))
        .with_context(|| format!("cannot write {}", dir.join("run.toml").display()))?;

    println!(
        "hil run: stack `{}`, {}, run directory {}",
        names.arg(),
        launch.time.label(sc.ts),
        dir.display()
    );
    if let Some(p) = &part {
        println!(
            "hil run: host {} runs {}; {} on {}",
            p.host,
            p.here
                .iter()
                .map(|r| r.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            p.remote
                .iter()
                .map(|r| r.as_str())
                .collect::<Vec<_>>()
                .join(", "),
            p.peers.join(", ")
        );
    }
    for p in &launch.processes {
        let rt = launch.rt_settings(p.role, &Default::default())?;
        if !rt.is_default() {
            println!(
                "hil run: {} real-time settings: {}",
                p.role.as_str(),
                rt.to_args().join(" ")
            );
        }
    }

    let floor = match args.floor {
        Some(d) => {
            // Lockstep has no period: the floor is measured at 1 ms.
            let period_ns = launch.time.period_ns(sc.ts).unwrap_or(1_000_000);
            let rt =
                launch.rt_settings(hil_common::launchfile::Role::Plant, &Default::default())?;
            let exe =
                std::env::current_exe().context("cannot locate the running hil executable")?;
            let f = crate::floor::measure(&exe, d, period_ns, &rt)?;
            println!(
                "hil run: host floor ({} wake-ups of {} µs): p50 {:.1} µs, p99 {:.1} µs, p99.9 {:.1} µs, max {:.1} µs",
                f.count, f.period_us, f.p50, f.p99, f.p999, f.max
            );
            Some(f)
        }
        None => None,
    };

    let run_host = part.as_ref().map(|p| p.host.clone());
    let run_part_monitor_elsewhere = part
        .as_ref()
        .is_some_and(|p| !p.here.contains(&hil_common::launchfile::Role::Monitor));
    let run = StackRun {
        launch: &launch,
        names: names.clone(),
        dir: dir.clone(),
        scenario,
        hil_dir,
        shutdown: shutdown.clone(),
        part,
    };
    let progress =
        hil_launch::watch::progress::Progress::start(&names, &dir, sc.samples, sc.ts, &args.label);
    let summary = run.run();
    // Every process has ended, the monitor's report is written: the progress line ends
    // showing the figures the summary line ends the run with.
    if let Some(p) = progress {
        match supervise::outcome::Outcome::read(&dir) {
            Some(o) => p.finish_at(o.samples, o.figures()),
            None => p.finish(),
        }
    }
    let summary = summary?;
    // Nothing of the stack stays behind: dead nodes' resources (killed processes) and, once
    // no node is alive, the whole domain.
    if !summary.killed.is_empty() {
        println!(
            "hil run: removing what the killed {} left behind",
            summary.killed.join(", ")
        );
    }
    // A monitor that did not end by itself (killed) leaves the room it kept for its report.
    let reserve = dir.join(hil_monitor::output::RESERVE_FILE);
    if reserve.is_file() {
        match std::fs::remove_file(&reserve) {
            Ok(()) => println!(
                "hil run: removed {}, the room kept for the report by a monitor that did not end by itself",
                reserve.display()
            ),
            Err(e) => eprintln!("hil run: cannot remove {}: {e}", reserve.display()),
        }
    }
    // A tool still attached (`hil ls` gathering stats, a `hil top`) is given a moment to
    // go: one that ends as the last process does can see it alive, and it sees the tool,
    // and neither would remove the domain. One that stays on removes it when it ends.
    let attached_until = std::time::Instant::now() + END_ATTACHED_WAIT;
    let cleanup = loop {
        match remove_domain_if_idle(&names) {
            Ok(DomainCleanup::InUse) if std::time::Instant::now() < attached_until => {
                std::thread::sleep(std::time::Duration::from_millis(50));
            }
            r => break r,
        }
    };
    match cleanup {
        Ok(DomainCleanup::Failed(failed)) => {
            for (path, e) in failed {
                eprintln!("hil run: cannot remove {}: {e}", path.display());
            }
        }
        Ok(_) => {}
        Err(e) => eprintln!("hil run: cannot clean up stack `{}`: {e}", names.stack()),
    }
    for line in &summary.processes {
        println!("hil run:   {line}");
    }
    for d in hil_plant::fmu::archive::remove_stale_unpack_dirs() {
        println!(
            "hil run: removed {}, the FMU unpacked by a plant that did not end by itself",
            d.display()
        );
    }
    let report = dir.join("report.json");
    if let (Some(f), true) = (&floor, report.is_file()) {
        crate::floor::record(&dir, f)?;
    }
    let stamp_hosts = crate::cross_host::StampHosts {
        plant: launch_host_of(&launch, hil_common::launchfile::Role::Plant, &run_host),
        controller: launch_host_of(&launch, hil_common::launchfile::Role::Controller, &run_host),
    };
    crate::plant_report::merge(&dir)?;
    if crate::cross_host::merge(&dir, &stamp_hosts)? {
        println!("hil run: the bridge's counts and network hops are in the report (`network`)");
    }
    let monitor_elsewhere = run_part_monitor_elsewhere;
    // The run ends with one summary line on stdout: the report's figures, or why there is
    // none here.
    let outcome = supervise::outcome::Outcome::read(&dir);
    let last_line = if monitor_elsewhere {
        format!(
            "hil run: the report is written on the monitor's host; this host's bridge account is {}",
            dir.join("bridge.json").display()
        )
    } else {
        match &outcome {
            Some(o) => o.line("hil run"),
            None => supervise::outcome::summary_line("hil run", &dir),
        }
    };
    let code = match summary.ending {
        Ending::Completed => match outcome.as_ref().and_then(|o| o.failure()) {
            Some(why) => {
                eprintln!("hil run: error: {why}");
                ExitCode::from(1)
            }
            None => ExitCode::SUCCESS,
        },
        Ending::Interrupted(sig) => {
            println!("hil run: stopped by signal {sig}");
            ExitCode::from(128u8.saturating_add(sig as u8))
        }
        Ending::Failed(why) => {
            eprintln!("hil run: error: {why}");
            ExitCode::from(1)
        }
        Ending::OutputLost(code, why) => {
            eprintln!("hil run: output lost (exit {code}): {why}");
            ExitCode::from(code)
        }
    };
    println!("{last_line}");
    Ok(code)
}
