//! The checks of a whole launch before any process starts (`hil run`, and through it
//! `hil soak` and live `hil identify`): the scenario and its design, the plant kind against
//! the time mode, a Modbus device's timing against the period, an FMU's archive and mapping,
//! a CARMA plant's model file, every process binary, and every argument of the workspace's
//! processes, parsed by the process's own parser and checked by its own checks
//! (`hil_plant::process::PlantArgs` and `TimingFlags::resolve`: a period under 10 µs, a
//! guard or a spin not shorter than the period; `hil_controller::process::ControllerArgs`;
//! `hil_monitor::cli::Args` and the metrics address), so that nothing is started for a
//! launch one of its processes would refuse.
//!
//! Every refusal names the user's own files (the launch file, the scenario it names), never
//! the run directory's copies, so that what is refused is what the user has to edit.

use std::path::Path;

use anyhow::{Result, anyhow, bail};
use clap::Parser;
use hil_common::Scenario;
use hil_common::error::ConfigError;
use hil_common::launchfile::{Binary, LaunchFile, ProcessSpec, Role};
use hil_common::scenario::metrics_addr_problem;
use hil_controller::process::ControllerArgs;
use hil_monitor::cli::Args as MonitorArgs;
use hil_plant::process::{FieldTiming, PlantArgs, TimingFlags};

/// Where the launch came from, for the messages.
pub struct Origin<'a> {
    /// The file given on the command line.
    pub file: &'a Path,
    /// Whether it is a launch file (else a bare scenario).
    pub is_launch: bool,
}

/// Check everything `hil run` needs before it starts a process; returns the scenario.
pub fn check(launch: &LaunchFile, origin: &Origin, hil_dir: &Path) -> Result<Scenario> {
    let sc = scenario(launch, origin)?;
    // Design the law, so that a tuning the controller would refuse (Ny < d, an unstable C,
    // a loop predicted unstable) is reported here, not in a log.
    hil_controller::Controller::from_scenario(&sc)
        .map_err(|e| anyhow!("{}: {e}", launch.scenario.display()))?;
    if let Some(field) = FieldTiming::of(&sc.plant) {
        field_timing(launch, origin, &sc, field)?;
    }
    if let Some(spec) = &sc.plant.fmu {
        // The archive and the mapping, before any process starts (the FMU's code runs in
        // the plant only).
        hil_plant::fmu::open(spec).map_err(|e| anyhow!("{}: {e}", launch.scenario.display()))?;
    }
    if let Some(spec) = &sc.plant.carma {
        // The model file (missing, malformed, non-monic A, unstable C), before any process
        // starts.
        hil_plant::CarmaModel::load(&spec.file)
            .map_err(|e| anyhow!("{}: {e}", launch.scenario.display()))?;
    }
    process_args(launch, origin, &sc)?;
    binaries(launch, origin, hil_dir)?;
    for w in sc.setpoint_warnings() {
        eprintln!("hil run: warning: {}: {w}", launch.scenario.display());
    }
    Ok(sc)
}

/// The scenario; a launch file's relative `scenario` path is said to be relative to it.
fn scenario(launch: &LaunchFile, origin: &Origin) -> Result<Scenario> {
    match Scenario::from_file(&launch.scenario) {
        Err(ConfigError::Io { file, reason }) if origin.is_launch => {
            let dir = origin
                .file
                .parent()
                .filter(|d| !d.as_os_str().is_empty())
                .unwrap_or(Path::new("."));
            bail!(
                "{}: field `scenario`: cannot read {file}: {reason} (a relative `scenario` is taken from the launch file's directory, {}, not from the current directory)",
                origin.file.display(),
                dir.display()
            )
        }
        r => Ok(r?),
    }
}

/// A device in the field keeps its own time: no lockstep, and two exchanges of up to the timeout
/// plus the plant's guard fit in one period.
fn field_timing(
    launch: &LaunchFile,
    origin: &Origin,
    sc: &Scenario,
    field: FieldTiming,
) -> Result<()> {
    let plant_args = &launch.process(Role::Plant).args;
    let flag = |name: &str| -> Result<Option<u64>> {
        let Some(i) = plant_args.iter().position(|a| a == name) else {
            return Ok(None);
        };
        let v = plant_args.get(i + 1).map(String::as_str).unwrap_or("");
        v.parse().map(Some).map_err(|_| {
            anyhow!(
                "{}: field `process.plant.args`: {name} {v:?}: expected a number of µs",
                origin.file.display()
            )
        })
    };
    let flags = TimingFlags {
        time: launch.time,
        lockstep_timeout_s: 10.0,
        guard_us: flag("--guard-us")?,
        spin_us: flag("--spin-us")?.unwrap_or(0),
    };
    let why = match flags
        .resolve(sc.ts, sc.plant.overrun_policy())
        .and_then(|t| field.check(&t))
    {
        Ok(()) => return Ok(()),
        Err(e) => e,
    };
    let time = launch.time.label(sc.ts);
    bail!(
        "{}: {why} (time mode {time}{})",
        launch.scenario.display(),
        if origin.is_launch {
            format!(", from {} or the command line", origin.file.display())
        } else {
            String::new()
        }
    )
}

/// The full argument list `hil run` gives a process of the workspace, program first
/// (`supervise::argv::process_args`; the paths are the user's files, the run directory
/// does not exist yet).
fn hil_argv(launch: &LaunchFile, spec: &ProcessSpec) -> Result<Vec<String>> {
    let mut a = vec![spec.role.default_binary().to_string()];
    a.extend(crate::supervise::argv::process_args(
        launch,
        spec,
        &launch.scenario,
        &launch.stack,
        Path::new("."),
    )?);
    Ok(a)
}

/// Where a refused process argument came from, for the messages: the launch file's
/// `process.ROLE.args` or the time mode, against the scenario's Ts.
fn args_origin(launch: &LaunchFile, origin: &Origin, spec: &ProcessSpec, sc: &Scenario) -> String {
    let time = launch.time.label(sc.ts);
    if origin.is_launch {
        format!(
            "{}: process `{}` with args {:?}, time mode {time}, Ts = {} s in {}",
            origin.file.display(),
            spec.role.as_str(),
            spec.args,
            sc.ts,
            launch.scenario.display()
        )
    } else {
        format!(
            "time mode {time}, Ts = {} s in {}",
            sc.ts,
            launch.scenario.display()
        )
    }
}

/// clap's refusal on one line, without its usage and help lines: `unexpected argument
/// '--foo' found; tip: a similar argument exists: '--spin-us'`.
fn clap_reason(e: &clap::Error) -> String {
    let text = e.render().to_string();
    text.lines()
        .map(str::trim)
        .take_while(|l| !l.starts_with("Usage:") && !l.starts_with("For more information"))
        .filter(|l| !l.is_empty())
        .map(|l| l.trim_start_matches("error: "))
        .collect::<Vec<_>>()
        .join("; ")
}

/// Whether `spec` runs the workspace's own binary of its role, found next to `hil`.
fn is_workspace_binary(spec: &ProcessSpec) -> bool {
    matches!(&spec.binary, Binary::BesideHil(name) if name == spec.role.default_binary())
}

/// Every argument of each workspace process (`hil-plant`, `hil-controller`,
/// `hil-monitor` next to `hil`), parsed by the process's own parser and checked by its own
/// checks, so that an argument the process would refuse at its start (a period below the
/// plant's floor, a guard longer than the period, a misspelt flag in `args`) stops the
/// launch before the first process starts. A `command` or a `binary` of another name or
/// path takes arguments of its own, unchecked here.
fn process_args(launch: &LaunchFile, origin: &Origin, sc: &Scenario) -> Result<()> {
    for spec in launch.processes.iter().filter(|p| is_workspace_binary(p)) {
        let argv = hil_argv(launch, spec)?;
        let refused = |why: String| {
            anyhow!(
                "{why} ({}; {} would refuse it at its start, so nothing was started)",
                args_origin(launch, origin, spec, sc),
                spec.role.default_binary()
            )
        };
        match spec.role {
            Role::Plant => {
                let args =
                    PlantArgs::try_parse_from(&argv).map_err(|e| refused(clap_reason(&e)))?;
                let flags = args.timing_flags().map_err(|e| refused(e.to_string()))?;
                flags
                    .resolve(sc.ts, sc.plant.overrun_policy())
                    .map_err(|e| refused(e.to_string()))?;
            }
            Role::Controller => {
                let args =
                    ControllerArgs::try_parse_from(&argv).map_err(|e| refused(clap_reason(&e)))?;
                args.margin_ns().map_err(|e| refused(e.to_string()))?;
            }
            Role::Monitor => {
                let args =
                    MonitorArgs::try_parse_from(&argv).map_err(|e| refused(clap_reason(&e)))?;
                args.time_mode().map_err(|e| refused(e.to_string()))?;
                if let Some(addr) = &args.metrics
                    && let Some(why) = metrics_addr_problem(addr, sc.monitor.metrics_remote)
                {
                    return Err(refused(format!("--metrics {addr}: {why}")));
                }
            }
        }
    }
    Ok(())
}

/// Every process's executable exists (a typo in `binary` is refused before anything
/// starts, not after the monitor and the controller are up).
fn binaries(launch: &LaunchFile, origin: &Origin, hil_dir: &Path) -> Result<()> {
    for p in &launch.processes {
        let path = p.binary.resolve(hil_dir);
        if path.is_file() {
            continue;
        }
        if let hil_common::launchfile::Binary::Command { argv, dir } = &p.binary {
            let prog = argv.first().map(String::as_str).unwrap_or_default();
            let where_ = if prog.contains('/') {
                format!(
                    "{} does not exist (a path is taken relative to the launch file's directory, {})",
                    path.display(),
                    dir.display()
                )
            } else {
                "is not on PATH".to_string()
            };
            bail!(
                "{}: process `{}`: command `{}`: program `{prog}` {where_}",
                origin.file.display(),
                p.role.as_str(),
                argv.join(" ")
            );
        }
        let whence = match &p.binary {
            hil_common::launchfile::Binary::Command { .. } => String::new(),
            hil_common::launchfile::Binary::BesideHil(_) => format!(
                "a bare name is looked up next to the running hil, in {}; run target/release/hil of a `cargo build --release --bins`, or install all five: cargo install --locked --path launch, controller, plant, monitor and bridge",
                hil_dir.display()
            ),
            hil_common::launchfile::Binary::Path(_) => {
                "a path is taken relative to the launch file's directory".to_string()
            }
        };
        if origin.is_launch {
            bail!(
                "{}: process `{}`: binary {} does not exist ({whence})",
                origin.file.display(),
                p.role.as_str(),
                path.display()
            );
        }
        bail!(
            "the {} binary {} does not exist ({whence})",
            p.role.as_str(),
            path.display()
        );
    }
    Ok(())
}
