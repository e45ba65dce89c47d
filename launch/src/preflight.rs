//! The checks of a whole launch before any process starts (`hil run`, and through it
//! `hil soak` and live `hil identify`): the scenario and its design, the plant kind against
//! the time mode, a Modbus device's timing against the period, an FMU's archive and mapping,
//! a CARMA plant's model file, and every process binary.
//!
//! Every refusal names the user's own files (the launch file, the scenario it names), never
//! the run directory's copies, so that what is refused is what the user has to edit.

use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};
use hil_common::Scenario;
use hil_common::error::ConfigError;
use hil_common::launchfile::{LaunchFile, Role};
use hil_common::scenario::PlantKind;
use hil_plant::process::{TimingFlags, check_modbus_timing};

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
    if sc.plant.kind == PlantKind::Modbus {
        modbus_timing(launch, origin, &sc)?;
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
    binaries(launch, origin, hil_dir)?;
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

/// A Modbus device keeps its own time: no lockstep, and two exchanges of up to the timeout
/// plus the plant's guard fit in one period.
fn modbus_timing(launch: &LaunchFile, origin: &Origin, sc: &Scenario) -> Result<()> {
    let spec = sc
        .plant
        .modbus
        .as_ref()
        .context("a validated Modbus plant has its [plant.modbus] table")?;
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
        .and_then(|t| check_modbus_timing(spec, &t))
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
                "a bare name is looked up next to the running hil, in {}; run target/release/hil of a `cargo build --release --bins`, or install all four: cargo install --path launch, controller, plant and monitor",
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
