//! Launch files of `hil run`: one file names a whole stack.
//!
//! ```toml
//! stack = "demo"                    # stack name: services hil/demo/*, own iceoryx2 domain
//! scenario = "scenarios/fig4.toml"  # path, relative to this launch file
//! ready_timeout_s = 10              # optional: how long each process may take to be ready
//!
//! [time]                            # optional: realtime by default
//! mode = "scaled"                   # "realtime" | "scaled" | "lockstep"
//! scale = 300                       # scaled only: the period is ts / scale (0.3 s -> 1 ms)
//!
//! [[process]]                       # optional: the three standard processes by default
//! name = "controller"               # "monitor", "controller" or "plant", each at most once
//! binary = "hil-controller"         # bare name: next to the `hil` executable;
//!                                   # with a `/`: relative to this launch file (or absolute)
//! args = ["--wake", "busy"]         # appended after the standard arguments (see below)
//! # command = ["python3", "pid.py"] # instead of binary and args: any program (see below)
//! ready_services = ["ready/controller"]   # optional, relative service names
//! restart = "on-failure"            # or "never"; default: on-failure for the controller only
//!                                   # (a restarted monitor gets --resume: same samples.bin)
//! max_restarts = 3                  # default 3
//! restart_backoff_s = 0.2           # first wait, doubled after each restart
//! [process.rt]                      # optional: this process's real-time settings
//! priority = 60                     # (keys as in [rt]; they override [rt] key by key)
//!
//! [rt]                              # optional: real-time settings of the loop processes
//! policy = "fifo"                   # "fifo" | "rr" | "other" (default)
//! priority = 50                     # 1..=99, fifo and rr only
//! cpus = [1]                        # affinity
//! lock_memory = true                # mlockall and a pre-faulted stack
//! timer_slack_ns = 1000             # PR_SET_TIMERSLACK (default 1 ns under other)
//! required = false                  # true: a process that cannot get them refuses to start
//! ```
//!
//! The scenario is referenced by path only (not inline), so that `hil simulate` and
//! `hil run` read the very same file. The launcher always passes the standard arguments
//! first: `--scenario FILE --stack NAME` to every process, the time flags
//! (`--time-scale N` or `--lockstep`) to the monitor and the plant, and `--out DIR` to the plant and the
//! monitor; `args` comes after them. Processes start in the order monitor, controller,
//! plant, whatever the order in the file.
//!
//! A process given as `command` (a program that is not one of hil's, e.g. a Python
//! controller on the `hil` package) is started as the list says, with the standard
//! arguments appended: `--scenario FILE --stack NAME`, the time flags (for every role), and
//! `--out DIR` for plant and monitor. A bare first element is looked up on `PATH`, one with
//! a `/` is taken relative to the launch file; the program runs in the launch file's
//! directory. It is given no real-time flags: `hil run` applies its settings to the child
//! itself before the program starts (policy, priority, CPUs, timer slack; memory locking
//! does not survive `exec`, so it sets `HIL_RT_LOCK_MEMORY=1` for the program to lock
//! itself). See docs/protocol.md.
//!
//! Real-time settings (see `hil_common::rt`): `[rt]` applies to the loop processes, plant
//! and controller; a `[process.rt]` table overrides it key by key for its process. The
//! monitor takes only its own `[process.rt]` (it stays at normal priority otherwise).
//! `hil run --rt/--cpus/--lock-memory/...` override both for plant and controller. Every
//! value is checked when the file is read (CPUs against those this process may run on), and
//! the launcher passes each process its merged settings as flags (`--rt fifo:50 --cpus 1
//! ...`, after the time flags).
//!
//! Readiness: a process is ready when all its `ready_services` exist. The defaults are the
//! services only that process creates at that point of the start: for the monitor (first
//! to start) `sensor`, `command` and `stats`; for controller and plant their readiness
//! marks `ready/controller` and `ready/plant` (see `Transport::announce_ready`).

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::config::error::ConfigError;
use crate::rt::{CpuCheck, RtError, RtLayer, RtSettings, RtTable, resolve_layers};
use crate::services::{ServiceId, validate_stack_name};

mod hosts;
mod schema;

pub use hosts::{BridgeWake, DEFAULT_PEER_TIMEOUT_S, HostSpec, TlsFiles, check_endpoint};
use schema::LaunchToml;

/// The Zenoh link lease of the bridges, ms: a cut link is noticed within about this long
/// (and a peer's outage recorded that much after it began).
pub const LINK_LEASE_MS: u64 = 1_000;

/// Default time a process may take to become ready, seconds.
pub const DEFAULT_READY_TIMEOUT_S: f64 = 10.0;

/// Longest wait a launch file may set, seconds (`ready_timeout_s`, `peer_timeout_s`,
/// `restart_backoff_s`): an hour. The supervisor turns them into deadlines (the backoff
/// doubled up to 2^16 times), which a larger number would overflow.
pub const MAX_LAUNCH_WAIT_S: f64 = 3600.0;

/// How the stack keeps time (one type for the whole workspace).
pub use crate::time_mode::TimeMode;

/// The three processes of a stack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Role {
    /// Records everything and writes the report.
    Monitor,
    /// Runs the control law.
    Controller,
    /// Emulates the CSTR on the clock.
    Plant,
}

impl Role {
    /// Start order.
    pub const ALL: [Role; 3] = [Role::Monitor, Role::Controller, Role::Plant];

    /// `monitor`, `controller` or `plant`.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Monitor => "monitor",
            Role::Controller => "controller",
            Role::Plant => "plant",
        }
    }

    /// The standard binary, found next to `hil`.
    pub fn default_binary(self) -> &'static str {
        match self {
            Role::Monitor => "hil-monitor",
            Role::Controller => "hil-controller",
            Role::Plant => "hil-plant",
        }
    }

    /// Services whose existence shows that the process is ready (see the module docs).
    pub fn default_ready_services(self) -> Vec<ServiceId> {
        match self {
            Role::Monitor => vec![ServiceId::Sensor, ServiceId::Command, ServiceId::Stats],
            Role::Controller | Role::Plant => vec![ServiceId::Ready(self.as_str().into())],
        }
    }

    /// Plant and controller run the loop: the stack's `[rt]` and the command line's real-time
    /// flags apply to them, not to the monitor.
    pub fn is_loop(self) -> bool {
        self != Role::Monitor
    }
}

/// Where a process's binary is.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Binary {
    /// A bare file name, looked up next to the running `hil` executable.
    BesideHil(String),
    /// A path (resolved against the launch file's directory).
    Path(PathBuf),
    /// `command = [...]`: any program with its own first arguments, run in `dir` (the
    /// launch file's directory), given the standard arguments after `argv` and its
    /// real-time settings by the launcher (see the module docs).
    Command {
        /// The program and its own arguments, as written.
        argv: Vec<String>,
        /// The launch file's directory: where the program runs and a relative program
        /// path is taken from.
        dir: PathBuf,
    },
}

impl Binary {
    /// The path to execute, given the directory of the running `hil`. A bare `command`
    /// program is the first match on `PATH` (itself, unresolved, when there is none).
    pub fn resolve(&self, hil_dir: &Path) -> PathBuf {
        match self {
            Binary::BesideHil(name) => hil_dir.join(name),
            Binary::Path(p) => p.clone(),
            Binary::Command { argv, dir } => {
                let prog = argv.first().map(String::as_str).unwrap_or_default();
                if prog.contains('/') {
                    return dir.join(prog);
                }
                std::env::var_os("PATH")
                    .and_then(|paths| {
                        std::env::split_paths(&paths)
                            .map(|d| d.join(prog))
                            .find(|c| c.is_file())
                    })
                    .unwrap_or_else(|| PathBuf::from(prog))
            }
        }
    }

    /// The program's own arguments before the standard ones (`command[1..]`).
    pub fn leading_args(&self) -> &[String] {
        match self {
            Binary::Command { argv, .. } => argv.get(1..).unwrap_or_default(),
            _ => &[],
        }
    }

    /// The directory a `command` runs in (`None`: the launcher's own).
    pub fn work_dir(&self) -> Option<&Path> {
        match self {
            Binary::Command { dir, .. } => Some(dir),
            _ => None,
        }
    }

    /// Whether this is a program of hil's (takes `--rt` flags and applies them itself).
    pub fn is_hil(&self) -> bool {
        !matches!(self, Binary::Command { .. })
    }

    /// The command line as the user wrote it, for messages: `python3 pid.py`.
    pub fn shown(&self, hil_dir: &Path) -> String {
        match self {
            Binary::Command { argv, .. } => argv.join(" "),
            other => other.resolve(hil_dir).display().to_string(),
        }
    }
}

/// What the launcher does when a process fails (exits non-zero or is killed by a signal).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RestartPolicy {
    /// Restart on failure (`restart = "on-failure"`) or never (`"never"`).
    pub on_failure: bool,
    /// Restarts allowed over the run.
    pub max_restarts: u32,
    /// Wait before the first restart, seconds; doubled after each further one.
    pub backoff_s: f64,
}

impl RestartPolicy {
    /// Never restart.
    pub const NEVER: RestartPolicy = RestartPolicy {
        on_failure: false,
        max_restarts: 0,
        backoff_s: 0.0,
    };

    /// The default for a role: the controller is restarted on failure (3 times, 0.2 s
    /// backoff; it re-enters bumplessly from the plant's history), the plant and the monitor
    /// are not (a plant that dies ends the run; a dead monitor does not disturb the loop).
    pub fn default_for(role: Role) -> Self {
        match role {
            Role::Controller => RestartPolicy {
                on_failure: true,
                max_restarts: 3,
                backoff_s: 0.2,
            },
            Role::Monitor | Role::Plant => RestartPolicy::NEVER,
        }
    }
}

/// One process of the stack.
#[derive(Debug, Clone, PartialEq)]
pub struct ProcessSpec {
    /// Which process.
    pub role: Role,
    /// Its executable.
    pub binary: Binary,
    /// The host it runs on (a stack split across hosts; `None` on one host).
    pub host: Option<String>,
    /// Extra arguments after the standard ones.
    pub args: Vec<String>,
    /// Services that must exist before the next process starts.
    pub ready_services: Vec<ServiceId>,
    /// Restart on failure.
    pub restart: RestartPolicy,
    /// Its `[process.rt]` table (overrides the stack's `[rt]` key by key).
    pub rt: RtTable,
}

impl ProcessSpec {
    /// The standard process of `role`.
    pub fn standard(role: Role) -> Self {
        Self {
            role,
            binary: Binary::BesideHil(role.default_binary().into()),
            host: None,
            args: vec![],
            ready_services: role.default_ready_services(),
            restart: RestartPolicy::default_for(role),
            rt: RtTable::default(),
        }
    }
}

/// A validated launch file.
#[derive(Debug, Clone, PartialEq)]
pub struct LaunchFile {
    /// Stack name (validated).
    pub stack: String,
    /// The scenario file, resolved against the launch file's directory.
    pub scenario: PathBuf,
    /// Time mode.
    pub time: TimeMode,
    /// How long each process may take to become ready, seconds.
    pub ready_timeout_s: f64,
    /// How long a host waits for the other hosts' bridges and processes, seconds.
    pub peer_timeout_s: f64,
    /// Monitor, controller, plant, in start order.
    pub processes: Vec<ProcessSpec>,
    /// The hosts of a stack split across machines (empty: one host), see `hosts.rs`.
    pub hosts: Vec<HostSpec>,
    /// The `[rt]` table: real-time settings of plant and controller.
    pub rt: RtTable,
}

impl LaunchFile {
    /// Read, parse and validate a launch file.
    pub fn from_file(path: &Path) -> Result<Self, ConfigError> {
        let origin = path.display().to_string();
        let text = crate::config::read::read_config(path, &origin)?;
        let base = path.parent().unwrap_or_else(|| Path::new("."));
        Self::from_toml_str(&text, &origin, base)
    }

    /// Parse and validate launch-file text; `origin` names the file in errors and relative
    /// paths are resolved against `base_dir`.
    pub fn from_toml_str(text: &str, origin: &str, base_dir: &Path) -> Result<Self, ConfigError> {
        let launch = LaunchToml::parse(text, origin)?.into_launch(origin, base_dir)?;
        launch.check_rt(origin)?;
        Ok(launch)
    }

    /// Every process's real-time settings, merged without command-line flags, are
    /// accepted (priorities, CPUs the calling process may run on, ...).
    fn check_rt(&self, origin: &str) -> Result<(), ConfigError> {
        for role in Role::ALL {
            self.rt_settings(role, &RtTable::default())
                .map_err(|e| rt_config_error(origin, &e))?;
        }
        Ok(())
    }

    /// The real-time settings of `role`: for plant and controller the stack's `[rt]`, then
    /// the process's `[process.rt]`, then the command-line flags `cli`, later ones winning
    /// key by key; for the monitor its `[process.rt]` only. CPUs are checked against those
    /// the calling process may run on. Errors name the field that set the refused value.
    pub fn rt_settings(&self, role: Role, cli: &RtTable) -> Result<RtSettings, RtError> {
        let own = format!("process.{}.rt", role.as_str());
        let spec = &self.process(role).rt;
        let layers: Vec<RtLayer> = if role.is_loop() {
            vec![
                RtLayer::table("rt", &self.rt),
                RtLayer::table(&own, spec),
                RtLayer::flags(cli),
            ]
        } else {
            vec![RtLayer::table(&own, spec)]
        };
        resolve_layers(&layers, CpuCheck::Allowed)
    }

    /// Apply the command-line flags `cli` and write each process's merged settings into its
    /// `[process.rt]` (the stack's `[rt]` is then empty): the launch as it runs, for
    /// `run.toml`.
    pub fn resolve_rt(&mut self, cli: &RtTable) -> Result<(), RtError> {
        let mut resolved = Vec::with_capacity(self.processes.len());
        for p in &self.processes {
            resolved.push(self.rt_settings(p.role, cli)?.to_table());
        }
        for (p, rt) in self.processes.iter_mut().zip(resolved) {
            p.rt = rt;
        }
        self.rt = RtTable::default();
        Ok(())
    }

    /// The default launch of a bare scenario: the three standard binaries, realtime.
    pub fn for_scenario(scenario: &Path, stack: &str) -> Result<Self, ConfigError> {
        validate_stack_name(stack).map_err(|e| {
            ConfigError::invalid("command line", "--stack", stack.into(), &e.to_string())
        })?;
        Ok(Self {
            stack: stack.into(),
            scenario: scenario.to_path_buf(),
            time: TimeMode::Realtime,
            ready_timeout_s: DEFAULT_READY_TIMEOUT_S,
            peer_timeout_s: DEFAULT_PEER_TIMEOUT_S,
            processes: Role::ALL
                .iter()
                .map(|r| ProcessSpec::standard(*r))
                .collect(),
            hosts: vec![],
            rt: RtTable::default(),
        })
    }

    /// This launch as TOML, with `scenario` written as given (e.g. the run directory's own
    /// copy). Parsing the text back gives the same launch (paths made absolute).
    pub fn to_toml(&self, scenario: &str) -> String {
        toml::to_string(&LaunchToml::from_launch(self, scenario))
            .expect("a launch file of strings, numbers and booleans serializes")
    }

    /// The host `name` of a split stack.
    pub fn host(&self, name: &str) -> Option<&HostSpec> {
        self.hosts.iter().find(|h| h.name == name)
    }

    /// The roles that run on host `name` (all of them on a stack of one host).
    pub fn roles_on(&self, name: Option<&str>) -> Vec<Role> {
        self.processes
            .iter()
            .filter(|p| name.is_none() || p.host.as_deref() == name)
            .map(|p| p.role)
            .collect()
    }

    /// The spec of one process.
    pub fn process(&self, role: Role) -> &ProcessSpec {
        self.processes
            .iter()
            .find(|p| p.role == role)
            .expect("a validated launch file has all three processes")
    }
}

/// A refused real-time setting of a launch file, naming the file.
fn rt_config_error(origin: &str, e: &RtError) -> ConfigError {
    match e.parts() {
        Some((field, value, limit)) => ConfigError::invalid(origin, field, value.into(), limit),
        None => ConfigError::invalid(origin, "rt", String::new(), &e.to_string()),
    }
}

/// Top-level keys only a launch file has.
pub const LAUNCH_KEYS: [&str; 8] = [
    "stack",
    "scenario",
    "time",
    "process",
    "rt",
    "ready_timeout_s",
    "peer_timeout_s",
    "hosts",
];

/// Whether TOML text is a launch file rather than a scenario: it has a top-level key only a
/// launch file has (`stack`, `scenario`, `[time]`, `[[process]]`, `[rt]`,
/// `ready_timeout_s`) and no `[controller]` table (which every scenario has). A launch file
/// with a missing or misspelt key is still recognised, and refused as a launch file.
pub fn looks_like_launch_file(text: &str) -> bool {
    match toml::from_str::<toml::Table>(text) {
        Ok(t) => LAUNCH_KEYS.iter().any(|k| t.contains_key(*k)) && !t.contains_key("controller"),
        Err(_) => false,
    }
}

/// Why a file was read as the kind it was read as (`is_launch`, from
/// [`looks_like_launch_file`] on `text`), for the end of an error message about it: the keys
/// that decided, and what that kind of file needs only when this one lacks it (`stack`
/// and `scenario` for a launch file, a `[controller]` table for a scenario).
pub fn kind_note(is_launch: bool, text: &str) -> String {
    let Ok(table) = toml::from_str::<toml::Table>(text) else {
        return "(read as a scenario: it is not valid TOML, so no launch-file key could be seen)"
            .into();
    };
    if !is_launch {
        return if table.contains_key("controller") {
            "(read as a scenario: it has a [controller] table, which a launch file does not have)"
                .into()
        } else {
            "(read as a scenario: it has no launch-file key (stack, scenario, [time], [[process]], [rt]); a scenario needs a [controller] table)"
                .into()
        };
    }
    let has: Vec<String> = LAUNCH_KEYS
        .iter()
        .filter_map(|k| table.get(*k).map(|v| key_label(k, v)))
        .collect();
    let missing: Vec<String> = ["stack", "scenario"]
        .iter()
        .filter(|k| !table.contains_key(**k))
        .map(|k| format!("`{k}`"))
        .collect();
    let needs = if missing.is_empty() {
        String::new()
    } else {
        format!(
            "; a launch file needs `stack` and `scenario`, and this one has no {}",
            missing.join(" and no ")
        )
    };
    format!(
        "(read as a launch file: it has {} and no [controller] table{needs})",
        has.join(", ")
    )
}

/// A top-level key as a reader writes it: `stack`, `[time]`, `[[process]]`.
fn key_label(key: &str, value: &toml::Value) -> String {
    match value {
        toml::Value::Table(_) => format!("[{key}]"),
        toml::Value::Array(a) if !a.is_empty() && a.iter().all(toml::Value::is_table) => {
            format!("[[{key}]]")
        }
        _ => format!("`{key}`"),
    }
}

#[cfg(test)]
mod tests;
