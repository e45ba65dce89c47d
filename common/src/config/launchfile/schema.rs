//! A launch file as written: its TOML schema ([`LaunchToml`]), the checks that turn it
//! into a [`LaunchFile`] (one small function per key or table), and the way back
//! ([`LaunchToml::from_launch`], serialized by serde for `LaunchFile::to_toml`).
//!
//! Every error names the file (`origin`), the field (`process[1].restart`) and the value.
//! Times are in seconds.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::hosts::{self, DEFAULT_PEER_TIMEOUT_S, HostToml};
use super::{
    Binary, DEFAULT_READY_TIMEOUT_S, LaunchFile, MAX_LAUNCH_WAIT_S, ProcessSpec, RestartPolicy,
    Role, TimeMode,
};
use crate::config::error::ConfigError;
use crate::rt::RtTable;
use crate::services::{ServiceId, validate_stack_name};

/// The top level of a launch file.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct LaunchToml {
    stack: String,
    scenario: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    time: Option<TimeToml>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    ready_timeout_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    peer_timeout_s: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    hosts: Option<std::collections::BTreeMap<String, HostToml>>,
    #[serde(default)]
    process: Vec<ProcessToml>,
    #[serde(default, skip_serializing_if = "RtTable::is_empty")]
    rt: RtTable,
}

/// The `[time]` table: the serde form of [`TimeMode`], one type for the workspace.
use crate::time_mode::TimeTable as TimeToml;

/// Arguments `hil run` passes to the processes itself (see the module docs of `launchfile`).
const STANDARD_ARGS: [&str; 5] = [
    "--scenario",
    "--stack",
    "--out",
    "--time-scale",
    "--lockstep",
];

/// One `[[process]]` table.
#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct ProcessToml {
    name: String,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    binary: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    host: Option<String>,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    args: Vec<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    command: Option<Vec<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    ready_services: Option<Vec<String>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    restart: Option<String>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    max_restarts: Option<u32>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    restart_backoff_s: Option<f64>,
    #[serde(default, skip_serializing_if = "RtTable::is_empty")]
    rt: RtTable,
}

impl LaunchToml {
    /// `launch` as written, every key explicit (times, processes, restart policies), with
    /// `scenario` as given; [`LaunchToml::into_launch`] gives `launch` back.
    pub(super) fn from_launch(launch: &LaunchFile, scenario: &str) -> Self {
        Self {
            stack: launch.stack.clone(),
            scenario: scenario.into(),
            time: Some(TimeToml::from(launch.time)),
            ready_timeout_s: Some(launch.ready_timeout_s),
            peer_timeout_s: (!launch.hosts.is_empty()).then_some(launch.peer_timeout_s),
            hosts: (!launch.hosts.is_empty()).then(|| {
                launch
                    .hosts
                    .iter()
                    .map(|h| (h.name.clone(), h.to_toml()))
                    .collect()
            }),
            process: launch
                .processes
                .iter()
                .map(ProcessToml::from_spec)
                .collect(),
            rt: launch.rt.clone(),
        }
    }

    /// Parse launch-file text (syntax and schema only).
    pub(super) fn parse(text: &str, origin: &str) -> Result<Self, ConfigError> {
        crate::config::error::from_toml(text, origin)
    }

    /// Check every key but the real-time tables (see `LaunchFile::check_rt`); relative
    /// paths are resolved against `base_dir`.
    pub(super) fn into_launch(
        self,
        origin: &str,
        base_dir: &Path,
    ) -> Result<LaunchFile, ConfigError> {
        validate_stack_name(&self.stack).map_err(|e| {
            ConfigError::invalid(origin, "stack", self.stack.clone(), &e.to_string())
        })?;
        if self.scenario.trim().is_empty() {
            return Err(ConfigError::invalid(
                origin,
                "scenario",
                format!("{:?}", self.scenario),
                "must name a scenario file",
            ));
        }
        let hosts = hosts::hosts(self.hosts.as_ref(), origin, base_dir)?;
        let placed: Vec<(usize, String, Option<String>)> = self
            .process
            .iter()
            .enumerate()
            .map(|(i, p)| (i, p.name.clone(), p.host.clone()))
            .collect();
        hosts::check_placement(&hosts, &placed, origin)?;
        if !hosts.is_empty() {
            let args: Vec<(usize, String, Vec<String>)> = self
                .process
                .iter()
                .enumerate()
                .map(|(i, p)| (i, p.name.clone(), p.args.clone()))
                .collect();
            hosts::check_wake_across_hosts(&placed, &args, origin)?;
        }
        Ok(LaunchFile {
            scenario: base_dir.join(&self.scenario),
            time: time_mode(self.time.as_ref(), origin)?,
            ready_timeout_s: ready_timeout_s(self.ready_timeout_s, origin)?,
            peer_timeout_s: peer_timeout_s(self.peer_timeout_s, origin)?,
            processes: processes(&self.process, origin, base_dir)?,
            hosts,
            stack: self.stack,
            rt: self.rt,
        })
    }
}

/// The `[time]` table: realtime when absent; a scale (> 0) with `mode = "scaled"` only.
fn time_mode(time: Option<&TimeToml>, origin: &str) -> Result<TimeMode, ConfigError> {
    let Some(t) = time else {
        return Ok(TimeMode::Realtime);
    };
    match (t.mode.as_str(), t.scale) {
        ("realtime", None) => Ok(TimeMode::Realtime),
        ("lockstep", None) => Ok(TimeMode::Lockstep),
        ("scaled", Some(s)) => TimeMode::scaled(s, origin, "time.scale"),
        ("scaled", None) => Err(ConfigError::invalid(
            origin,
            "time.scale",
            "(missing)".into(),
            "mode \"scaled\" needs a scale, e.g. 300",
        )),
        ("realtime" | "lockstep", Some(s)) => Err(ConfigError::invalid(
            origin,
            "time.scale",
            s.to_string(),
            "only mode \"scaled\" takes a scale",
        )),
        (other, _) => Err(ConfigError::invalid(
            origin,
            "time.mode",
            format!("{other:?}"),
            "expected \"realtime\", \"scaled\" or \"lockstep\"",
        )),
    }
}

/// `ready_timeout_s`: seconds in (0, [`MAX_LAUNCH_WAIT_S`]], [`DEFAULT_READY_TIMEOUT_S`] when
/// absent.
fn ready_timeout_s(given: Option<f64>, origin: &str) -> Result<f64, ConfigError> {
    let s = given.unwrap_or(DEFAULT_READY_TIMEOUT_S);
    if s.is_finite() && s > 0.0 && s <= MAX_LAUNCH_WAIT_S {
        Ok(s)
    } else {
        Err(ConfigError::invalid(
            origin,
            "ready_timeout_s",
            s.to_string(),
            &format!("must be a number of seconds in (0, {MAX_LAUNCH_WAIT_S}] (MAX_LAUNCH_WAIT_S)"),
        ))
    }
}

/// `peer_timeout_s`: seconds in (0, [`MAX_LAUNCH_WAIT_S`]], [`DEFAULT_PEER_TIMEOUT_S`] when absent.
fn peer_timeout_s(given: Option<f64>, origin: &str) -> Result<f64, ConfigError> {
    let s = given.unwrap_or(DEFAULT_PEER_TIMEOUT_S);
    if s.is_finite() && s > 0.0 && s <= MAX_LAUNCH_WAIT_S {
        Ok(s)
    } else {
        Err(ConfigError::invalid(
            origin,
            "peer_timeout_s",
            s.to_string(),
            &format!("must be a number of seconds in (0, {MAX_LAUNCH_WAIT_S}] (MAX_LAUNCH_WAIT_S)"),
        ))
    }
}

/// The three processes in start order: those of the file (each role at most once), the
/// standard one for a role the file does not name.
fn processes(
    given: &[ProcessToml],
    origin: &str,
    base_dir: &Path,
) -> Result<Vec<ProcessSpec>, ConfigError> {
    let mut slots: Vec<Option<ProcessSpec>> = vec![None, None, None];
    for (i, p) in given.iter().enumerate() {
        let at = At { origin, index: i };
        let role = p.role(&at)?;
        let slot = &mut slots[Role::ALL.iter().position(|r| *r == role).unwrap_or(0)];
        if slot.is_some() {
            return Err(at.invalid(
                "name",
                format!("{:?}", p.name),
                "each process may appear only once",
            ));
        }
        *slot = Some(p.spec(role, &at, base_dir)?);
    }
    Ok(Role::ALL
        .iter()
        .zip(slots)
        .map(|(role, p)| p.unwrap_or_else(|| ProcessSpec::standard(*role)))
        .collect())
}

/// `command = ["prog", "arg", ...]`: a program that is not one of hil's. Its first element
/// names the program (looked up on `PATH` when bare); it runs in `base_dir`.
fn command(
    argv: &[String],
    p: &ProcessToml,
    at: &At,
    base_dir: &Path,
) -> Result<Binary, ConfigError> {
    let shown = format!("{argv:?}");
    match argv.first().map(String::as_str) {
        None => {
            return Err(at.invalid(
                "command",
                shown,
                "must name a program, e.g. [\"python3\", \"controller.py\"]",
            ));
        }
        Some(p) if p.trim().is_empty() => {
            return Err(at.invalid("command[0]", format!("{p:?}"), "must name a program"));
        }
        Some(_) => {}
    }
    if let Some(b) = &p.binary {
        return Err(at.invalid(
            "binary",
            format!("{b:?}"),
            "a process has either `binary` (with `args`) or `command`, not both",
        ));
    }
    if !p.args.is_empty() {
        return Err(at.invalid(
            "args",
            format!("{:?}", p.args),
            "with `command`, put the program's arguments in the command list itself",
        ));
    }
    for (j, a) in argv.iter().enumerate().skip(1) {
        let flag = a.split('=').next().unwrap_or(a);
        if STANDARD_ARGS.contains(&flag) {
            return Err(at.invalid(
                &format!("command[{j}]"),
                format!("{a:?}"),
                "hil run appends --scenario, --stack and the time flags itself (and --out for plant and monitor); leave them out",
            ));
        }
    }
    Ok(Binary::Command {
        argv: argv.to_vec(),
        dir: base_dir.to_path_buf(),
    })
}

/// Where a `[[process]]` table is: its file and its index, for the errors.
struct At<'a> {
    origin: &'a str,
    index: usize,
}

impl At<'_> {
    /// Refuse key `key` = `value` of this process table: `reason` says what was expected.
    fn invalid(&self, key: &str, value: String, reason: &str) -> ConfigError {
        let field = format!("process[{}].{key}", self.index);
        ConfigError::invalid(self.origin, &field, value, reason)
    }
}

impl ProcessToml {
    /// The table of a process, every key explicit.
    fn from_spec(p: &ProcessSpec) -> Self {
        Self {
            name: p.role.as_str().into(),
            binary: match &p.binary {
                Binary::BesideHil(b) => Some(b.clone()),
                Binary::Path(path) => Some(path.display().to_string()),
                Binary::Command { .. } => None,
            },
            command: match &p.binary {
                Binary::Command { argv, .. } => Some(argv.clone()),
                _ => None,
            },
            host: p.host.clone(),
            args: p.args.clone(),
            ready_services: Some(p.ready_services.iter().map(|s| s.relative_name()).collect()),
            restart: Some(
                if p.restart.on_failure {
                    "on-failure"
                } else {
                    "never"
                }
                .into(),
            ),
            max_restarts: Some(p.restart.max_restarts),
            restart_backoff_s: Some(p.restart.backoff_s),
            rt: p.rt.clone(),
        }
    }

    /// The checked process of `role` (already read from `name`).
    fn spec(&self, role: Role, at: &At, base_dir: &Path) -> Result<ProcessSpec, ConfigError> {
        Ok(ProcessSpec {
            role,
            binary: self.binary(role, at, base_dir)?,
            host: self.host.clone(),
            args: self.args(at)?,
            ready_services: self.ready_services(role, at)?,
            restart: self.restart(role, at)?,
            rt: self.rt.clone(),
        })
    }

    /// `args`: never one of the standard arguments the launcher passes itself (a second
    /// `--out` or `--scenario` would make the process refuse to start).
    fn args(&self, at: &At) -> Result<Vec<String>, ConfigError> {
        for (j, a) in self.args.iter().enumerate() {
            let flag = a.split('=').next().unwrap_or(a);
            if STANDARD_ARGS.contains(&flag) {
                return Err(at.invalid(
                    &format!("args[{j}]"),
                    format!("{a:?}"),
                    "hil run passes --scenario, --stack, --out and the time flags itself (--out is the run directory); leave them out of args",
                ));
            }
        }
        Ok(self.args.clone())
    }

    /// `name`: `monitor`, `controller` or `plant`.
    fn role(&self, at: &At) -> Result<Role, ConfigError> {
        match self.name.as_str() {
            "monitor" => Ok(Role::Monitor),
            "controller" => Ok(Role::Controller),
            "plant" => Ok(Role::Plant),
            other => Err(at.invalid(
                "name",
                format!("{other:?}"),
                "expected \"monitor\", \"controller\" or \"plant\"",
            )),
        }
    }

    /// `binary`: a bare name is looked up next to `hil`, a path (with a `/`) is resolved
    /// against `base_dir`; the role's standard binary when absent. `command` instead: any
    /// program with its own first arguments (neither `binary` nor `args` beside it).
    fn binary(&self, role: Role, at: &At, base_dir: &Path) -> Result<Binary, ConfigError> {
        if let Some(argv) = &self.command {
            return command(argv, self, at, base_dir);
        }
        match self.binary.as_deref() {
            None => Ok(Binary::BesideHil(role.default_binary().into())),
            Some("") => Err(at.invalid("binary", "\"\"".into(), "must name an executable")),
            Some(b) if b.contains('/') => Ok(Binary::Path(base_dir.join(b))),
            Some(b) => Ok(Binary::BesideHil(b.into())),
        }
    }

    /// `ready_services`: relative service names; the role's defaults when absent.
    fn ready_services(&self, role: Role, at: &At) -> Result<Vec<ServiceId>, ConfigError> {
        let Some(list) = &self.ready_services else {
            return Ok(role.default_ready_services());
        };
        list.iter()
            .enumerate()
            .map(|(j, s)| {
                ServiceId::parse(s).ok_or_else(|| {
                    at.invalid(
                        &format!("ready_services[{j}]"),
                        format!("{s:?}"),
                        "expected sensor, sensor_event, command, command_event, \
                         setpoint, stats or ready/<role>",
                    )
                })
            })
            .collect()
    }

    /// `restart`, `max_restarts` and `restart_backoff_s` (seconds >= 0) over the role's
    /// default policy.
    fn restart(&self, role: Role, at: &At) -> Result<RestartPolicy, ConfigError> {
        let mut restart = RestartPolicy::default_for(role);
        match self.restart.as_deref() {
            None => {}
            Some("never") => restart = RestartPolicy::NEVER,
            Some("on-failure") => {
                restart.on_failure = true;
                restart.max_restarts = restart.max_restarts.max(1);
                restart.backoff_s = if restart.backoff_s > 0.0 {
                    restart.backoff_s
                } else {
                    0.2
                };
            }
            Some(other) => {
                return Err(at.invalid(
                    "restart",
                    format!("{other:?}"),
                    "expected \"never\" or \"on-failure\"",
                ));
            }
        }
        if let Some(n) = self.max_restarts {
            restart.max_restarts = n;
        }
        if let Some(b) = self.restart_backoff_s {
            if !(b.is_finite() && (0.0..=MAX_LAUNCH_WAIT_S).contains(&b)) {
                return Err(at.invalid(
                    "restart_backoff_s",
                    b.to_string(),
                    &format!(
                        "must be a number of seconds in [0, {MAX_LAUNCH_WAIT_S}] (MAX_LAUNCH_WAIT_S)"
                    ),
                ));
            }
            restart.backoff_s = b;
        }
        Ok(restart)
    }
}
