//! One child process of the stack: spawned with its output copied into `<dir>/<name>.log`
//! by `hil run` ([`super::child_log`]).

use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};
use std::thread::JoinHandle;
use std::time::Duration;

use anyhow::Context;

use super::child_log::{ChildLog, join_copiers};

/// How long the last lines of an exited process may take to reach its log.
const COPY_GRACE: Duration = Duration::from_secs(1);

/// How a program that is not one of hil's is started (`command = [...]` in a launch
/// file): in its own directory, with its real-time settings applied before `exec`.
#[derive(Debug, Clone)]
pub struct Foreign {
    /// Where it runs (the launch file's directory).
    pub dir: PathBuf,
    /// Its real-time settings, applied between fork and exec.
    pub rt: hil_common::rt::PreExec,
    /// The command as written (`python3 pid.py`), for messages.
    pub shown: String,
}

/// A started process and how it ended (once it did).
#[derive(Debug)]
pub struct ChildProc {
    /// Process name (its role: monitor, controller, plant).
    pub name: String,
    /// Where its stdout and stderr go.
    pub log: PathBuf,
    output: ChildLog,
    copiers: Vec<JoinHandle<()>>,
    child: Child,
    status: Option<ExitStatus>,
    killed: bool,
    foreign: Option<Foreign>,
}

impl ChildProc {
    /// Start `program args...` with stdin closed and stdout+stderr copied to `log` (a log
    /// that cannot be created or written does not stop the child; see
    /// [`super::child_log`]).
    ///
    /// The child gets SIGTERM if `hil run` itself dies (PR_SET_PDEATHSIG), so no process
    /// outlives a killed launcher.
    pub fn spawn(name: &str, program: &Path, args: &[String], log: &Path) -> anyhow::Result<Self> {
        Self::spawn_into(name, program, args, ChildLog::create(name, log), None)
    }

    /// Start a program that is not one of hil's, as [`Self::spawn`] does, in `foreign.dir`
    /// and with `foreign.rt` applied to it before `exec` (see [`Foreign`]).
    pub fn spawn_foreign(
        name: &str,
        program: &Path,
        args: &[String],
        log: &Path,
        foreign: Foreign,
    ) -> anyhow::Result<Self> {
        Self::spawn_into(
            name,
            program,
            args,
            ChildLog::create(name, log),
            Some(foreign),
        )
    }

    /// Start it again after a failure, appending to the same log (and tail).
    pub fn respawn(&mut self, program: &Path, args: &[String]) -> anyhow::Result<Self> {
        join_copiers(&mut self.copiers, COPY_GRACE);
        Self::spawn_into(
            &self.name,
            program,
            args,
            self.output.clone(),
            self.foreign.clone(),
        )
    }

    /// Its name for messages: `controller`, or `controller (command `python3 pid.py`)`.
    pub fn label(&self) -> String {
        match &self.foreign {
            Some(f) => format!("{} (command `{}`)", self.name, f.shown),
            None => self.name.clone(),
        }
    }

    /// What a program that is not one of hil's did not get of its real-time settings.
    pub fn rt_shortfalls(&self) -> Vec<String> {
        self.foreign
            .as_ref()
            .map(|f| f.rt.shortfalls(self.pid()))
            .unwrap_or_default()
    }

    fn spawn_into(
        name: &str,
        program: &Path,
        args: &[String],
        output: ChildLog,
        foreign: Option<Foreign>,
    ) -> anyhow::Result<Self> {
        let mut cmd = Command::new(program);
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped());
        let pre = foreign.as_ref().map(|f| f.rt);
        if let Some(f) = &foreign {
            cmd.current_dir(&f.dir);
            if f.rt.lock_memory() {
                cmd.env(hil_common::rt::LOCK_MEMORY_ENV, "1");
            }
        }
        // SAFETY: prctl and the settings' system calls are async-signal-safe and touch no
        // memory of the parent (`PreExec` is plain data, copied into the closure).
        unsafe {
            cmd.pre_exec(move || {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                if let Some(pre) = &pre {
                    pre.apply_in_child()?;
                }
                Ok(())
            });
        }
        let dir = foreign.as_ref().map(|f| f.dir.clone());
        let mut child = cmd.spawn().with_context(|| {
            if let Some(dir) = &dir {
                format!(
                    "cannot start {name} ({} in {}): the program or its directory is missing, or its required real-time settings could not be applied",
                    program.display(),
                    dir.display()
                )
            } else {
                format!("cannot start {name} ({})", program.display())
            }
        })?;
        let mut copiers = Vec::new();
        if let Some(out) = child.stdout.take() {
            copiers.push(output.copy(out, false));
        }
        if let Some(err) = child.stderr.take() {
            copiers.push(output.copy(err, true));
        }
        Ok(Self {
            name: name.into(),
            log: output.path(),
            output,
            copiers,
            child,
            status: None,
            killed: false,
            foreign,
        })
    }

    /// Its output: the log's failure, if any, and the tail of its stderr. Waits (briefly)
    /// for the last lines of a process that has exited.
    pub fn output(&mut self) -> &ChildLog {
        if self.status.is_some() {
            join_copiers(&mut self.copiers, COPY_GRACE);
        }
        &self.output
    }

    /// Process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// The exit status, if it has exited (reaps it without blocking).
    pub fn poll(&mut self) -> anyhow::Result<Option<ExitStatus>> {
        if self.status.is_none() {
            self.status = self
                .child
                .try_wait()
                .with_context(|| format!("cannot wait for {}", self.name))?;
        }
        Ok(self.status)
    }

    /// Still running.
    pub fn is_running(&mut self) -> anyhow::Result<bool> {
        Ok(self.poll()?.is_none())
    }

    /// Send `signal` if it is still running.
    pub fn signal(&mut self, signal: i32) -> anyhow::Result<()> {
        if self.is_running()? {
            // SAFETY: plain kill(2) on our own, not yet reaped child.
            unsafe { libc::kill(self.pid() as libc::pid_t, signal) };
        }
        Ok(())
    }

    /// SIGKILL it if it is still running and reap it.
    pub fn kill(&mut self) -> anyhow::Result<()> {
        if self.is_running()? {
            self.killed = true;
            let _ = self.child.kill();
            self.status = Some(self.child.wait()?);
        }
        Ok(())
    }

    /// It was killed by [`ChildProc::kill`].
    pub fn was_killed(&self) -> bool {
        self.killed
    }

    /// It exited with status 0.
    pub fn succeeded(&self) -> bool {
        self.status.is_some_and(|s| s.success())
    }

    /// Its exit code, if it exited (not killed by a signal).
    pub fn exit_code(&self) -> Option<i32> {
        self.status.and_then(|s| s.code())
    }

    /// It exited with [`hil_common::exit_code::OUT_OF_SPACE`] or
    /// [`hil_common::exit_code::OUTPUT_UNWRITABLE`]: it ran to the end, but some of its
    /// files could not be written.
    pub fn lost_output(&self) -> Option<u8> {
        use hil_common::exit_code::{OUT_OF_SPACE, OUTPUT_UNWRITABLE};
        match self.exit_code() {
            Some(c) if c == i32::from(OUT_OF_SPACE) => Some(OUT_OF_SPACE),
            Some(c) if c == i32::from(OUTPUT_UNWRITABLE) => Some(OUTPUT_UNWRITABLE),
            _ => None,
        }
    }

    /// How it ended, for messages: `exit 0`, `exit 2`, `signal 9`, `running`.
    pub fn describe(&self) -> String {
        use std::os::unix::process::ExitStatusExt;
        match self.status {
            None => "running".into(),
            Some(s) => match (s.code(), s.signal()) {
                (Some(c), _) => format!("exit {c}"),
                (None, Some(sig)) => format!("signal {sig}"),
                _ => format!("{s}"),
            },
        }
    }
}
