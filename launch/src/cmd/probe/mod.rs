//! `hil probe`: look at a device in the field once, to commission a map by hand; nothing is
//! written.
//!
//! ```text
//! hil probe modbus://HOST[:PORT] --map FILE
//! hil probe opc.tcp://HOST:PORT[/PATH] --map FILE
//! hil probe opc.tcp://HOST:PORT[/PATH] --browse NODE [--map FILE]
//! ```
//!
//! FILE is a scenario with a `[plant.modbus]` or `[plant.opcua]` table, a launch file whose
//! scenario has one (the file `hil run` ran), or a map file of its own (the same keys at
//! the top level): one rule for both protocols. The URL replaces the map's address.
//!
//! - [`modbus`]: the mapped registers, raw and in engineering units;
//! - [`opcua`]: the mapped nodes (data type, value, status, timestamps, round trip), or the
//!   children of a node.

pub mod modbus;
pub mod opcua;

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, bail};
use hil_common::Scenario;
use hil_common::launchfile::{LaunchFile, looks_like_launch_file};

/// Arguments of `hil probe`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The device: modbus://HOST[:PORT] (port 502 by default), or an OPC UA endpoint
    /// opc.tcp://HOST:PORT[/PATH].
    pub device: String,
    /// The map: a scenario with a [plant.modbus] or [plant.opcua] table, a launch file
    /// whose scenario has one, or a map file (TOML). Needed for Modbus; for OPC UA it also
    /// gives the security and the user for --browse.
    #[arg(long)]
    pub map: Option<PathBuf>,
    /// OPC UA: list the children of this node (ns=2;s=Reactor; i=85 is the Objects
    /// folder) instead of reading the map's nodes.
    #[arg(long, value_name = "NODE")]
    pub browse: Option<String>,
    /// How many times to try the reads when the link fails them (a timeout, a refused or
    /// broken connection); a device's refusal is not retried.
    #[arg(long, default_value_t = 3, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub attempts: u32,
}

/// Entry point of `hil probe`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    if args.device.starts_with("opc.tcp://") {
        opcua::run(&args)
    } else if args.device.starts_with("modbus://") {
        modbus::run(&args)
    } else {
        bail!(
            "command line: field `DEVICE` = {:?}: expected modbus://HOST[:PORT] or opc.tcp://HOST:PORT[/PATH]",
            args.device
        )
    }
}

/// The plant table `key` (`modbus`, `opcua`) of the file at `path`: a scenario's
/// `[plant.KEY]` (`of_scenario`), that of the scenario a launch file names, or a map file
/// of its own (`of_map`, given the text and the origin).
pub fn plant_table<T>(
    path: &Path,
    key: &str,
    of_scenario: impl Fn(Scenario) -> Option<T>,
    of_map: impl Fn(&str, &str) -> anyhow::Result<T>,
) -> anyhow::Result<T> {
    let origin = path.display().to_string();
    let text = hil_common::config::read::read_config(path, &origin)?;
    let value: toml::Table =
        toml::from_str(&text).with_context(|| format!("{origin}: not a TOML file"))?;
    if looks_like_launch_file(&text) {
        let base = path.parent().unwrap_or_else(|| Path::new("."));
        let launch = LaunchFile::from_toml_str(&text, &origin, base)?;
        let sc = Scenario::from_file(&launch.scenario)?;
        let kind = sc.plant.kind.as_str();
        return of_scenario(sc).with_context(|| {
            format!(
                "{origin}: its scenario {} has no [plant.{key}] table (plant kind `{kind}`): give the launch file or scenario of such a plant, or a map file",
                launch.scenario.display(),
            )
        });
    }
    if value.contains_key("plant") || value.contains_key("controller") {
        let mut sc = Scenario::from_toml_str(&text, &origin)?;
        sc.resolve_paths(path.parent().unwrap_or_else(|| Path::new("")));
        return of_scenario(sc)
            .with_context(|| format!("{origin}: the scenario has no [plant.{key}] table"));
    }
    of_map(&text, &origin)
}
