//! The pump's loop: it performs the [`Decider`]'s actions on the edge and the session and
//! feeds back what came of them. It reads the time only through the injected [`Clock`]:
//! once at the start of a round and once after the round's batch was recorded.

use super::config::PumpConfig;
use super::decide::{Action, Decider, Event, Progress};
use super::edge::SampleSource;
use crate::record::Record;
use crate::report::EndReason;
use crate::session::Session;
use hil_common::clock::Clock;

/// How the loop ended: the reason and, for a failure, what failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PumpEnd {
    /// Why.
    pub reason: EndReason,
    /// The failure, if any.
    pub error: Option<String>,
}

impl PumpEnd {
    pub(super) fn ok(reason: EndReason) -> Self {
        Self {
            reason,
            error: None,
        }
    }
}

/// Record from `src` into `session` until the run is over (see [`super`]); `stop` tells
/// whether SIGINT/SIGTERM arrived; `clock` is the loop's only time
/// (`hil_common::clock::MonotonicClock` in the process).
pub fn pump<S: SampleSource, C: Clock + ?Sized>(
    src: &mut S,
    session: &mut Session,
    stop: &dyn Fn() -> bool,
    cfg: &PumpConfig,
    clock: &C,
) -> PumpEnd {
    let mut decider = Decider::new(*cfg);
    let mut buf = Vec::with_capacity(256);
    loop {
        let stopping = stop();
        let mut action = decider.step(Event::Round { stopping }, clock.now_ns());
        // The round's time, read once after its batch was recorded.
        let mut now = 0;
        loop {
            action = match action {
                Action::Wait(timeout) => {
                    if let Err(e) = src.wait(timeout) {
                        return transport_failed(e);
                    }
                    Action::Drain
                }
                Action::Drain => {
                    buf.clear();
                    if let Err(e) = src.drain(&mut buf) {
                        return transport_failed(e);
                    }
                    record_all(session, &buf);
                    now = clock.now_ns();
                    let progress = Progress::of(session.recorder(), &buf);
                    decider.step(Event::Recorded(progress), now)
                }
                Action::Look => decider.step(Event::Looked(src.loop_present()), now),
                Action::Next => break,
                Action::End(reason) => return PumpEnd::ok(reason),
            };
        }
    }
}

/// Record every sample of `buf` into `session`, then flush the record files: after every
/// batch that brought something, so that a killed monitor loses at most the batch it was
/// writing (README, "What a killed monitor can lose").
pub(super) fn record_all(session: &mut Session, buf: &[Record]) {
    if buf.is_empty() {
        return;
    }
    for r in buf {
        session.record(r);
    }
    session.flush();
}

fn transport_failed(e: impl std::fmt::Display) -> PumpEnd {
    PumpEnd {
        reason: EndReason::TransportError,
        error: Some(e.to_string()),
    }
}
