//! Start, supervise and stop the processes of one stack.
//!
//! Start: monitor, controller, plant in that order, each waited for until its readiness
//! services exist (polled every [`POLL`], bounded by the launch file's `ready_timeout_s`).
//! Then: the plant runs the scenario and ends with END_OF_RUN; the controller and monitor
//! exit on their own after it. From the first clean exit on, all have [`FINISH_GRACE`] to
//! end. A process that fails is restarted if its policy says so (the controller by
//! default: 3 times with a doubling backoff; a monitor when its launch says so, started
//! again with `--resume` so that it continues the run's `samples.bin`); a failed monitor
//! that is not restarted leaves the loop running unobserved; any other failure stops the
//! run: the others get SIGTERM. A host's bridge (a stack across hosts) that ends mid-run
//! is started again ([`BRIDGE_MAX_RESTARTS`] times, [`BRIDGE_RESTART_BACKOFF_S`] doubling);
//! the host's processes run on meanwhile (the plant's watchdog covers the missing
//! commands). SIGINT or
//! SIGTERM to `hil run` is forwarded to every child. Whatever is still running
//! [`STOP_GRACE`] after a stop request is killed, and the summary says so.
//!
//! The decisions (readiness, restarts and their backoff, the bridge, processes on other
//! hosts gone, a lost monitor, the finish and stop graces, the end of the run) are made by
//! the state machines of [`super::machine`]; this file does the process handling around
//! them and reads the time only through the [`Clock`] it is given ([`MonotonicClock`] in
//! `hil run`).

use std::path::{Path, PathBuf};
use std::time::Duration;

use hil_common::clock::{Clock, MonotonicClock};
use hil_common::launchfile::{LaunchFile, ProcessSpec, Role};
use hil_common::rt::RtTable;
use hil_common::services::{ServiceId, StackNames};
use hil_common::transport::{ShutdownFlag, missing_services};

use super::child::{ChildProc, Foreign};
use super::hosts::HostPart;
use super::live_stack::LiveStack;
use super::machine::ready::{ReadyEnd, ReadyEvent, wait_ready};
use super::machine::stop::{Stoppable, stop_within};
use super::machine::supervision::{Supervisor, Timing, supervise};

/// Poll interval of readiness and exit checks.
pub const POLL: Duration = Duration::from_millis(5);

/// Interval at which a running stack's processes are checked while something has a
/// deadline (a pending restart, the finish grace) or is polled (the marks of processes on
/// other hosts). The loop never waits on the launcher. (At 5 ms the supervisor cost more
/// CPU than the plant: 0.16 % of a core against 0.05 % per stack at 0.3 s, measured over
/// 432 stacks by `hil bench scale`.)
pub const RUN_POLL: Duration = Duration::from_millis(50);
/// The longest wait of a running stack's supervisor while nothing is pending: SIGCHLD,
/// SIGINT and SIGTERM end the wait at once (a self-pipe), so a process that ends is seen
/// when it ends; this bounds only what no signal reports.
pub const RUN_IDLE: Duration = Duration::from_secs(1);
/// After the plant finished: time the controller and monitor have to exit on their own.
pub const FINISH_GRACE: Duration = Duration::from_secs(30);
/// A host's bridge that ends mid-run is started again this many times (then the run fails).
pub const BRIDGE_MAX_RESTARTS: u32 = 3;
/// The wait before a bridge's first restart, s; it doubles with each restart.
pub const BRIDGE_RESTART_BACKOFF_S: f64 = 0.25;
/// After a stop request (signal, failure): time every process has to exit before SIGKILL.
pub const STOP_GRACE: Duration = Duration::from_secs(3);

/// How a run ended.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Ending {
    /// The plant ran the whole scenario and every process exited 0.
    Completed,
    /// `hil run` got this signal and forwarded it.
    Interrupted(i32),
    /// A process failed (the message says which and how).
    Failed(String),
    /// The loop ran to the end, but output was lost: a log could not be written, or the
    /// monitor could not write some of its files. The code is
    /// [`hil_common::exit_code::OUT_OF_SPACE`] (a full file system) or
    /// [`hil_common::exit_code::OUTPUT_UNWRITABLE`]; the message says what.
    OutputLost(u8, String),
}

/// What happened to each process.
#[derive(Debug)]
pub struct Summary {
    /// How the run ended.
    pub ending: Ending,
    /// One line per started process: name, pid, how it ended, its log.
    pub processes: Vec<String>,
    /// Processes that had to be killed.
    pub killed: Vec<String>,
}

/// One stack to run.
#[derive(Debug)]
pub struct StackRun<'a> {
    /// The launch (with command-line overrides applied).
    pub launch: &'a LaunchFile,
    /// The stack's names.
    pub names: StackNames,
    /// The run directory (absolute).
    pub dir: PathBuf,
    /// The scenario the processes read (the run directory's copy).
    pub scenario: PathBuf,
    /// Directory of the running `hil`, where bare binary names are looked up.
    pub hil_dir: PathBuf,
    /// SIGINT/SIGTERM of `hil run`.
    pub shutdown: ShutdownFlag,
    /// This host's part of a stack split across hosts (`None`: the whole stack runs here).
    pub part: Option<HostPart>,
}

/// The readiness mark of `role` (mirrored by the bridge when `role` runs elsewhere).
fn ready_mark(role: Role) -> ServiceId {
    ready_mark_of(role.as_str())
}

/// The readiness mark `ready/<name>`.
fn ready_mark_of(name: &str) -> ServiceId {
    ServiceId::Ready(name.into())
}

/// " (its last line: ...)" of a failed process's log, or nothing.
pub(super) fn last_words_note(log: &std::path::Path) -> String {
    super::child_log::last_words(log)
        .map(|l| format!(" (its last line: {l})"))
        .unwrap_or_default()
}

enum NotReady {
    Interrupted,
    Failed(String),
}

impl StackRun<'_> {
    /// The full argument list of a process ([`super::argv::process_args`]).
    pub fn args_of(&self, spec: &ProcessSpec) -> anyhow::Result<Vec<String>> {
        super::argv::process_args(
            self.launch,
            spec,
            &self.scenario,
            &self.names.arg(),
            &self.dir,
        )
    }

    /// How a `command` process is started: in the launch file's directory, with its merged
    /// real-time settings applied before exec.
    fn foreign_of(&self, spec: &ProcessSpec) -> anyhow::Result<Option<Foreign>> {
        let Some(dir) = spec.binary.work_dir() else {
            return Ok(None);
        };
        let rt = self
            .launch
            .rt_settings(spec.role, &RtTable::default())
            .map_err(|e| anyhow::anyhow!("{}: real-time settings: {e}", spec.role.as_str()))?;
        // A launch file given by a bare file name has an empty directory: the current one.
        let dir = if dir.as_os_str().is_empty() {
            Path::new(".")
        } else {
            dir
        };
        Ok(Some(Foreign {
            dir: dir.to_path_buf(),
            rt: hil_common::rt::PreExec::new(&rt, spec.role.is_loop()),
            shown: spec.binary.shown(&self.hil_dir),
        }))
    }

    /// Start the process of `spec` (a `command` with its settings applied before exec).
    fn start(
        &self,
        spec: &ProcessSpec,
        program: &std::path::Path,
        log: &std::path::Path,
    ) -> anyhow::Result<ChildProc> {
        let args = self.args_of(spec)?;
        let child = match self.foreign_of(spec)? {
            Some(f) => ChildProc::spawn_foreign(spec.role.as_str(), program, &args, log, f)?,
            None => ChildProc::spawn(spec.role.as_str(), program, &args, log)?,
        };
        for w in child.rt_shortfalls() {
            eprintln!("hil run: {}: {w}", spec.role.as_str());
        }
        Ok(child)
    }

    fn wait_ready(
        &self,
        clock: &impl Clock,
        child: &mut ChildProc,
        spec: &ProcessSpec,
    ) -> Result<(), NotReady> {
        let timeout = Duration::from_secs_f64(self.launch.ready_timeout_s);
        self.wait_services(clock, child, &spec.ready_services, timeout)
    }

    /// Wait for the processes of `roles`, which run on other hosts: their readiness marks,
    /// mirrored here by the bridge, within the launch file's `peer_timeout_s`.
    fn wait_remote(
        &self,
        clock: &impl Clock,
        bridge: &mut ChildProc,
        roles: &[Role],
    ) -> Result<(), NotReady> {
        if roles.is_empty() {
            return Ok(());
        }
        let marks: Vec<ServiceId> = roles.iter().map(|r| ready_mark(*r)).collect();
        let timeout = Duration::from_secs_f64(self.launch.peer_timeout_s);
        self.wait_services(clock, bridge, &marks, timeout).map_err(|e| match e {
            NotReady::Failed(why) => NotReady::Failed(format!(
                "{} on another host: {why} (the processes there start when their own `hil run --host` does)",
                roles.iter().map(|r| r.as_str()).collect::<Vec<_>>().join(", ")
            )),
            other => other,
        })
    }

    /// Wait until `services` exist while `child` runs, at most `timeout`
    /// ([`super::machine::ready`]).
    fn wait_services(
        &self,
        clock: &impl Clock,
        child: &mut ChildProc,
        services: &[ServiceId],
        timeout: Duration,
    ) -> Result<(), NotReady> {
        let end = wait_ready(
            clock,
            timeout.as_nanos() as u64,
            POLL.as_nanos() as u64,
            || {
                if self.shutdown.is_raised() {
                    return Ok(ReadyEvent::Interrupted);
                }
                if !child
                    .is_running()
                    .map_err(|e| NotReady::Failed(format!("{e:#}")))?
                {
                    return Ok(ReadyEvent::Ended {
                        success: child.succeeded(),
                    });
                }
                let missing = missing_services(&self.names, services)
                    .map_err(|e| NotReady::Failed(e.to_string()))?;
                Ok(ReadyEvent::Running { missing })
            },
        )?;
        match end {
            ReadyEnd::Ready => Ok(()),
            ReadyEnd::Interrupted => Err(NotReady::Interrupted),
            ReadyEnd::EndedEarly => Err(NotReady::Failed(format!(
                "{} ended ({}) before it was ready; see {}{}",
                child.label(),
                child.describe(),
                child.log.display(),
                last_words_note(&child.log)
            ))),
            ReadyEnd::TimedOut { missing } => Err(NotReady::Failed(format!(
                "{} is not ready after {:.1} s: service(s) {} do not exist; see {}",
                child.label(),
                timeout.as_secs_f64(),
                missing.join(", "),
                child.log.display()
            ))),
        }
    }

    /// The role runs on this host.
    fn is_here(&self, role: Role) -> bool {
        self.part.as_ref().is_none_or(|p| p.here.contains(&role))
    }

    /// Start this host's bridge and wait until it sees its peers (`ready/bridge`).
    #[expect(
        clippy::result_large_err,
        reason = "called once at start-up; the error carries the child to stop"
    )]
    fn start_bridge(
        &self,
        clock: &impl Clock,
        part: &HostPart,
    ) -> Result<ChildProc, (Option<ChildProc>, Ending)> {
        let program = self.hil_dir.join("hil-bridge");
        if !program.is_file() {
            return Err((
                None,
                Ending::Failed(format!(
                    "bridge: binary {} not found{}",
                    program.display(),
                    beside_hint(&program, &self.hil_dir)
                )),
            ));
        }
        let log = self.dir.join("bridge.log");
        let args = part.bridge_args(self.launch, &self.dir);
        let mut child = ChildProc::spawn("bridge", &program, &args, &log)
            .map_err(|e| (None, Ending::Failed(format!("bridge: {e:#}"))))?;
        // The bridge itself gives up after peer_timeout_s, naming the peers it waited for.
        let timeout = Duration::from_secs_f64(self.launch.peer_timeout_s) + Duration::from_secs(5);
        match self.wait_services(clock, &mut child, &[ready_mark_of("bridge")], timeout) {
            Ok(()) => {
                println!(
                    "hil run: bridge ready (pid {}), peers {}",
                    child.pid(),
                    part.peers.join(", ")
                );
                Ok(child)
            }
            Err(e) => Err((Some(child), self.ending_of(e))),
        }
    }

    fn ending_of(&self, e: NotReady) -> Ending {
        match e {
            NotReady::Interrupted => Ending::Interrupted(self.shutdown.signal()),
            NotReady::Failed(why) => Ending::Failed(why),
        }
    }

    /// Start every process, supervise them until the run ends, stop what is left.
    pub fn run(&self) -> anyhow::Result<Summary> {
        self.run_on(&MonotonicClock)
    }

    /// [`Self::run`] with the time read from `clock`.
    fn run_on(&self, clock: &impl Clock) -> anyhow::Result<Summary> {
        // Before the first child: an exit before the supervisor's first wait must leave
        // its byte in the SIGCHLD pipe.
        super::live_stack::child_exits()?;
        let mut children: Vec<ChildProc> = Vec::new();
        let mut specs: Vec<&ProcessSpec> = Vec::new();
        let mut bridge: Option<ChildProc> = None;
        let mut stop: Option<Ending> = None;
        // A host without the monitor starts its bridge first; the monitor's host right
        // after the monitor, which creates the services with its deeper queues.
        if let Some(part) = &self.part
            && !part.here.contains(&Role::Monitor)
        {
            match self.start_bridge(clock, part) {
                Ok(b) => bridge = Some(b),
                Err((b, e)) => {
                    bridge = b;
                    stop = Some(e);
                }
            }
        }
        let local = self
            .launch
            .processes
            .iter()
            .filter(|p| self.is_here(p.role));
        for spec in local {
            if stop.is_some() {
                break;
            }
            if let (Some(part), Some(b)) = (&self.part, bridge.as_mut()) {
                let before: Vec<Role> = Role::ALL
                    .into_iter()
                    .take_while(|r| *r != spec.role)
                    .filter(|r| part.remote.contains(r))
                    .collect();
                if let Err(e) = self.wait_remote(clock, b, &before) {
                    stop = Some(self.ending_of(e));
                    break;
                }
            }
            let program = spec.binary.resolve(&self.hil_dir);
            if !program.is_file() {
                stop = Some(Ending::Failed(format!(
                    "{}: {} {} not found{}",
                    spec.role.as_str(),
                    if spec.binary.is_hil() {
                        "binary"
                    } else {
                        "program"
                    },
                    program.display(),
                    beside_hint(&program, &self.hil_dir)
                )));
                break;
            }
            let log = self.dir.join(format!("{}.log", spec.role.as_str()));
            let mut child = self.start(spec, &program, &log)?;
            let ready = self.wait_ready(clock, &mut child, spec);
            let pid = child.pid();
            children.push(child);
            specs.push(spec);
            match ready {
                Ok(()) => println!("hil run: {} ready (pid {pid})", spec.role.as_str()),
                Err(e) => {
                    stop = Some(self.ending_of(e));
                    break;
                }
            }
            if let Some(part) = &self.part
                && spec.role == Role::Monitor
                && bridge.is_none()
            {
                match self.start_bridge(clock, part) {
                    Ok(b) => bridge = Some(b),
                    Err((b, e)) => {
                        bridge = b;
                        stop = Some(e);
                    }
                }
            }
        }
        let ending = match stop {
            Some(e) => e,
            None => self.supervise(clock, &mut children, &specs, bridge.as_mut())?,
        };
        let signal = match ending {
            Ending::Interrupted(sig) => sig,
            _ => libc::SIGTERM,
        };
        let mut killed = Vec::new();
        if let Some(mut b) = bridge {
            // The local processes are done: the bridge sends what they published last,
            // writes bridge.json and ends.
            if ending == Ending::Completed {
                killed = stop_all(
                    clock,
                    std::slice::from_mut(&mut b),
                    libc::SIGTERM,
                    &Ending::Failed(String::new()),
                )?;
            }
            children.push(b);
        }
        killed.extend(stop_all(clock, &mut children, signal, &ending)?);
        let lost = report_output(&mut children);
        // The run failed if any process did, even when the plant completed.
        let ending = match ending {
            Ending::Completed => match children
                .iter()
                .find(|c| !c.succeeded() && c.lost_output().is_none())
            {
                Some(c) => Ending::Failed(format!(
                    "{} ended with {}; see {}{}",
                    c.name,
                    c.describe(),
                    c.log.display(),
                    last_words_note(&c.log)
                )),
                None => match lost {
                    Some((code, why)) => Ending::OutputLost(code, why),
                    None => Ending::Completed,
                },
            },
            other => other,
        };
        let processes = children
            .iter()
            .map(|c| {
                format!(
                    "{} (pid {}): {}{}, log {}",
                    c.name,
                    c.pid(),
                    c.describe(),
                    if c.was_killed() { " (killed)" } else { "" },
                    c.log.display()
                )
            })
            .collect();
        Ok(Summary {
            ending,
            processes,
            killed,
        })
    }

    /// From "all started" until every process exited, one failed, or a signal came.
    /// Returns without stopping anything.
    ///
    /// Controller and monitor may exit 0 before the plant (they stop at its END_OF_RUN
    /// sample). From the first clean exit on, every process has [`FINISH_GRACE`] to end.
    /// The decisions are [`Supervisor`]'s, one round every [`RUN_POLL`], over the processes
    /// as [`LiveStack`] sees and restarts them.
    fn supervise(
        &self,
        clock: &impl Clock,
        children: &mut [ChildProc],
        specs: &[&ProcessSpec],
        bridge: Option<&mut ChildProc>,
    ) -> anyhow::Result<Ending> {
        let timing = Timing {
            poll_ns: RUN_POLL.as_nanos() as u64,
            idle_ns: RUN_IDLE.as_nanos() as u64,
            finish_grace_ns: FINISH_GRACE.as_nanos() as u64,
            bridge_max_restarts: BRIDGE_MAX_RESTARTS,
            bridge_backoff_s: BRIDGE_RESTART_BACKOFF_S,
        };
        let policies: Vec<(Role, hil_common::launchfile::RestartPolicy)> =
            specs.iter().map(|s| (s.role, s.restart)).collect();
        let mut machine = Supervisor::new(timing, &policies, bridge.is_some());
        let remote_marks = self
            .part
            .iter()
            .flat_map(|p| p.remote.iter().map(|r| ready_mark(*r)))
            .collect();
        let mut edge = LiveStack {
            run: self,
            children,
            specs,
            bridge,
            remote_marks,
        };
        let verdict = supervise(&mut machine, &mut edge, clock)?;
        Ok(edge.ending_of(verdict))
    }
}

impl Stoppable for ChildProc {
    type Error = anyhow::Error;
    fn signal(&mut self, signal: i32) -> anyhow::Result<()> {
        ChildProc::signal(self, signal)
    }
    fn is_running(&mut self) -> anyhow::Result<bool> {
        ChildProc::is_running(self)
    }
}

/// Say what was lost of each child's output and print the stderr tail of those that failed
/// or whose log could not be written. Returns the exit code for the lost output
/// ([`hil_common::exit_code::OUT_OF_SPACE`] first) and what was lost, if anything was.
fn report_output(children: &mut [ChildProc]) -> Option<(u8, String)> {
    use hil_common::exit_code::{OUT_OF_SPACE, OUTPUT_UNWRITABLE};
    let mut lost: Vec<(u8, String)> = Vec::new();
    for c in children.iter_mut() {
        let failed = !c.succeeded();
        let (name, described, monitor_code) = (c.name.clone(), c.describe(), c.lost_output());
        let out = c.output();
        let log_failure = out.failure();
        if let Some(f) = &log_failure {
            let code = if f.out_of_space {
                OUT_OF_SPACE
            } else {
                OUTPUT_UNWRITABLE
            };
            lost.push((code, format!("{name}'s log: {}", f.message)));
        }
        if let Some(code) = monitor_code {
            lost.push((
                code,
                format!("{name} ended with {described}: some of its files could not be written"),
            ));
        }
        if failed || log_failure.is_some() {
            let tail = out.tail();
            if !tail.is_empty() {
                eprintln!(
                    "hil run: the last {} line(s) of {name}'s stderr ({described}):",
                    tail.len()
                );
                for line in tail {
                    eprintln!("  {name}: {line}");
                }
            }
        }
    }
    let code = if lost.iter().any(|(c, _)| *c == OUT_OF_SPACE) {
        OUT_OF_SPACE
    } else {
        lost.first()?.0
    };
    let why = lost
        .into_iter()
        .map(|(_, w)| w)
        .collect::<Vec<_>>()
        .join("; ");
    Some((code, why))
}

/// Ask every running child to stop with `signal`, wait up to [`STOP_GRACE`], kill the
/// rest ([`super::machine::stop`]). Returns the names of the killed ones (and says so on
/// stderr).
fn stop_all(
    clock: &impl Clock,
    children: &mut [ChildProc],
    signal: i32,
    ending: &Ending,
) -> anyhow::Result<Vec<String>> {
    if *ending == Ending::Completed {
        return Ok(vec![]);
    }
    let late = stop_within(
        clock,
        children,
        signal,
        STOP_GRACE.as_nanos() as u64,
        POLL.as_nanos() as u64,
    )?;
    let mut killed = Vec::new();
    for i in late {
        let c = &mut children[i];
        if c.is_running()? {
            eprintln!(
                "hil run: {} (pid {}) did not exit within {} s of signal {signal}; killing it",
                c.name,
                c.pid(),
                STOP_GRACE.as_secs()
            );
            c.kill()?;
            killed.push(c.name.clone());
        }
    }
    Ok(killed)
}

fn beside_hint(program: &Path, hil_dir: &Path) -> String {
    if program.parent() == Some(hil_dir) {
        let name = program
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        format!(" (it is looked up next to hil; build it, e.g. `cargo build --bin {name}`)")
    } else {
        String::new()
    }
}
