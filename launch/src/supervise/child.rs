//! One child process of the stack: spawned with its output in `<dir>/<name>.log`.

use std::fs::File;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, ExitStatus, Stdio};

use anyhow::Context;

/// A started process and how it ended (once it did).
#[derive(Debug)]
pub struct ChildProc {
    /// Process name (its role: monitor, controller, plant).
    pub name: String,
    /// Where its stdout and stderr go.
    pub log: PathBuf,
    child: Child,
    status: Option<ExitStatus>,
    killed: bool,
}

impl ChildProc {
    /// Start `program args...` with stdin closed and stdout+stderr appended to `log`.
    ///
    /// The child gets SIGTERM if `hil run` itself dies (PR_SET_PDEATHSIG), so no process
    /// outlives a killed launcher.
    pub fn spawn(name: &str, program: &Path, args: &[String], log: &Path) -> anyhow::Result<Self> {
        let out = File::create(log).with_context(|| format!("cannot create {}", log.display()))?;
        Self::spawn_into(name, program, args, log, out)
    }

    /// Start it again after a failure, appending to the same log.
    pub fn respawn(&self, program: &Path, args: &[String]) -> anyhow::Result<Self> {
        let out = std::fs::OpenOptions::new()
            .append(true)
            .open(&self.log)
            .with_context(|| format!("cannot open {}", self.log.display()))?;
        Self::spawn_into(&self.name, program, args, &self.log, out)
    }

    fn spawn_into(
        name: &str,
        program: &Path,
        args: &[String],
        log: &Path,
        out: File,
    ) -> anyhow::Result<Self> {
        let err = out.try_clone()?;
        let mut cmd = Command::new(program);
        cmd.args(args)
            .stdin(Stdio::null())
            .stdout(Stdio::from(out))
            .stderr(Stdio::from(err));
        // SAFETY: prctl is async-signal-safe and touches no memory of the parent.
        unsafe {
            cmd.pre_exec(|| {
                if libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM) != 0 {
                    return Err(std::io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let child = cmd
            .spawn()
            .with_context(|| format!("cannot start {name} ({})", program.display()))?;
        Ok(Self {
            name: name.into(),
            log: log.into(),
            child,
            status: None,
            killed: false,
        })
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
