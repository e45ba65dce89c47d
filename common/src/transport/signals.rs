//! SIGINT and SIGTERM: the process's own handlers, which only raise a flag and wake every
//! wait of the process (see the module docs, "Signals"); [`SignalPipe`], the self-pipe a
//! wait polls to wake on a signal (`hil run` uses one for SIGCHLD).

use std::io::Read;
use std::os::fd::AsRawFd;
use std::os::unix::net::UnixStream;
use std::sync::atomic::{AtomicBool, AtomicI32, Ordering};
use std::sync::{Arc, OnceLock};

use super::{Result, TransportError};

/// Set by SIGINT or SIGTERM (signal-hook), polled by the process loops.
///
/// Installing it replaces the default "terminate" disposition of both signals for the
/// whole process. [`ShutdownFlag::signal`] tells which one came last.
///
/// Each signal also writes a byte to a [`SignalPipe`] (after the flag is raised), whose read
/// end every [`waiting`](super::waiting) `ppoll` of the process watches while the flag is
/// down: a wait ends at once on a stop request, whichever thread the signal hit and however
/// long its timeout, so the loops need no short wait slices to see the flag.
#[derive(Debug, Clone)]
pub struct ShutdownFlag {
    raised: Arc<AtomicBool>,
    last: Arc<AtomicI32>,
    /// Its self-pipe (kept open for as long as a flag lives; the first one is also in WAKE).
    _pipe: Arc<SignalPipe>,
}

/// The first installed flag's pipe and its flag, which [`wake_fd`] hands to every wait.
static WAKE: OnceLock<(Arc<SignalPipe>, Arc<AtomicBool>)> = OnceLock::new();

/// The descriptor a wait polls beside its listeners to wake on SIGINT or SIGTERM: the
/// installed [`ShutdownFlag`]'s pipe while the flag is down (`None` once it is raised, since
/// the pipe then stays readable, or when no flag was installed).
pub(super) fn wake_fd() -> Option<i32> {
    let (pipe, raised) = WAKE.get()?;
    (!raised.load(Ordering::SeqCst)).then(|| pipe.fd())
}

/// A self-pipe: each of its signals writes a byte to it, so that a `poll` on [`Self::fd`]
/// wakes when one arrives (signal-hook's `low_level::pipe`).
#[derive(Debug)]
pub struct SignalPipe {
    read: UnixStream,
}

impl SignalPipe {
    /// A pipe written by every one of `signals` (their handlers are added to the ones
    /// already installed; register a flag before the pipe, so that a reader who sees the
    /// pipe readable also sees the flag).
    pub fn install(signals: &[i32]) -> Result<Self> {
        let pair = UnixStream::pair();
        let (read, write) = pair.map_err(|e| TransportError::Signal {
            signal: signals.first().copied().unwrap_or(0),
            source: e,
        })?;
        read.set_nonblocking(true)
            .map_err(|e| TransportError::Signal {
                signal: signals.first().copied().unwrap_or(0),
                source: e,
            })?;
        for &signal in signals {
            let w = write
                .try_clone()
                .map_err(|e| TransportError::Signal { signal, source: e })?;
            signal_hook::low_level::pipe::register(signal, w)
                .map_err(|e| TransportError::Signal { signal, source: e })?;
        }
        Ok(Self { read })
    }

    /// The read end, to poll for `POLLIN`.
    pub fn fd(&self) -> i32 {
        self.read.as_raw_fd()
    }

    /// Sleep until one of its signals comes, a stop request comes (the shutdown flag's pipe,
    /// as every wait of the process) or `timeout` passes; returns whether one of its
    /// signals came. Its bytes are read before it returns (clear the pipe, then act, so
    /// that a signal after the caller looked wakes the next wait).
    pub fn wait(&self, timeout: std::time::Duration) -> Result<bool> {
        let mut fd = [libc::pollfd {
            fd: self.fd(),
            events: libc::POLLIN,
            revents: 0,
        }];
        match super::waiting::poll(&mut fd, timeout) {
            Ok(super::waiting::Polled::Ready) => Ok(self.drain()),
            Ok(_) => Ok(false),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => Ok(false),
            Err(e) => Err(TransportError::Wait {
                step: Some("ppoll".into()),
                source: e.into(),
            }),
        }
    }

    /// Read every byte the handlers wrote; returns whether there was one (a signal came since
    /// the last drain).
    pub fn drain(&self) -> bool {
        let mut buf = [0u8; 64];
        let mut any = false;
        loop {
            match (&self.read).read(&mut buf) {
                Ok(0) => return any,
                Ok(_) => any = true,
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(_) => return any,
            }
        }
    }
}

impl ShutdownFlag {
    /// Install the handlers of SIGINT and SIGTERM.
    pub fn install() -> Result<Self> {
        let raised = Arc::new(AtomicBool::new(false));
        let last = Arc::new(AtomicI32::new(0));
        for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            let err = |e: std::io::Error| TransportError::Signal { signal, source: e };
            // Record which signal came first, then raise the flag (actions run in order).
            let last = Arc::clone(&last);
            // SAFETY: the action is a single atomic store, which is async-signal-safe.
            unsafe {
                signal_hook::low_level::register(signal, move || {
                    last.store(signal, Ordering::SeqCst)
                })
            }
            .map_err(err)?;
            signal_hook::flag::register(signal, Arc::clone(&raised)).map_err(err)?;
        }
        // After the flag, so that the pipe is readable only once the flag is raised.
        let pipe = Arc::new(SignalPipe::install(&[
            signal_hook::consts::SIGINT,
            signal_hook::consts::SIGTERM,
        ])?);
        let _ = WAKE.set((Arc::clone(&pipe), Arc::clone(&raised)));
        Ok(Self {
            raised,
            last,
            _pipe: pipe,
        })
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
