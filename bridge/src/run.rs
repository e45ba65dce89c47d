//! One bridge, wired: the Zenoh session, the threads of each direction, the clock
//! exchange, readiness, and the report at the end ([`run`]).

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use hil_common::launchfile::{BridgeWake, Role};
use hil_common::transport::{ShutdownFlag, Transport, TransportError};
use thiserror::Error;

use crate::ledger::{BridgeReport, Ledger, kind_key};
use crate::link::LinkError;
use crate::options::BridgeOptions;
use crate::plan::Placement;
use crate::{clock_exchange, export, import, link, presence};

/// After the local side stopped: time Zenoh gets to send what was queued last.
pub const LINGER: Duration = Duration::from_millis(300);

/// How often the imported sensor service looks for late subscribers (to hand them the
/// history without waiting for the next sample).
const REFRESH: Duration = Duration::from_millis(200);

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

    // Zenoh → local: published from Zenoh's callbacks.
    let importer = import::Importer::open(&o.names, &plan).map_err(local_err)?;
    let subs = import::subscribe(&session, &stack, &plan, &importer, ledger.clone())
        .map_err(zerr("the subscribers"))?;

    // Local → Zenoh: one thread sleeps on the local services and puts.
    let taker: JoinHandle<Result<(), TransportError>> = {
        let (names, host, plan, queue, wake, session, ledger, stop) = (
            o.names.clone(),
            o.host.clone(),
            plan.clone(),
            o.queue,
            o.wake,
            session.clone(),
            ledger.clone(),
            stop.clone(),
        );
        std::thread::Builder::new()
            .name("bridge-out".into())
            .spawn(move || {
                export::take_local(&names, &host, &plan, queue, wake, &session, ledger, stop)
            })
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
            let mut since_refresh = Duration::ZERO;
            while !shutdown.is_raised() && !taker.is_finished() {
                std::thread::sleep(Duration::from_millis(20));
                since_refresh += Duration::from_millis(20);
                if since_refresh >= REFRESH {
                    importer.refresh();
                    since_refresh = Duration::ZERO;
                }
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
    std::thread::sleep(LINGER);
    drop(subs);
    drop(importer);
    let _ = asker.join();
    mirror.map_err(local_err)?;
    taken.map_err(local_err)?;
    let report = {
        let l = ledger.lock().expect("ledger");
        let mut r = l.report(
            &o.host,
            o.here.iter().map(|r| r.as_str().to_string()).collect(),
        );
        let (user_s, system_s) = process_cpu_s();
        r.cpu = crate::ledger::CpuUse::new(user_s, system_s, l.samples_crossed());
        r
    };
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

/// User and system CPU time of this process so far, s (`getrusage(RUSAGE_SELF)`).
fn process_cpu_s() -> (f64, f64) {
    // SAFETY: getrusage writes one rusage into the zeroed struct we own.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: as above; RUSAGE_SELF is always valid.
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) } != 0 {
        return (0.0, 0.0);
    }
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    (s(ru.ru_utime), s(ru.ru_stime))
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
        "hil-bridge: {} on {} ({}): sends {} ({}); receives {}; peers {}",
        o.names.stack(),
        o.host,
        if here.is_empty() {
            "no process".to_string()
        } else {
            here.join(", ")
        },
        names(&plan.send),
        match o.wake {
            BridgeWake::Event => "woken by events",
            BridgeWake::Busy => "busy: spins on the queues",
        },
        names(&plan.receive),
        peers.join(", ")
    );
}
