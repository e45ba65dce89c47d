//! `tools/cstr_opcua_device.py`, the asyncua CSTR, as the tests run it: on a free loopback
//! port, in the tests' venv, killed when dropped; and `tools/opcua_certs.py`'s certificates.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use crate::python::venv_python;
use crate::workspace;

/// The endpoint path the device serves.
pub const PATH: &str = "/hil/cstr";
/// The application URI the certificates give the client: the plant's default.
pub const CLIENT_URI: &str = "urn:hil:plant";

/// The asyncua CSTR device on 127.0.0.1:`port`, killed when dropped.
pub struct OpcuaDevice {
    port: u16,
    dir: PathBuf,
    args: Vec<String>,
    child: Option<Child>,
}

impl OpcuaDevice {
    /// The device with `args` after its port, logging every written u to
    /// `dir/device-u.log` and keeping its state in `dir/device-state.json` (a restarted
    /// device resumes); output to `dir/device.out`. Returns once it printed `ready`.
    pub fn start(dir: &Path, port: u16, args: &[&str]) -> Self {
        let log = dir.join("device-u.log").display().to_string();
        let state = dir.join("device-state.json").display().to_string();
        let mut all: Vec<String> = args.iter().map(|s| s.to_string()).collect();
        all.extend(["--log".into(), log, "--state".into(), state]);
        let mut d = Self {
            port,
            dir: dir.to_path_buf(),
            args: all,
            child: None,
        };
        d.spawn();
        d
    }

    /// `opc.tcp://127.0.0.1:PORT/hil/cstr`.
    pub fn endpoint(&self) -> String {
        format!("opc.tcp://127.0.0.1:{}{PATH}", self.port)
    }

    /// Start (again, after [`Self::kill`]) and wait for its `ready` line.
    pub fn spawn(&mut self) {
        let out_path = self.dir.join("device.out");
        let ready = self.dir.join("device.ready");
        let _ = std::fs::remove_file(&ready);
        let err = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(&out_path)
            .unwrap();
        let child = Command::new(venv_python())
            .arg(workspace().join("tools/cstr_opcua_device.py"))
            .arg(self.port.to_string())
            .args(&self.args)
            .stdout(std::fs::File::create(&ready).unwrap())
            .stderr(err)
            .stdin(Stdio::null())
            .spawn()
            .expect("the venv's python runs the device");
        self.child = Some(child);
        let t0 = Instant::now();
        loop {
            let text = std::fs::read_to_string(&ready).unwrap_or_default();
            if text.contains("ready ") {
                return;
            }
            if let Some(status) = self.child.as_mut().unwrap().try_wait().unwrap() {
                let mut text = String::new();
                let _ = std::fs::File::open(&out_path).map(|mut f| f.read_to_string(&mut text));
                panic!("the OPC UA device exited ({status}):\n{text}");
            }
            // asyncua takes about 5 s to listen on this kind of VM; a loaded one, more.
            assert!(
                t0.elapsed() < Duration::from_secs(60),
                "the OPC UA device is not ready on port {} after 60 s",
                self.port
            );
            std::thread::sleep(Duration::from_millis(50));
        }
    }

    /// SIGKILL, as a power cut or a crash would.
    pub fn kill(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    /// Every command the actuator received, in order (all lifetimes of the device).
    pub fn written(&self) -> Vec<f64> {
        crate::device::read_written(&self.dir.join("device-u.log"))
    }

    /// Read a node's value with asyncua's own client (anonymous, no security): the server
    /// side's view, e.g. `ns=2;s=Reactor.HeartbeatsSeen`.
    pub fn read(&self, node: &str) -> String {
        let script = format!(
            "import asyncio\nfrom asyncua import Client\n\
             async def main():\n    async with Client('{}') as c:\n        print((await c.get_node('{node}').read_value()))\n\
             asyncio.run(main())\n",
            self.endpoint()
        );
        let o = Command::new(venv_python())
            .args(["-c", &script])
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "asyncua read of {node}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        String::from_utf8_lossy(&o.stdout).trim().to_string()
    }
}

impl Drop for OpcuaDevice {
    fn drop(&mut self) {
        self.kill();
    }
}

/// `tools/opcua_certs.py DIR --client-uri urn:hil:plant`: server, client and wrong-client
/// certificates, `trusted/` (the device's trusted clients) and each SHA-1 thumbprint by name.
pub fn make_certs(dir: &Path) -> Vec<(String, String)> {
    let o = Command::new(venv_python())
        .arg(workspace().join("tools/opcua_certs.py"))
        .arg(dir)
        .args(["--client-uri", CLIENT_URI])
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "opcua_certs.py: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout)
        .lines()
        .filter_map(|l| {
            let (a, b) = l.split_once(' ')?;
            Some((a.to_string(), b.trim().to_string()))
        })
        .collect()
}
