//! Sleeping on event listeners with a timeout.

use std::fmt::Debug;
use std::time::Duration;

use iceoryx2::prelude::*;
use iceoryx2::waitset::WaitSetRunResult;

use super::{EventListener, Result, TransportError};

/// Why [`Waiter::wait`] returned.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Wake {
    /// These listeners fired: bit i set for `listeners[i]` (their notifications are consumed).
    Events(u64),
    /// The timeout passed without a notification.
    Timeout,
    /// A signal interrupted the wait (check the [`ShutdownFlag`](super::ShutdownFlag)).
    Interrupted,
}

/// Sleeps on event listeners: an iceoryx2 WaitSet created with signal handling disabled.
///
/// [`Waiter::arm`] attaches listeners once for a whole loop (cheapest per wait);
/// [`Waiter::wait`] attaches, waits once and detaches.
pub struct Waiter {
    ws: WaitSet<ipc::Service>,
}

impl Debug for Waiter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Waiter")
    }
}

impl Waiter {
    /// A WaitSet that installs no signal handler.
    pub fn new() -> Result<Self> {
        let ws = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| TransportError::Wait {
                step: None,
                source: e.into(),
            })?;
        Ok(Self { ws })
    }

    /// Attach `listeners` (at most 64) for repeated waits; they stay attached until the
    /// returned [`Armed`] is dropped.
    pub fn arm<'w, 'l>(&'w self, listeners: &[&'l EventListener]) -> Result<Armed<'w, 'l>> {
        assert!(listeners.len() <= 64, "at most 64 listeners per waiter");
        let mut guards = Vec::with_capacity(listeners.len());
        for l in listeners {
            guards.push(self.ws.attach_notification(&l.listener).map_err(|e| {
                TransportError::Wait {
                    step: Some(format!("attach `{}`", l.service)),
                    source: e.into(),
                }
            })?);
        }
        Ok(Armed {
            ws: &self.ws,
            guards,
            listeners: listeners.to_vec(),
        })
    }

    /// Attach `listeners`, sleep once (see [`Armed::wait`]), detach.
    pub fn wait(&self, listeners: &[&EventListener], timeout: Duration) -> Result<Wake> {
        self.arm(listeners)?.wait(timeout)
    }
}

/// Listeners attached to a [`Waiter`].
pub struct Armed<'w, 'l> {
    ws: &'w WaitSet<ipc::Service>,
    guards: Vec<WaitSetGuard<'w, 'l, ipc::Service>>,
    listeners: Vec<&'l EventListener>,
}

impl Debug for Armed<'_, '_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries(self.listeners.iter().map(|l| &l.service))
            .finish()
    }
}

impl Armed<'_, '_> {
    /// Sleep until one of the listeners is notified or `timeout` passes, then consume the
    /// notifications of those that fired (so that the next wait sleeps again).
    ///
    /// The WaitSet's timeout has a resolution of about 1 ms (epoll): pass a deadline that
    /// must be met to a loop that checks the clock, not to a single wait. With no listener
    /// attached (a bridge that sends only setpoints, say) it sleeps `timeout` and returns
    /// [`Wake::Timeout`] (an empty iceoryx2 WaitSet refuses to wait).
    pub fn wait(&self, timeout: Duration) -> Result<Wake> {
        if self.guards.is_empty() {
            std::thread::sleep(timeout);
            return Ok(Wake::Timeout);
        }
        let mut fired = 0u64;
        let mut drain_err = None;
        let result = self
            .ws
            .wait_and_process_once_with_timeout(
                |id| {
                    for (i, g) in self.guards.iter().enumerate() {
                        if id.has_event_from(g) {
                            fired |= 1 << i;
                            if let Err(e) = self.listeners[i].drain() {
                                drain_err = Some(e);
                            }
                        }
                    }
                    CallbackProgression::Continue
                },
                timeout,
            )
            .map_err(|e| TransportError::Wait {
                step: None,
                source: e.into(),
            })?;
        if let Some(e) = drain_err {
            return Err(e);
        }
        Ok(match result {
            WaitSetRunResult::Interrupt | WaitSetRunResult::TerminationRequest => Wake::Interrupted,
            _ if fired != 0 => Wake::Events(fired),
            _ => Wake::Timeout,
        })
    }
}
