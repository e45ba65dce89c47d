//! Who is up, across hosts: Zenoh liveliness tokens for the bridges and for the processes'
//! readiness marks.
//!
//! - Each bridge holds the token `hil/<stack>/bridge/<host>` while it runs; the others
//!   see it come and go (a token goes away when its bridge ends or its link lease
//!   expires) and count the outages ([`crate::ledger::Ledger::peer_presence`]).
//! - For each process on its host, a bridge holds `hil/<stack>/ready/<role>` while that
//!   process's readiness mark exists in local shared memory (checked every [`CHECK`]).
//! - For each process elsewhere, a bridge holds the local readiness mark `ready/<role>` while
//!   that process's token exists: the launcher and `hil setpoint` on this host wait for a
//!   remote process exactly as for a local one.

use std::collections::HashMap;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use hil_common::clock::now_ns;
use hil_common::launchfile::Role;
use hil_common::services::{ServiceId, StackNames};
use hil_common::transport::{ReadyMark, Transport, TransportError, missing_services};
use zenoh::liveliness::LivelinessToken;
use zenoh::sample::SampleKind;
use zenoh::{Session, Wait};

use crate::keys::Keys;
use crate::ledger::Ledger;
use crate::options::parse_role;

/// How often the local readiness marks are checked.
pub const CHECK: Duration = Duration::from_millis(50);

/// A liveliness change seen on Zenoh.
#[derive(Debug)]
enum Change {
    /// A remote process's readiness (role, up).
    Ready(Role, bool),
}

/// The presence side of a bridge: its own token and the liveliness subscribers.
pub struct Presence {
    _own: LivelinessToken,
    _bridges: zenoh::pubsub::Subscriber<()>,
    _ready: zenoh::pubsub::Subscriber<()>,
    changes: Receiver<Change>,
}

impl std::fmt::Debug for Presence {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Presence")
    }
}

/// Declare this bridge's token and watch the others' and the readiness tokens.
pub fn declare(
    session: &Session,
    stack: &str,
    host: &str,
    remote: &[Role],
    ledger: Arc<Mutex<Ledger>>,
) -> zenoh::Result<Presence> {
    let keys = Keys::new(stack);
    let own = session
        .liveliness()
        .declare_token(keys.bridge(host))
        .wait()?;
    let me = host.to_string();
    let bridges = session
        .liveliness()
        .declare_subscriber(keys.bridge("*"))
        .history(true)
        .callback(move |s| {
            let peer = Keys::last(s.key_expr().as_str());
            if peer != me {
                let up = s.kind() == SampleKind::Put;
                ledger
                    .lock()
                    .expect("ledger")
                    .peer_presence(peer, up, now_ns());
            }
        })
        .wait()?;
    let (tx, changes): (Sender<Change>, _) = channel();
    let remote = remote.to_vec();
    let ready = session
        .liveliness()
        .declare_subscriber(keys.ready_all())
        .history(true)
        .callback(move |s| {
            if let Ok(role) = parse_role(Keys::last(s.key_expr().as_str()))
                && remote.contains(&role)
            {
                let _ = tx.send(Change::Ready(role, s.kind() == SampleKind::Put));
            }
        })
        .wait()?;
    Ok(Presence {
        _own: own,
        _bridges: bridges,
        _ready: ready,
        changes,
    })
}

/// Mirror readiness both ways until `stop` is set (see the module docs).
pub fn mirror(
    session: &Session,
    names: &StackNames,
    here: &[Role],
    presence: &Presence,
    stop: Arc<AtomicBool>,
) -> Result<(), TransportError> {
    let keys = Keys::new(names.stack());
    let t = Transport::open(names, "bridge-ready")?;
    let mut tokens: HashMap<Role, LivelinessToken> = HashMap::new();
    let mut marks: HashMap<Role, ReadyMark> = HashMap::new();
    while !stop.load(Ordering::Relaxed) {
        for &role in here {
            let id = ServiceId::Ready(role.as_str().into());
            let ready = missing_services(names, std::slice::from_ref(&id))?.is_empty();
            match (ready, tokens.contains_key(&role)) {
                (true, false) => {
                    match session.liveliness().declare_token(keys.ready(role)).wait() {
                        Ok(tok) => {
                            tokens.insert(role, tok);
                        }
                        Err(e) => {
                            eprintln!("hil-bridge: cannot announce {} ready: {e}", role.as_str())
                        }
                    }
                }
                (false, true) => {
                    tokens.remove(&role);
                }
                _ => {}
            }
        }
        while let Ok(Change::Ready(role, up)) = presence.changes.try_recv() {
            if up {
                if let std::collections::hash_map::Entry::Vacant(e) = marks.entry(role) {
                    e.insert(t.announce_ready_of(role.as_str())?);
                }
            } else {
                marks.remove(&role);
            }
        }
        std::thread::sleep(CHECK);
    }
    Ok(())
}
