//! The clock exchange over Zenoh ([`crate::clock`] has the arithmetic): each bridge
//! answers `hil/<stack>/clock/<host>` with the two time stamps of the exchange, and asks
//! every peer that is up [`RATE_HZ`] times a second.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use hil_common::clock::now_ns;
use zenoh::query::Queryable;
use zenoh::{Session, Wait};

use crate::clock::Exchange;
use crate::keys::Keys;
use crate::ledger::Ledger;

/// Exchanges per second with each peer.
pub const RATE_HZ: u64 = 4;

/// How long an answer may take before the question counts as unanswered.
pub const ANSWER_TIMEOUT: Duration = Duration::from_millis(500);

fn encode(t2: u64, t3: u64) -> Vec<u8> {
    let mut b = Vec::with_capacity(16);
    b.extend_from_slice(&t2.to_le_bytes());
    b.extend_from_slice(&t3.to_le_bytes());
    b
}

/// `(t2, t3)` of an answer: exactly 16 bytes, or nothing.
pub fn decode(b: &[u8]) -> Option<(u64, u64)> {
    if b.len() != 16 {
        return None;
    }
    let t2 = u64::from_le_bytes(b[..8].try_into().ok()?);
    let t3 = u64::from_le_bytes(b[8..].try_into().ok()?);
    Some((t2, t3))
}

/// Answer clock questions on this host's key.
pub fn answer(session: &Session, stack: &str, host: &str) -> zenoh::Result<Queryable<()>> {
    session
        .declare_queryable(Keys::new(stack).clock(host))
        .callback(|q| {
            let t2 = now_ns();
            let key = q.key_expr().clone();
            let t3 = now_ns();
            let _ = q.reply(key, encode(t2, t3)).wait();
        })
        .wait()
}

/// Ask one peer once; the exchange, if it was answered in time.
pub fn ask(session: &Session, stack: &str, peer: &str) -> Option<Exchange> {
    let t1 = now_ns();
    let replies = session
        .get(Keys::new(stack).clock(peer))
        .timeout(ANSWER_TIMEOUT)
        .wait()
        .ok()?;
    let reply = replies.recv().ok()?;
    let t4 = now_ns();
    let sample = reply.result().ok()?;
    let (t2, t3) = decode(&sample.payload().to_bytes())?;
    Some(Exchange { t1, t2, t3, t4 })
}

/// Ask every peer that is up, [`RATE_HZ`] times a second, until `stop` is set.
pub fn keep_asking(
    session: &Session,
    stack: &str,
    ledger: Arc<Mutex<Ledger>>,
    stop: Arc<AtomicBool>,
) {
    let period = Duration::from_nanos(1_000_000_000 / RATE_HZ);
    while !stop.load(Ordering::Relaxed) {
        let peers: Vec<String> = {
            let l = ledger.lock().expect("ledger");
            l.peers
                .iter()
                .filter(|(_, p)| p.up)
                .map(|(h, _)| h.clone())
                .collect()
        };
        for p in peers {
            let x = ask(session, stack, &p);
            let mut l = ledger.lock().expect("ledger");
            match x {
                Some(x) => l.clock_exchange(&p, x, x.t4),
                None => l.peer(&p).clock_timeouts += 1,
            }
        }
        std::thread::sleep(period);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_answer_is_exactly_two_stamps() {
        assert_eq!(decode(&encode(5, 7)), Some((5, 7)));
        assert_eq!(decode(&[0; 15]), None);
        assert_eq!(decode(&[0; 17]), None);
    }
}
