//! The HTTP endpoint of the metrics: `GET /metrics` (or `/`) answers the OpenMetrics text of
//! [`Metrics`], with the memory of each live node of the stack read from `/proc` at that
//! moment. One thread, plain HTTP/1.1 ([`tiny_http`]); it stops and closes its socket when
//! the [`MetricsServer`] is dropped, i.e. when the monitor stops recording.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::Duration;

use hil_common::services::StackNames;
use hil_common::transport::alive_nodes;

use super::Metrics;

/// Content type of the answer.
pub const CONTENT_TYPE: &str = "application/openmetrics-text; version=1.0.0; charset=utf-8";

/// A running metrics endpoint.
pub struct MetricsServer {
    server: Arc<tiny_http::Server>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    addr: SocketAddr,
}

impl std::fmt::Debug for MetricsServer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MetricsServer")
            .field("addr", &self.addr)
            .finish()
    }
}

/// `VmRSS` of process `pid`, bytes.
fn rss_bytes(pid: i32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let kib: u64 = status
        .lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))?
        .split_whitespace()
        .next()?
        .parse()
        .ok()?;
    Some(kib * 1024)
}

impl MetricsServer {
    /// Listen on `addr` (port 0: any free port) and serve `metrics` of stack `names`.
    pub fn start(
        addr: SocketAddr,
        metrics: Arc<Mutex<Metrics>>,
        names: StackNames,
    ) -> Result<Self, String> {
        let server = Arc::new(
            tiny_http::Server::http(addr).map_err(|e| format!("cannot listen on {addr}: {e}"))?,
        );
        let addr = server
            .server_addr()
            .to_ip()
            .ok_or_else(|| format!("{addr} is not an IP address"))?;
        let stop = Arc::new(AtomicBool::new(false));
        let (srv, flag) = (server.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("metrics".into())
            .spawn(move || serve(&srv, &flag, &metrics, &names))
            .map_err(|e| format!("cannot start the metrics thread: {e}"))?;
        Ok(Self {
            server,
            stop,
            thread: Some(thread),
            addr,
        })
    }

    /// The address it listens on.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }
}

fn serve(
    server: &tiny_http::Server,
    stop: &AtomicBool,
    metrics: &Mutex<Metrics>,
    names: &StackNames,
) {
    while !stop.load(Ordering::Relaxed) {
        let req = match server.recv_timeout(Duration::from_millis(200)) {
            Ok(Some(r)) => r,
            Ok(None) => continue,
            Err(_) => break,
        };
        let path = req.url().split('?').next().unwrap_or("");
        let resp = if path == "/metrics" || path == "/" {
            let nodes = alive_nodes(names).unwrap_or_default();
            let m = metrics.lock().unwrap_or_else(|e| e.into_inner());
            for n in &nodes {
                if let Some(b) = rss_bytes(n.pid) {
                    m.set_rss(&n.name, b);
                }
            }
            let body = m.encode();
            drop(m);
            tiny_http::Response::from_string(body).with_header(
                tiny_http::Header::from_bytes("Content-Type", CONTENT_TYPE)
                    .expect("a valid header"),
            )
        } else {
            tiny_http::Response::from_string("not found: the metrics are at /metrics\n")
                .with_status_code(404)
        };
        let _ = req.respond(resp);
    }
}

impl Drop for MetricsServer {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        self.server.unblock();
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
