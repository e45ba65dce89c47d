//! What the bridge's tests share: a fake peer on Zenoh, a free port, a bridge process.

#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use hil_bridge::keys::Keys;
use hil_common::clock::now_ns;
use hil_common::services::StackNames;
use zenoh::Wait;

/// A TCP port nobody listens on now.
pub fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// A unique stack name per test, and its domains removed at the end.
pub struct Case {
    /// The stack.
    pub stack: String,
    /// Scratch directory.
    pub dir: PathBuf,
    hosts: Vec<String>,
}

impl Case {
    pub fn new(test: &str, hosts: &[&str]) -> Self {
        let stack = format!("br{}_{test}", std::process::id());
        let dir = std::env::temp_dir().join(format!("hil-test-{stack}"));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self {
            stack,
            dir,
            hosts: hosts.iter().map(|h| h.to_string()).collect(),
        }
    }

    pub fn names(&self, host: &str) -> StackNames {
        StackNames::on_host(&self.stack, host).unwrap()
    }
}

impl Drop for Case {
    fn drop(&mut self) {
        for h in &self.hosts {
            hil_common::transport::remove_domain(&self.names(h));
        }
        if !std::thread::panicking() {
            let _ = std::fs::remove_dir_all(&self.dir);
        }
    }
}

/// `hil-bridge` with `args`, stdout and stderr into `<dir>/<name>.log`.
pub fn bridge(dir: &Path, name: &str, args: &[String]) -> Child {
    let log = std::fs::File::create(dir.join(format!("{name}.log"))).unwrap();
    Command::new(env!("CARGO_BIN_EXE_hil-bridge"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(log.try_clone().unwrap())
        .stderr(log)
        .spawn()
        .unwrap()
}

pub fn log(dir: &Path, name: &str) -> String {
    std::fs::read_to_string(dir.join(format!("{name}.log"))).unwrap_or_default()
}

/// Wait until `names` has the readiness mark `ready/bridge` (the bridge saw its peers).
pub fn wait_ready(names: &StackNames, child: &mut Child, dir: &Path, name: &str) {
    let t0 = Instant::now();
    let mark = [hil_common::services::ServiceId::Ready("bridge".into())];
    while !hil_common::transport::missing_services(names, &mark)
        .unwrap()
        .is_empty()
    {
        if let Some(st) = child.try_wait().unwrap() {
            panic!(
                "bridge {name} ended ({st}) before it was ready:\n{}",
                log(dir, name)
            );
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "bridge {name} never ready:\n{}",
            log(dir, name)
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// SIGTERM, then wait (at most 10 s).
pub fn stop(child: &mut Child) -> std::process::ExitStatus {
    // SAFETY: kill(2) on a child we spawned; no memory involved.
    unsafe {
        libc::kill(child.id() as i32, libc::SIGTERM);
    }
    let t0 = Instant::now();
    loop {
        if let Some(st) = child.try_wait().unwrap() {
            return st;
        }
        if t0.elapsed() > Duration::from_secs(10) {
            let _ = child.kill();
            panic!("the bridge did not stop on SIGTERM");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// A fake peer bridge: a Zenoh session with the token of host `host` and a clock that
/// answers, so that a real bridge takes it for a peer.
pub struct FakePeer {
    pub session: zenoh::Session,
    _token: zenoh::liveliness::LivelinessToken,
    _clock: zenoh::query::Queryable<()>,
}

impl FakePeer {
    pub fn connect(stack: &str, host: &str, endpoint: &str) -> Self {
        let mut c = zenoh::Config::default();
        c.insert_json5("mode", "\"peer\"").unwrap();
        c.insert_json5("scouting/multicast/enabled", "false")
            .unwrap();
        c.insert_json5("connect/endpoints", &format!("[\"{endpoint}\"]"))
            .unwrap();
        c.insert_json5("connect/timeout_ms", "-1").unwrap();
        c.insert_json5("connect/exit_on_failure", "false").unwrap();
        c.insert_json5(
            "connect/retry",
            "{period_init_ms: 100, period_max_ms: 500, period_increase_factor: 2}",
        )
        .unwrap();
        let session = zenoh::open(c).wait().unwrap();
        let keys = Keys::new(stack);
        let token = session
            .liveliness()
            .declare_token(keys.bridge(host))
            .wait()
            .unwrap();
        let clock = session
            .declare_queryable(keys.clock(host))
            .callback(|q| {
                let t = now_ns();
                let mut b = t.to_le_bytes().to_vec();
                b.extend_from_slice(&now_ns().to_le_bytes());
                let _ = q.reply(q.key_expr().clone(), b).wait();
            })
            .wait()
            .unwrap();
        Self {
            session,
            _token: token,
            _clock: clock,
        }
    }
}
