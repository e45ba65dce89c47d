//! The running stack's processes as the supervisor's state machine sees them
//! ([`StackEdge`] over [`ChildProc`]s): each poll round looks at the stop flag, the bridge,
//! the readiness marks of the processes on other hosts and every local process; the actions
//! are done here, with the messages `hil run` prints, and the verdict is worded as an
//! [`Ending`].

use std::sync::OnceLock;

use hil_common::clock::Clock;
use hil_common::launchfile::{ProcessSpec, Role};
use hil_common::services::ServiceId;
use hil_common::transport::{SignalPipe, missing_services};

use super::child::ChildProc;
use super::machine::supervision::{Action, ChildState, Notice, Observation, StackEdge, Verdict};
use super::stack::{BRIDGE_MAX_RESTARTS, Ending, FINISH_GRACE, StackRun, last_words_note};

/// The running stack's processes, as [`super::machine::supervision::supervise`] observes and
/// restarts them.
pub struct LiveStack<'r, 'a> {
    /// The stack being run.
    pub run: &'r StackRun<'a>,
    /// Its local processes, in start order.
    pub children: &'r mut [ChildProc],
    /// Their specs, in the same order.
    pub specs: &'r [&'r ProcessSpec],
    /// This host's bridge, if the stack runs across hosts.
    pub bridge: Option<&'r mut ChildProc>,
    /// The readiness marks of the processes on other hosts.
    pub remote_marks: Vec<ServiceId>,
}

impl LiveStack<'_, '_> {
    /// The bridge, which the machine only mentions when there is one.
    fn bridge(&mut self) -> &mut ChildProc {
        self.bridge
            .as_deref_mut()
            .expect("the supervisor acts on the bridge only when there is one")
    }

    /// The message of `notice`, on stderr.
    fn say(&mut self, notice: Notice) {
        match notice {
            Notice::BridgeRestarting { attempt, wait_s } => {
                let b = self.bridge();
                eprintln!(
                    "hil run: the bridge (pid {}) ended with {}; restarting it ({attempt} of {BRIDGE_MAX_RESTARTS}) in {wait_s:.2} s",
                    b.pid(),
                    b.describe(),
                );
            }
            Notice::Restarting {
                index,
                attempt,
                of,
                wait_s,
            } => {
                let c = &self.children[index];
                eprintln!(
                    "hil run: {} (pid {}) ended with {}; restarting it ({attempt} of {of}) in {wait_s:.2} s",
                    c.name,
                    c.pid(),
                    c.describe(),
                );
            }
            Notice::MonitorLostOutput { index, code } => eprintln!(
                "hil run: the monitor (pid {}) ended with exit {code}: some of its files could not be written (see its stderr below)",
                self.children[index].pid()
            ),
            Notice::MonitorLost { index } => {
                let c = &self.children[index];
                eprintln!(
                    "hil run: the monitor (pid {}) ended with {}; the loop runs on unobserved (no report for this run)",
                    c.pid(),
                    c.describe()
                );
            }
            Notice::RestartCancelled { index } => eprintln!(
                "hil run: restart of {} cancelled: the run is finishing",
                self.children[index].name
            ),
        }
    }

    /// How the run ended, in words.
    pub fn ending_of(&mut self, verdict: Verdict) -> Ending {
        let after = |restarts: u32| {
            if restarts > 0 {
                format!(" after {restarts} restarts")
            } else {
                String::new()
            }
        };
        match verdict {
            Verdict::Completed => Ending::Completed,
            Verdict::Interrupted => Ending::Interrupted(self.run.shutdown.signal()),
            Verdict::BridgeFailed { restarts } => {
                let b = self.bridge();
                Ending::Failed(format!(
                    "the bridge ended with {}{}; see {}",
                    b.describe(),
                    after(restarts),
                    b.log.display()
                ))
            }
            Verdict::RemoteGone => Ending::Failed(format!(
                "the processes on the other hosts ({}) were gone for {} s while {} still ran here",
                self.run
                    .part
                    .as_ref()
                    .map(|p| p
                        .remote
                        .iter()
                        .map(|r| r.as_str())
                        .collect::<Vec<_>>()
                        .join(", "))
                    .unwrap_or_default(),
                FINISH_GRACE.as_secs(),
                self.children
                    .iter()
                    .map(|c| c.name.clone())
                    .collect::<Vec<_>>()
                    .join(", ")
            )),
            Verdict::ChildFailed { index, restarts } => {
                let c = &self.children[index];
                Ending::Failed(format!(
                    "{} ended with {}{}; see {}{}",
                    c.name,
                    c.describe(),
                    after(restarts),
                    c.log.display(),
                    last_words_note(&c.log)
                ))
            }
            Verdict::StillRunning { running } => Ending::Failed(format!(
                "{} still running {} s after the first process finished",
                running
                    .iter()
                    .map(|&i| self.children[i].name.clone())
                    .collect::<Vec<_>>()
                    .join(", "),
                FINISH_GRACE.as_secs()
            )),
        }
    }
}

impl StackEdge for LiveStack<'_, '_> {
    type Error = anyhow::Error;

    /// Nothing else is looked at once the stop flag is raised.
    fn observe(&mut self) -> anyhow::Result<Observation> {
        if self.run.shutdown.is_raised() {
            return Ok(Observation {
                signal: true,
                bridge_ended: None,
                remote_present: None,
                children: Vec::new(),
            });
        }
        let bridge_ended = match self.bridge.as_deref_mut() {
            Some(b) => Some(b.poll()?.is_some()),
            None => None,
        };
        // A process on another host that stays gone (its host's run ended or failed, or
        // the link is down) for FINISH_GRACE ends the run here too.
        let remote_present = if self.remote_marks.is_empty() {
            None
        } else {
            Some(missing_services(&self.run.names, &self.remote_marks)?.is_empty())
        };
        let mut children = Vec::with_capacity(self.children.len());
        for c in self.children.iter_mut() {
            children.push(match c.poll()? {
                None => ChildState::Running,
                Some(s) if s.success() => ChildState::Succeeded,
                Some(_) => ChildState::Failed {
                    lost_output: c.lost_output(),
                },
            });
        }
        Ok(Observation {
            signal: false,
            bridge_ended,
            remote_present,
            children,
        })
    }

    fn act(&mut self, action: &Action) -> anyhow::Result<()> {
        match *action {
            Action::Say(notice) => self.say(notice),
            Action::RestartBridge => {
                let run = self.run;
                if let Some(part) = &run.part {
                    let b = self.bridge();
                    *b = b.respawn(
                        &run.hil_dir.join("hil-bridge"),
                        &part.bridge_args(run.launch, &run.dir),
                    )?;
                    println!("hil run: bridge restarted (pid {})", b.pid());
                }
            }
            Action::Restart(i) => {
                let spec = self.specs[i];
                let program = spec.binary.resolve(&self.run.hil_dir);
                let mut args = self.run.args_of(spec)?;
                if spec.role == Role::Monitor {
                    // It continues the record of the one that died (same run directory).
                    args.push("--resume".into());
                }
                let fresh = self.children[i].respawn(&program, &args)?;
                println!("hil run: {} restarted (pid {})", fresh.name, fresh.pid());
                self.children[i] = fresh;
            }
            Action::Wait { .. } | Action::Finish(_) => {}
        }
        Ok(())
    }

    /// One `ppoll` on the SIGCHLD pipe and the stop request's pipe, until `until_ns`: a
    /// child that ends, or SIGINT/SIGTERM, ends the wait at once.
    fn wait_until<C: Clock>(&mut self, clock: &C, until_ns: u64) -> anyhow::Result<()> {
        let left = until_ns.saturating_sub(clock.now_ns());
        child_exits()?.wait(std::time::Duration::from_nanos(left))?;
        Ok(())
    }
}

/// The process's SIGCHLD pipe, installed by the first call (`StackRun::run_on` makes it
/// before it starts any child, so that no exit goes unsignalled).
pub(super) fn child_exits() -> anyhow::Result<&'static SignalPipe> {
    static PIPE: OnceLock<SignalPipe> = OnceLock::new();
    if let Some(p) = PIPE.get() {
        return Ok(p);
    }
    let pipe = SignalPipe::install(&[libc::SIGCHLD])?;
    Ok(PIPE.get_or_init(|| pipe))
}
