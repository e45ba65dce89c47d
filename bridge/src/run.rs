//! One bridge, wired: the Zenoh session, the threads of each direction, the clock
//! exchange, readiness, and the report at the end ([`run`]).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::sync_channel;
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use hil_common::launchfile::Role;
use hil_common::transport::{ShutdownFlag, Transport, TransportError};
use thiserror::Error;

use crate::ledger::{BridgeReport, Ledger, kind_key};
use crate::link::LinkError;
use crate::options::BridgeOptions;
use crate::plan::Placement;
use crate::{clock_exchange, export, import, link, presence};

/// After the local side stopped: time Zenoh gets to send what was queued last.
pub const LINGER: Duration = Duration::from_millis(300);

/// Why a bridge stopped before its run ended.
#[derive(Debug, Error)]
pub enum BridgeError {
    /// The Zenoh session could not be opened.
    #[error(transparent)]
    Link(#[from] LinkError),
    /// A Zenoh declaration failed.
    #[error("zenoh: cannot declare {what}: {why}")]
    Zenoh {
        /// What was declared.
        what: String,
        /// What Zenoh said.
        why: String,
    },
    /// The local shared-memory side failed (e.g. another publisher holds a service).
    #[error("local services of stack `{stack}`: {source}")]
    Local {
        /// The stack (with its host).
        stack: String,
        /// The transport error.
        source: TransportError,
    },
    /// A peer bridge never appeared.
    #[error(
        "peer bridge(s) {missing} did not appear within {timeout_s:.1} s (this bridge listens on {listen:?} and connects to {connect:?}); is `hil bridge` running there, and can this host reach it?"
    )]
    NoPeer {
        /// The hosts not seen (or "any").
        missing: String,
        /// The timeout, s.
        timeout_s: f64,
        /// Listen endpoints.
        listen: Vec<String>,
        /// Connect endpoints.
        connect: Vec<String>,
    },
    /// A thread of the bridge ended with an error.
    #[error("{0}")]
    Thread(String),
    /// `bridge.json` could not be written.
    #[error("cannot write {path}: {why}")]
    Report {
        /// The file.
        path: PathBuf,
        /// The OS error.
        why: String,
    },
}

fn zerr(what: &str) -> impl FnOnce(zenoh::Error) -> BridgeError + '_ {
    move |e| BridgeError::Zenoh {
        what: what.into(),
        why: e.to_string(),
    }
}

/// The peers the bridge waits for before it is ready: those it expects, or any one; each
/// seen up, with a clock estimate. `None` when all are there, else who is missing.
fn missing_peers(o: &BridgeOptions, ledger: &Mutex<Ledger>) -> Option<String> {
    let l = ledger.lock().expect("ledger");
    let ok = |h: &str| {
        l.peers
            .get(h)
            .is_some_and(|p| p.up && p.clock.estimate().is_some())
    };
    if o.expect.is_empty() {
        (!l.peers.keys().any(|h| ok(h))).then(|| "(any)".to_string())
    } else {
        let missing: Vec<&str> = o
            .expect
            .iter()
            .map(String::as_str)
            .filter(|h| !ok(h))
            .collect();
        (!missing.is_empty()).then(|| missing.join(", "))
    }
}

/// Run the bridge until SIGINT/SIGTERM; returns its report (also written to
/// `<out>/bridge.json`).
pub fn run(o: &BridgeOptions, shutdown: &ShutdownFlag) -> Result<BridgeReport, BridgeError> {
    let placement = Placement::new(&o.here);
    let plan = placement.plan();
    let stack = o.names.stack().to_string();
    let local_err = |source| BridgeError::Local {
        stack: o.names.arg(),
        source,
    };
    let session = link::open(o)?;
    let ledger = Arc::new(Mutex::new(Ledger::default()));
    let stop = Arc::new(AtomicBool::new(false));
    let _clock =
        clock_exchange::answer(&session, &stack, &o.host).map_err(zerr("the clock queryable"))?;
    let presence = presence::declare(
        &session,
        &stack,
        &o.host,
        &placement.remote(),
        ledger.clone(),
    )
    .map_err(zerr("the liveliness tokens"))?;

    // Zenoh → local.
    let (in_tx, in_rx) = sync_channel(o.queue);
    let subs = import::subscribe(&session, &stack, &plan, in_tx.clone(), ledger.clone())
        .map_err(zerr("the subscribers"))?;
    let (opened_tx, opened_rx) = sync_channel(1);
    let importer = {
        let (names, plan, ledger) = (o.names.clone(), plan.clone(), ledger.clone());
        std::thread::Builder::new()
            .name("bridge-in".into())
            .spawn(move || import::publish_local(&names, &plan, in_rx, ledger, opened_tx))
            .map_err(|e| BridgeError::Thread(format!("cannot start a thread: {e}")))?
    };
    match opened_rx.recv() {
        Ok(Ok(())) => {}
        Ok(Err(e)) => return Err(local_err(e)),
        Err(_) => {
            return Err(BridgeError::Thread(
                "the receiving thread ended at start".into(),
            ));
        }
    }

    // Local → Zenoh.
    let (out_tx, out_rx) = sync_channel(o.queue);
    let taker: JoinHandle<Result<(), TransportError>> = {
        let (names, host, plan, ledger, stop) = (
            o.names.clone(),
            o.host.clone(),
            plan.clone(),
            ledger.clone(),
            stop.clone(),
        );
        std::thread::Builder::new()
            .name("bridge-out".into())
            .spawn(move || export::take_local(&names, &host, &plan, out_tx, ledger, stop))
            .map_err(|e| BridgeError::Thread(format!("cannot start a thread: {e}")))?
    };
    let putter = {
        let (session, ledger) = (session.clone(), ledger.clone());
        std::thread::Builder::new()
            .name("bridge-put".into())
            .spawn(move || export::put_remote(&session, out_rx, ledger))
            .map_err(|e| BridgeError::Thread(format!("cannot start a thread: {e}")))?
    };
    let asker = {
        let (session, stack, ledger, stop) =
            (session.clone(), stack.clone(), ledger.clone(), stop.clone());
        std::thread::Builder::new()
            .name("bridge-clock".into())
            .spawn(move || clock_exchange::keep_asking(&session, &stack, ledger, stop))
            .map_err(|e| BridgeError::Thread(format!("cannot start a thread: {e}")))?
    };

    // Wait for the peers, then say so with a readiness mark of our own.
    let t0 = Instant::now();
    while let Some(missing) = missing_peers(o, &ledger) {
        if shutdown.is_raised() {
            break;
        }
        if t0.elapsed().as_secs_f64() > o.peer_timeout_s {
            stop.store(true, Ordering::Relaxed);
            return Err(BridgeError::NoPeer {
                missing,
                timeout_s: o.peer_timeout_s,
                listen: o.listen.clone(),
                connect: o.connect.clone(),
            });
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let node = Transport::open(&o.names, "bridge").map_err(local_err)?;
    let _ready = node.announce_ready().map_err(local_err)?;
    say_plan(o, &plan, &ledger);

    // Readiness both ways, on this thread, until the stop.
    let mirror = std::thread::scope(|scope| {
        let watcher = scope.spawn(|| {
            while !shutdown.is_raised() && !taker.is_finished() && !importer.is_finished() {
                std::thread::sleep(Duration::from_millis(20));
            }
            stop.store(true, Ordering::Relaxed);
        });
        let r = presence::mirror(&session, &o.names, &o.here, &presence, stop.clone());
        stop.store(true, Ordering::Relaxed);
        let _ = watcher.join();
        r
    });

    // Stop: the local side drains once more, Zenoh gets its linger, then the receivers end.
    let taken = taker
        .join()
        .map_err(|_| BridgeError::Thread("the sending thread panicked".into()))?;
    let _ = putter.join();
    std::thread::sleep(LINGER);
    drop(subs);
    drop(in_tx);
    let _ = importer.join();
    let _ = asker.join();
    mirror.map_err(local_err)?;
    taken.map_err(local_err)?;
    let report = ledger.lock().expect("ledger").report(
        &o.host,
        o.here.iter().map(|r| r.as_str().to_string()).collect(),
    );
    if let Some(dir) = &o.out {
        let path = dir.join("bridge.json");
        let json = serde_json::to_string_pretty(&report).expect("the report serializes");
        std::fs::write(&path, json + "\n").map_err(|e| BridgeError::Report {
            path,
            why: e.to_string(),
        })?;
    }
    drop(session);
    Ok(report)
}

fn say_plan(o: &BridgeOptions, plan: &crate::plan::Plan, ledger: &Mutex<Ledger>) {
    let names = |ks: &[crate::bridge_to_bridge::Kind]| {
        if ks.is_empty() {
            "nothing".to_string()
        } else {
            ks.iter()
                .map(|k| kind_key(*k))
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    let l = ledger.lock().expect("ledger");
    let peers: Vec<String> = l
        .peers
        .iter()
        .map(|(h, p)| match p.clock.estimate() {
            Some(c) => format!(
                "{h} (clock offset {:+.3} ms ± {:.3} ms)",
                c.offset_ns as f64 * 1e-6,
                c.uncertainty_ns as f64 * 1e-6
            ),
            None => h.clone(),
        })
        .collect();
    let here: Vec<&str> = o.here.iter().map(|r: &Role| r.as_str()).collect();
    println!(
        "hil-bridge: {} on {} ({}): sends {}; receives {}; peers {}",
        o.names.stack(),
        o.host,
        if here.is_empty() {
            "no process".to_string()
        } else {
            here.join(", ")
        },
        names(&plan.send),
        names(&plan.receive),
        peers.join(", ")
    );
}
