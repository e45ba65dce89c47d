//! `tools/cstr_device.py`, the pymodbus CSTR, as the tests run it: on a free loopback port,
//! pymodbus installed on first use (once per test process), killed when dropped.

use std::io::Read;
use std::net::{Ipv4Addr, TcpListener, TcpStream};
use std::path::{Path, PathBuf};
use std::process::{Child, Command};
use std::time::{Duration, Instant};

use crate::workspace;

/// The pymodbus release the device emulator is written against.
pub const PYMODBUS: &str = "3.16.1";

/// Install pymodbus once for this test process if `python3` does not have it.
pub fn ensure_pymodbus() {
    crate::ensure_python_package("pymodbus", &format!("pymodbus=={PYMODBUS}"));
}

/// A loopback port nobody listens on right now, below the kernel's ephemeral range.
///
/// A port the kernel hands out (bind to port 0) is free only until the next outgoing
/// connection anywhere on the host takes it as its source port, which can happen before
/// the test's server binds it (a device that then fails with "address in use", seen once
/// right after a full suite run). Ports below `net.ipv4.ip_local_port_range` are never
/// given to outgoing connections, so only another explicit bind can collide, and that is
/// ruled out by the bind below and made unlikely by the random pick.
pub fn free_port() -> u16 {
    let low = std::fs::read_to_string("/proc/sys/net/ipv4/ip_local_port_range")
        .ok()
        .and_then(|s| s.split_whitespace().next()?.parse::<u16>().ok())
        .unwrap_or(32768);
    let (from, to) = (10_000u16, low.saturating_sub(1));
    if to > from {
        use std::hash::{BuildHasher, RandomState};
        let random = RandomState::new();
        for attempt in 0u32..200 {
            let span = u64::from(to - from) + 1;
            let port = from + (random.hash_one(attempt) % span) as u16;
            if TcpListener::bind((Ipv4Addr::LOCALHOST, port)).is_ok() {
                return port;
            }
        }
    }
    TcpListener::bind((Ipv4Addr::LOCALHOST, 0))
        .and_then(|l| l.local_addr())
        .expect("bind an ephemeral loopback port")
        .port()
}

/// The pymodbus CSTR device on 127.0.0.1:`port`, killed when dropped.
pub struct Device {
    port: u16,
    dir: PathBuf,
    args: Vec<String>,
    child: Option<Child>,
}

impl Device {
    /// The device at `period_s` per step, 10 sub-steps, logging every written u to
    /// `dir/device-u.log` and keeping its state in `dir/device-state.json` (so that a
    /// restarted device resumes); its output goes to `dir/device.out`.
    pub fn start(dir: &Path, port: u16, period_s: f64) -> Self {
        let log = dir.join("device-u.log").display().to_string();
        let state = dir.join("device-state.json").display().to_string();
        let args = [
            "--period",
            &period_s.to_string(),
            "--substeps",
            "10",
            "--log",
            &log,
        ]
        .into_iter()
        .chain(["--state", &state])
        .map(String::from)
        .collect();
        Self::start_with(dir, port, args)
    }

    /// The device with `args` after its port (as a user would start it); output to
    /// `dir/device.out`. Returns once it accepts connections.
    pub fn start_with(dir: &Path, port: u16, args: Vec<String>) -> Self {
        ensure_pymodbus();
        let mut d = Self {
            port,
            dir: dir.to_path_buf(),
            args,
            child: None,
        };
        d.spawn();
        d
    }

    /// The device's log of written commands (with [`Device::start`]).
    pub fn log(&self) -> PathBuf {
        self.dir.join("device-u.log")
    }

    /// Start (again, after [`Device::kill`]) and wait until it listens.
    pub fn spawn(&mut self) {
        let out = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(self.dir.join("device.out"))
            .unwrap();
        let child = Command::new("python3")
            .arg(workspace().join("tools/cstr_device.py"))
            .arg(self.port.to_string())
            .args(&self.args)
            .stdout(out.try_clone().unwrap())
            .stderr(out)
            .spawn()
            .expect("python3 runs the device");
        self.child = Some(child);
        let t0 = Instant::now();
        while TcpStream::connect((Ipv4Addr::LOCALHOST, self.port)).is_err() {
            if let Some(status) = self.child.as_mut().unwrap().try_wait().unwrap() {
                let mut text = String::new();
                let _ = std::fs::File::open(self.dir.join("device.out"))
                    .map(|mut f| f.read_to_string(&mut text));
                panic!("the device exited ({status}):\n{text}");
            }
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "the device does not listen on port {}",
                self.port
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    }

    /// SIGKILL, as a power cut or a crash would.
    pub fn kill(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    /// Every command the actuator received, in order (both lifetimes of the device).
    pub fn written(&self) -> Vec<f64> {
        read_written(&self.log())
    }
}

/// The commands a device logged with `--log FILE` (`t_s,u` lines), in order.
pub fn read_written(log: &Path) -> Vec<f64> {
    std::fs::read_to_string(log)
        .unwrap_or_default()
        .lines()
        .map(|l| {
            let v = l.split(',').nth(1).expect("t_s,u");
            v.trim()
                .parse::<f64>()
                .unwrap_or_else(|e| panic!("device log line `{l}`: {e}"))
        })
        .collect()
}

impl Drop for Device {
    fn drop(&mut self) {
        self.kill();
    }
}
