//! A 1 Hz scraper of the monitor's metrics endpoint, as a Prometheus with
//! `scrape_interval: 1s` would run it: one HTTP GET of `/metrics` per second on absolute
//! ticks, counted.

use std::io::{Read, Write};
use std::net::{SocketAddr, TcpStream};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use serde::Serialize;

/// What the scraper did.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct ScrapeCounts {
    /// Scrapes answered `200` with the stack's series (`hil_samples_total`).
    pub ok: u64,
    /// Scrapes refused, failed or answered otherwise.
    pub failed: u64,
    /// Bytes received by the good scrapes.
    pub bytes: u64,
}

/// One GET of `http://addr/metrics`: the body's length when the answer is a `200` holding
/// `hil_samples_total`.
pub fn scrape_once(addr: SocketAddr, timeout: Duration) -> std::io::Result<Option<usize>> {
    let mut s = TcpStream::connect_timeout(&addr, timeout)?;
    s.set_read_timeout(Some(timeout))?;
    s.set_write_timeout(Some(timeout))?;
    s.write_all(format!("GET /metrics HTTP/1.0\r\nHost: {addr}\r\n\r\n").as_bytes())?;
    let mut text = Vec::new();
    s.read_to_end(&mut text)?;
    let text = String::from_utf8_lossy(&text);
    let ok = text.starts_with("HTTP/1.") && text.split(' ').nth(1) == Some("200");
    Ok((ok && text.contains("hil_samples_total")).then_some(text.len()))
}

/// A scraper thread; [`Scraper::stop`] returns its counts.
pub struct Scraper {
    stop: Arc<AtomicBool>,
    thread: JoinHandle<ScrapeCounts>,
}

impl Scraper {
    /// Scrape `addr` every `every` from now on.
    pub fn start(addr: SocketAddr, every: Duration) -> Self {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::spawn(move || {
            let mut c = ScrapeCounts::default();
            let t0 = Instant::now();
            let mut k = 0u32;
            while !flag.load(Ordering::Relaxed) {
                match scrape_once(addr, Duration::from_millis(900)) {
                    Ok(Some(n)) => {
                        c.ok += 1;
                        c.bytes += n as u64;
                    }
                    _ => c.failed += 1,
                }
                k += 1;
                // Absolute ticks: a slow scrape does not shift the later ones.
                while !flag.load(Ordering::Relaxed) && t0.elapsed() < every * k {
                    std::thread::sleep(Duration::from_millis(20));
                }
            }
            c
        });
        Self { stop, thread }
    }

    /// Stop scraping; the counts so far.
    pub fn stop(self) -> ScrapeCounts {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.join().unwrap_or_default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::net::TcpListener;

    #[test]
    fn a_good_answer_counts_and_a_closed_port_fails() {
        let l = TcpListener::bind("127.0.0.1:0").unwrap();
        let addr = l.local_addr().unwrap();
        let server = std::thread::spawn(move || {
            for (i, s) in l.incoming().take(2).enumerate() {
                let mut s = s.unwrap();
                let mut buf = [0u8; 512];
                let _ = s.read(&mut buf);
                let body = if i == 0 {
                    "HTTP/1.0 200 OK\r\n\r\nhil_samples_total{service=\"sensor\"} 3\n"
                } else {
                    "HTTP/1.0 404 Not Found\r\n\r\nhil_samples_total\n"
                };
                s.write_all(body.as_bytes()).unwrap();
            }
        });
        let t = Duration::from_secs(5);
        assert!(scrape_once(addr, t).unwrap().is_some_and(|n| n > 20));
        assert_eq!(scrape_once(addr, t).unwrap(), None);
        server.join().unwrap();
        // The listener is gone: the port refuses.
        assert!(scrape_once(addr, t).is_err());
    }
}
