//! SIGINT and SIGTERM: the process's own handlers, which only raise a flag (see the
//! module docs, "Signals").

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};

use super::{Result, TransportError};

/// Set by SIGINT or SIGTERM (signal-hook), polled by the process loops.
///
/// Installing it replaces the default "terminate" disposition of both signals for the
/// whole process. [`ShutdownFlag::signal`] tells which one came last.
#[derive(Debug, Clone)]
pub struct ShutdownFlag {
    raised: Arc<AtomicBool>,
    last: Arc<AtomicI32>,
}

impl ShutdownFlag {
    /// Install the handlers of SIGINT and SIGTERM.
    pub fn install() -> Result<Self> {
        let flag = Self {
            raised: Arc::new(AtomicBool::new(false)),
            last: Arc::new(AtomicI32::new(0)),
        };
        for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            let err = |e: std::io::Error| TransportError::Signal { signal, source: e };
            // Record which signal came first, then raise the flag (actions run in order).
            let last = Arc::clone(&flag.last);
            // SAFETY: the action is a single atomic store, which is async-signal-safe.
            unsafe {
                signal_hook::low_level::register(signal, move || {
                    last.store(signal, Ordering::SeqCst)
                })
            }
            .map_err(err)?;
            signal_hook::flag::register(signal, Arc::clone(&flag.raised)).map_err(err)?;
        }
        Ok(flag)
    }

    /// A signal arrived.
    pub fn is_raised(&self) -> bool {
        self.raised.load(Ordering::SeqCst)
    }

    /// The last signal that arrived (0 if none).
    pub fn signal(&self) -> i32 {
        self.last.load(Ordering::SeqCst)
    }
}
