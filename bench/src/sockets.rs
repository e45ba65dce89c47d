//! The socket transports a user would otherwise pick: UDP on 127.0.0.1 and a Unix datagram
//! socket in a temp directory, each blocking (`recv` with a read timeout) or spinning
//! (non-blocking `recv` in a loop). The samples travel as their own bytes (`wire.rs`).

use std::io::ErrorKind;
use std::net::UdpSocket;
use std::os::unix::net::UnixDatagram;
use std::path::Path;
use std::time::Duration;

use anyhow::Context;
use hil_common::clock::now_ns;
use hil_common::samples::{ActuatorCommand, SensorSample};

use crate::link::{PingLink, PongLink};
use crate::wire::{MAX_WIRE, Plain, as_bytes, from_bytes};

/// A connected datagram socket.
#[derive(Debug)]
pub enum Datagram {
    /// UDP on loopback.
    Udp(UdpSocket),
    /// Unix datagram socket (a path in the bench's temp dir).
    Unix(UnixDatagram),
}

impl Datagram {
    fn send(&self, b: &[u8]) -> std::io::Result<usize> {
        match self {
            Datagram::Udp(s) => s.send(b),
            Datagram::Unix(s) => s.send(b),
        }
    }
    fn recv(&self, b: &mut [u8]) -> std::io::Result<usize> {
        match self {
            Datagram::Udp(s) => s.recv(b),
            Datagram::Unix(s) => s.recv(b),
        }
    }
    fn set_nonblocking(&self, on: bool) -> std::io::Result<()> {
        match self {
            Datagram::Udp(s) => s.set_nonblocking(on),
            Datagram::Unix(s) => s.set_nonblocking(on),
        }
    }
    fn set_read_timeout(&self, d: Duration) -> std::io::Result<()> {
        match self {
            Datagram::Udp(s) => s.set_read_timeout(Some(d)),
            Datagram::Unix(s) => s.set_read_timeout(Some(d)),
        }
    }
}

/// One side of a socket round trip.
#[derive(Debug)]
pub struct SocketSide {
    sock: Datagram,
    spin: bool,
    /// Read timeout currently set on a blocking socket, ns (set only when it changes).
    timeout_ns: u64,
    buf: [u8; MAX_WIRE],
}

impl SocketSide {
    /// A side on `sock`, spinning (`spin`) or blocking.
    pub fn new(sock: Datagram, spin: bool) -> anyhow::Result<Self> {
        sock.set_nonblocking(spin)?;
        Ok(Self {
            sock,
            spin,
            timeout_ns: 0,
            buf: [0; MAX_WIRE],
        })
    }

    fn send_value<T: Plain>(&self, v: &T) -> anyhow::Result<()> {
        let b = as_bytes(v);
        let n = self.sock.send(b).context("socket send")?;
        anyhow::ensure!(n == b.len(), "short datagram: {n} of {} bytes", b.len());
        Ok(())
    }

    fn recv_until<T: Plain>(&mut self, deadline_ns: u64) -> anyhow::Result<Option<T>> {
        loop {
            let now = now_ns();
            if now >= deadline_ns {
                return Ok(None);
            }
            if !self.spin {
                // A read timeout of its own granularity; only re-set when it changes by >1 ms.
                let left = (deadline_ns - now).max(1_000);
                if left.abs_diff(self.timeout_ns) > 1_000_000 {
                    self.sock.set_read_timeout(Duration::from_nanos(left))?;
                    self.timeout_ns = left;
                }
            }
            match self.sock.recv(&mut self.buf) {
                Ok(n) => {
                    let v = from_bytes::<T>(&self.buf[..n])
                        .with_context(|| format!("datagram of {n} bytes is no sample"))?;
                    return Ok(Some(v));
                }
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::TimedOut) => {
                    if self.spin {
                        std::hint::spin_loop();
                    }
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) => return Err(e).context("socket recv"),
            }
        }
    }
}

impl PingLink for SocketSide {
    fn send(&mut self, s: &SensorSample) -> anyhow::Result<()> {
        self.send_value(s)
    }
    fn recv(&mut self, deadline_ns: u64) -> anyhow::Result<Option<ActuatorCommand>> {
        self.recv_until(deadline_ns)
    }
}

impl PongLink for SocketSide {
    fn recv(&mut self, slice_ns: u64) -> anyhow::Result<Option<SensorSample>> {
        self.recv_until(now_ns() + slice_ns)
    }
    fn send(&mut self, c: &ActuatorCommand) -> anyhow::Result<()> {
        self.send_value(c)
    }
}

/// The pong's UDP socket, bound to an ephemeral port of 127.0.0.1 (its address is what the
/// pong announces).
pub fn udp_bind() -> anyhow::Result<UdpSocket> {
    UdpSocket::bind("127.0.0.1:0").context("bind UDP 127.0.0.1:0")
}

/// The ping's UDP socket, connected to the pong's `addr`.
pub fn udp_connect(addr: &str) -> anyhow::Result<UdpSocket> {
    let s = udp_bind()?;
    s.connect(addr)
        .with_context(|| format!("connect UDP {addr}"))?;
    Ok(s)
}

/// Wait for the ping's first datagram on the pong's socket and connect back to its sender.
/// Returns the first sample, which the caller answers.
pub fn udp_accept(s: &UdpSocket, timeout: Duration) -> anyhow::Result<SensorSample> {
    s.set_read_timeout(Some(timeout))?;
    let mut buf = [0u8; MAX_WIRE];
    let (n, peer) = s.recv_from(&mut buf).context("first UDP datagram")?;
    s.connect(peer)?;
    from_bytes(&buf[..n]).context("first datagram is no sensor sample")
}

/// The pong's Unix datagram socket at `path`.
pub fn uds_bind(path: &Path) -> anyhow::Result<UnixDatagram> {
    let _ = std::fs::remove_file(path);
    UnixDatagram::bind(path).with_context(|| format!("bind {}", path.display()))
}

/// The ping's Unix datagram socket at `own`, connected to the pong's `peer`.
pub fn uds_connect(own: &Path, peer: &Path) -> anyhow::Result<UnixDatagram> {
    let s = uds_bind(own)?;
    s.connect(peer)
        .with_context(|| format!("connect {}", peer.display()))?;
    Ok(s)
}

/// As [`udp_accept`] for the Unix datagram socket.
pub fn uds_accept(s: &UnixDatagram, timeout: Duration) -> anyhow::Result<SensorSample> {
    s.set_read_timeout(Some(timeout))?;
    let mut buf = [0u8; MAX_WIRE];
    let (n, peer) = s.recv_from(&mut buf).context("first Unix datagram")?;
    let path = peer
        .as_pathname()
        .context("the ping's socket has no path")?
        .to_path_buf();
    s.connect(&path)?;
    from_bytes(&buf[..n]).context("first datagram is no sensor sample")
}
