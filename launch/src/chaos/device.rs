//! The Modbus device under chaos: `hil soak --chaos-device CMD` starts it, kills it and
//! starts it again on the same port.
//!
//! `CMD` is a shell command line (`sh -c`), run in its own process group from the
//! directory `hil soak` runs in, its output appended to `<run dir>/device.log`. The soak
//! starts it before the stack and waits until the scenario's `[plant.modbus]` address
//! accepts connections; the `restart-device` fault SIGKILLs the whole group (a power cut
//! or a crash) and starts `CMD` again; the device is stopped (SIGTERM, then SIGKILL) when
//! the soak ends. A device that keeps its state across restarts is the command's business
//! (`tools/cstr_device.py --state FILE`).

use std::net::{TcpStream, ToSocketAddrs};
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// How long a (re)started device may take to accept connections.
pub const LISTEN_TIMEOUT: Duration = Duration::from_secs(30);

/// What went wrong with the device command.
#[derive(Debug, thiserror::Error)]
pub enum DeviceError {
    /// Something already listens on the device's address: the command would not be the
    /// device the bridge talks to.
    #[error(
        "--chaos-device: {addr} already accepts connections before the device command started; stop what listens there (hil soak must own the device it restarts)"
    )]
    AddressInUse {
        /// `host:port`.
        addr: String,
    },
    /// The command could not be started.
    #[error("--chaos-device `{cmd}`: cannot start: {source}")]
    Spawn {
        /// The command line.
        cmd: String,
        /// The OS error.
        source: std::io::Error,
    },
    /// The command exited before it listened.
    #[error(
        "--chaos-device `{cmd}` exited ({status}) before {addr} accepted connections; see {log}"
    )]
    Exited {
        /// The command line.
        cmd: String,
        /// `host:port`.
        addr: String,
        /// Its exit status.
        status: std::process::ExitStatus,
        /// Its output.
        log: PathBuf,
    },
    /// The command did not listen in time.
    #[error(
        "--chaos-device `{cmd}`: {addr} does not accept connections {secs} s after the start; see {log}"
    )]
    NotListening {
        /// The command line.
        cmd: String,
        /// `host:port`.
        addr: String,
        /// The time waited, s.
        secs: u64,
        /// Its output.
        log: PathBuf,
    },
}

/// The device's process (group), started by the soak.
#[derive(Debug)]
pub struct DeviceProcess {
    cmd: String,
    addr: String,
    log: PathBuf,
    child: Option<Child>,
    starts: u32,
}

fn accepts(addr: &str) -> bool {
    addr.to_socket_addrs()
        .ok()
        .and_then(|mut a| a.next())
        .is_some_and(|a| TcpStream::connect_timeout(&a, Duration::from_millis(200)).is_ok())
}

impl DeviceProcess {
    /// Start `cmd` for the device at `host:port`, output appended to `log`; returns once
    /// the address accepts connections.
    pub fn start(cmd: &str, host: &str, port: u16, log: &Path) -> Result<Self, DeviceError> {
        let addr = format!("{host}:{port}");
        if accepts(&addr) {
            return Err(DeviceError::AddressInUse { addr });
        }
        let mut d = Self {
            cmd: cmd.into(),
            addr,
            log: log.to_path_buf(),
            child: None,
            starts: 0,
        };
        d.spawn()?;
        Ok(d)
    }

    /// Its pid (the group's leader), if it runs.
    pub fn pid(&self) -> Option<i32> {
        self.child.as_ref().map(|c| c.id() as i32)
    }

    /// How often it was started.
    pub fn starts(&self) -> u32 {
        self.starts
    }

    fn spawn(&mut self) -> Result<(), DeviceError> {
        let out = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&self.log)
            .map_err(|source| self.spawn_error(source))?;
        let err = out.try_clone().map_err(|source| self.spawn_error(source))?;
        let child = Command::new("sh")
            .args(["-c", &self.cmd])
            .stdin(Stdio::null())
            .stdout(out)
            .stderr(err)
            .process_group(0)
            .spawn()
            .map_err(|source| self.spawn_error(source))?;
        self.child = Some(child);
        self.starts += 1;
        let t0 = Instant::now();
        while !accepts(&self.addr) {
            if let Some(c) = self.child.as_mut()
                && let Ok(Some(status)) = c.try_wait()
            {
                self.child = None;
                return Err(DeviceError::Exited {
                    cmd: self.cmd.clone(),
                    addr: self.addr.clone(),
                    status,
                    log: self.log.clone(),
                });
            }
            if t0.elapsed() > LISTEN_TIMEOUT {
                self.kill_group(libc::SIGKILL);
                return Err(DeviceError::NotListening {
                    cmd: self.cmd.clone(),
                    addr: self.addr.clone(),
                    secs: LISTEN_TIMEOUT.as_secs(),
                    log: self.log.clone(),
                });
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        Ok(())
    }

    fn spawn_error(&self, source: std::io::Error) -> DeviceError {
        DeviceError::Spawn {
            cmd: self.cmd.clone(),
            source,
        }
    }

    /// Signal the whole group and reap the leader (SIGKILL) or give it a second (else).
    fn kill_group(&mut self, sig: i32) {
        let Some(mut c) = self.child.take() else {
            return;
        };
        // SAFETY: kill(2) of the process group this soak created for the device.
        unsafe { libc::kill(-(c.id() as i32), sig) };
        if sig != libc::SIGKILL {
            let t0 = Instant::now();
            while t0.elapsed() < Duration::from_secs(1) {
                if let Ok(Some(_)) = c.try_wait() {
                    return;
                }
                std::thread::sleep(Duration::from_millis(10));
            }
            // SAFETY: as above.
            unsafe { libc::kill(-(c.id() as i32), libc::SIGKILL) };
        }
        let _ = c.wait();
    }

    /// Start it again on the same address; returns once it accepts connections.
    pub fn restart(&mut self) -> Result<(), DeviceError> {
        self.kill_group(libc::SIGKILL);
        self.spawn()
    }
}

impl Drop for DeviceProcess {
    fn drop(&mut self) {
        self.kill_group(libc::SIGTERM);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_device_is_started_restarted_on_its_port_and_stopped() {
        let dir = std::env::temp_dir().join(format!("hil-chaos-device-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let port = std::net::TcpListener::bind(("127.0.0.1", 0))
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        // A stand-in device: anything that listens on the port.
        let cmd = format!(
            "exec python3 -c 'import socket,time; s=socket.socket(); s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1); s.bind((\"127.0.0.1\", {port})); s.listen(); time.sleep(60)'"
        );
        let log = dir.join("device.log");
        let mut d = DeviceProcess::start(&cmd, "127.0.0.1", port, &log).unwrap();
        let first = d.pid().unwrap();
        // A second one on the same address is refused: it would not be the soak's device.
        assert!(matches!(
            DeviceProcess::start(&cmd, "127.0.0.1", port, &log),
            Err(DeviceError::AddressInUse { .. })
        ));
        d.restart().unwrap();
        assert_ne!(d.pid().unwrap(), first);
        assert_eq!(d.starts(), 2);
        assert!(accepts(&format!("127.0.0.1:{port}")));
        drop(d);
        assert!(!accepts(&format!("127.0.0.1:{port}")));
        // A command that fails says so.
        let e = DeviceProcess::start("exit 3", "127.0.0.1", port, &log).unwrap_err();
        assert!(e.to_string().contains("exited"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
