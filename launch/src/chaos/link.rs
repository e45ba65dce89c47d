//! The Modbus link under chaos: a TCP relay on loopback between the bridge and the device,
//! which can drop every connection under the bridge or stall them.
//!
//! `hil soak --chaos` on a `kind = "modbus"` scenario points the plant at this relay
//! instead of the device (`[plant.modbus] host`/`port` of `soak-scenario.toml`); the relay
//! connects to the device for each connection the bridge opens and copies bytes both ways.
//! [`LinkRelay::drop_all`] closes every relayed connection at once with a reset (SO_LINGER
//! 0): what a pulled cable or a rebooted switch does to a TCP session.
//! [`LinkRelay::stall`] holds every byte for a while, then delivers it late: a congested or
//! stalled link; the bridge's exchanges time out meanwhile.

use std::io::{ErrorKind, Read, Write};
use std::net::{Shutdown, SocketAddr, TcpListener, TcpStream, ToSocketAddrs};
use std::os::fd::AsRawFd;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// How often the relay's threads look at their stop flag and the stall.
const TICK: Duration = Duration::from_millis(2);

/// How long the relay waits for the device to accept a connection.
const CONNECT_TIMEOUT: Duration = Duration::from_millis(500);

/// The relay could not start.
#[derive(Debug, thiserror::Error)]
pub enum RelayError {
    /// The device address does not resolve.
    #[error("[plant.modbus] host:port = {addr}: cannot resolve: {source}")]
    Resolve {
        /// `host:port`.
        addr: String,
        /// The resolver's error.
        source: std::io::Error,
    },
    /// No loopback port could be had for the relay.
    #[error("cannot listen on 127.0.0.1 for the chaos link relay: {0}")]
    Listen(std::io::Error),
}

#[derive(Debug, Default)]
struct Shared {
    stop: AtomicBool,
    /// Hold every byte until then.
    stalled_until: Mutex<Option<Instant>>,
    /// Both sockets of every open relayed connection, by its number.
    conns: Mutex<Vec<(u64, TcpStream, TcpStream)>>,
    accepted: AtomicU64,
    refused: AtomicU64,
    dropped: AtomicU64,
}

/// A running relay; stopped (every connection closed) when dropped.
#[derive(Debug)]
pub struct LinkRelay {
    addr: SocketAddr,
    device: SocketAddr,
    shared: Arc<Shared>,
    accept: Option<JoinHandle<()>>,
}

/// What the relay saw (soak.json `chaos.link`).
#[derive(Debug, Clone, Copy, serde::Serialize)]
pub struct RelayCounts {
    /// Connections from the bridge relayed to the device.
    pub accepted: u64,
    /// Connections from the bridge closed at once: the device did not accept (down).
    pub refused: u64,
    /// Connections closed by [`LinkRelay::drop_all`].
    pub dropped: u64,
}

impl LinkRelay {
    /// Listen on 127.0.0.1 (a free port) and relay to the device at `host:port`.
    pub fn start(host: &str, port: u16) -> Result<Self, RelayError> {
        let text = format!("{host}:{port}");
        let device = text
            .to_socket_addrs()
            .and_then(|mut a| {
                a.next()
                    .ok_or_else(|| std::io::Error::new(ErrorKind::NotFound, "no address"))
            })
            .map_err(|source| RelayError::Resolve {
                addr: text.clone(),
                source,
            })?;
        let listener = TcpListener::bind(("127.0.0.1", 0)).map_err(RelayError::Listen)?;
        listener.set_nonblocking(true).map_err(RelayError::Listen)?;
        let addr = listener.local_addr().map_err(RelayError::Listen)?;
        let shared = Arc::new(Shared::default());
        let accept = {
            let shared = shared.clone();
            std::thread::spawn(move || accept_loop(&listener, device, &shared))
        };
        Ok(Self {
            addr,
            device,
            shared,
            accept: Some(accept),
        })
    }

    /// Where the bridge connects.
    pub fn addr(&self) -> SocketAddr {
        self.addr
    }

    /// The device's address.
    pub fn device(&self) -> SocketAddr {
        self.device
    }

    /// Relayed connections open now.
    pub fn open(&self) -> usize {
        lock(&self.shared.conns).len()
    }

    /// Reset every relayed connection now; returns how many there were.
    pub fn drop_all(&self) -> usize {
        let conns: Vec<_> = lock(&self.shared.conns).drain(..).collect();
        for (_, a, b) in &conns {
            reset(a);
            reset(b);
        }
        self.shared
            .dropped
            .fetch_add(conns.len() as u64, Ordering::Relaxed);
        conns.len()
    }

    /// Hold every byte, both ways, for `d` from now (they are delivered after it).
    pub fn stall(&self, d: Duration) {
        *lock(&self.shared.stalled_until) = Some(Instant::now() + d);
    }

    /// What the relay saw so far.
    pub fn counts(&self) -> RelayCounts {
        RelayCounts {
            accepted: self.shared.accepted.load(Ordering::Relaxed),
            refused: self.shared.refused.load(Ordering::Relaxed),
            dropped: self.shared.dropped.load(Ordering::Relaxed),
        }
    }
}

impl Drop for LinkRelay {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.accept.take() {
            let _ = t.join();
        }
        for (_, a, b) in lock(&self.shared.conns).drain(..) {
            let _ = a.shutdown(Shutdown::Both);
            let _ = b.shutdown(Shutdown::Both);
        }
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// Close `s` with a reset: SO_LINGER {on, 0 s}, then shut it down.
fn reset(s: &TcpStream) {
    let linger = libc::linger {
        l_onoff: 1,
        l_linger: 0,
    };
    // SAFETY: setsockopt on a socket this process owns, with a properly sized linger struct.
    unsafe {
        libc::setsockopt(
            s.as_raw_fd(),
            libc::SOL_SOCKET,
            libc::SO_LINGER,
            (&linger as *const libc::linger).cast(),
            std::mem::size_of::<libc::linger>() as libc::socklen_t,
        );
    }
    let _ = s.shutdown(Shutdown::Both);
}

fn accept_loop(listener: &TcpListener, device: SocketAddr, shared: &Arc<Shared>) {
    let mut pumps: Vec<JoinHandle<()>> = Vec::new();
    while !shared.stop.load(Ordering::Relaxed) {
        match listener.accept() {
            Ok((bridge, _)) => {
                let _ = bridge.set_nonblocking(false);
                match TcpStream::connect_timeout(&device, CONNECT_TIMEOUT) {
                    Ok(dev) => {
                        let id = shared.accepted.fetch_add(1, Ordering::Relaxed);
                        let _ = bridge.set_nodelay(true);
                        let _ = dev.set_nodelay(true);
                        if let (Ok(b2), Ok(d2)) = (bridge.try_clone(), dev.try_clone()) {
                            lock(&shared.conns).push((id, b2, d2));
                        }
                        for (from, to) in [(&bridge, &dev), (&dev, &bridge)] {
                            if let (Ok(from), Ok(to)) = (from.try_clone(), to.try_clone()) {
                                let shared = shared.clone();
                                pumps.push(std::thread::spawn(move || {
                                    pump(from, to, &shared);
                                    lock(&shared.conns).retain(|c| c.0 != id);
                                }));
                            }
                        }
                    }
                    Err(_) => {
                        // The device is down: the bridge sees its connection closed.
                        shared.refused.fetch_add(1, Ordering::Relaxed);
                        reset(&bridge);
                    }
                }
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => std::thread::sleep(TICK),
            Err(_) => std::thread::sleep(TICK),
        }
        pumps.retain(|p| !p.is_finished());
    }
    for p in pumps {
        let _ = p.join();
    }
}

/// Copy `from` to `to` until either closes (or the relay stops), holding bytes while the
/// link is stalled; then close both.
fn pump(mut from: TcpStream, mut to: TcpStream, shared: &Shared) {
    let _ = from.set_read_timeout(Some(TICK * 5));
    let mut buf = [0u8; 4096];
    while !shared.stop.load(Ordering::Relaxed) {
        let n = match from.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => continue,
            Err(e) if e.kind() == ErrorKind::Interrupted => continue,
            Err(_) => break,
        };
        loop {
            let until = *lock(&shared.stalled_until);
            match until {
                Some(t) if Instant::now() < t && !shared.stop.load(Ordering::Relaxed) => {
                    std::thread::sleep(TICK)
                }
                _ => break,
            }
        }
        if to.write_all(&buf[..n]).is_err() {
            break;
        }
    }
    let _ = from.shutdown(Shutdown::Both);
    let _ = to.shutdown(Shutdown::Both);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An echo server on loopback, for the relay to reach.
    fn echo() -> (u16, JoinHandle<()>) {
        let l = TcpListener::bind(("127.0.0.1", 0)).unwrap();
        let port = l.local_addr().unwrap().port();
        let t = std::thread::spawn(move || {
            for s in l.incoming().take(3) {
                let Ok(mut s) = s else { continue };
                std::thread::spawn(move || {
                    let mut b = [0u8; 64];
                    while let Ok(n) = s.read(&mut b) {
                        if n == 0 || s.write_all(&b[..n]).is_err() {
                            break;
                        }
                    }
                });
            }
        });
        (port, t)
    }

    fn round_trip(s: &mut TcpStream, msg: &[u8]) -> std::io::Result<Vec<u8>> {
        s.write_all(msg)?;
        let mut back = vec![0u8; msg.len()];
        s.read_exact(&mut back)?;
        Ok(back)
    }

    #[test]
    fn the_relay_copies_stalls_and_drops() {
        let (port, _echo) = echo();
        let relay = LinkRelay::start("127.0.0.1", port).unwrap();
        let mut c = TcpStream::connect(relay.addr()).unwrap();
        c.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        assert_eq!(round_trip(&mut c, b"ping").unwrap(), b"ping");

        // A stall delays the answer by about its length, and loses nothing.
        relay.stall(Duration::from_millis(150));
        let t0 = Instant::now();
        assert_eq!(round_trip(&mut c, b"late").unwrap(), b"late");
        assert!(
            t0.elapsed() >= Duration::from_millis(140),
            "{:?}",
            t0.elapsed()
        );

        // A drop closes the connection under the client; a new one works.
        assert_eq!(relay.open(), 1);
        assert_eq!(relay.drop_all(), 1);
        assert!(round_trip(&mut c, b"gone").is_err());
        let mut c = TcpStream::connect(relay.addr()).unwrap();
        c.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        assert_eq!(round_trip(&mut c, b"again").unwrap(), b"again");
        let n = relay.counts();
        assert_eq!((n.accepted, n.dropped, n.refused), (2, 1, 0));
    }

    #[test]
    fn a_device_that_is_down_closes_the_bridges_connection() {
        // A port nobody listens on.
        let port = TcpListener::bind(("127.0.0.1", 0))
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let relay = LinkRelay::start("127.0.0.1", port).unwrap();
        let mut c = TcpStream::connect(relay.addr()).unwrap();
        c.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        assert!(round_trip(&mut c, b"x").is_err());
        assert_eq!(relay.counts().refused, 1);
    }
}
