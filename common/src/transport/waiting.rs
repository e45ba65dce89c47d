//! Sleeping on event listeners with a timeout: one `ppoll` on the listeners' sockets.
//!
//! iceoryx2's own ways cost more system calls per wait than the wake-up itself needs
//! (measured with `strace -c`, docs/transport.md "System calls per wait"):
//! - a `WaitSet` wait is `epoll_wait`, a `fcntl(F_GETFD)` per ready descriptor (the
//!   reactor checks that it is still open) and the `recvfrom` that consumes the
//!   notification; attaching per wait adds two `epoll_ctl` and, per attachment, an
//!   `openat`/`read`/`close` of `/proc/sys/fs/epoll/max_user_watches`;
//! - `Listener::timed_wait` switches the socket to blocking mode and back (four `fcntl`),
//!   sets `SO_RCVTIMEO` (`setsockopt`) and reads until the socket is empty (a second
//!   `recvfrom` that fails with EAGAIN): seven calls.
//!
//! Here a wait is one `ppoll` on the sockets (nanosecond timeout), and one `recvfrom` per
//! listener that fired (iceoryx2's `Listener::try_wait`, whose socket stays in
//! non-blocking mode). A notifier sends a datagram only to a listener that has consumed
//! its last one (iceoryx2 keeps a notified state per connection), so a listener that is
//! drained once per wake-up costs its notifiers one `sendto` per wake-up, not per sample.

use std::fmt::Debug;
use std::time::Duration;

use iceoryx2::prelude::FileDescriptorBased;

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

/// Most listeners one wait takes.
pub const MAX_LISTENERS: usize = 64;

/// Sleeps on event listeners. It holds nothing of its own: the listeners' sockets are
/// polled as they are, so waiting installs no signal handler and attaches nothing.
///
/// [`Waiter::arm`] fixes the listeners for a whole loop; [`Waiter::wait`] takes them for one
/// wait. Both cost the same per wait.
pub struct Waiter {
    _private: (),
}

impl Debug for Waiter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("Waiter")
    }
}

impl Waiter {
    /// A waiter (never fails today; the `Result` keeps the signature of a waiter that
    /// has to create something).
    pub fn new() -> Result<Self> {
        Ok(Self { _private: () })
    }

    /// Fix `listeners` (at most [`MAX_LISTENERS`]) for repeated waits.
    pub fn arm<'w, 'l>(&'w self, listeners: &[&'l EventListener]) -> Result<Armed<'w, 'l>> {
        assert!(
            listeners.len() <= MAX_LISTENERS,
            "at most {MAX_LISTENERS} listeners per waiter"
        );
        Ok(Armed {
            _waiter: self,
            listeners: listeners.to_vec(),
        })
    }

    /// Sleep once on `listeners` (see [`Armed::wait`]).
    pub fn wait(&self, listeners: &[&EventListener], timeout: Duration) -> Result<Wake> {
        self.arm(listeners)?.wait(timeout)
    }
}

/// Listeners fixed for the waits of a [`Waiter`].
pub struct Armed<'w, 'l> {
    _waiter: &'w Waiter,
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
    /// Sleep until one of the listeners is notified or `timeout` passes. The notifications
    /// of those that fired are consumed at the start of the next wait, which then returns
    /// at once so that the caller looks at its queues before it sleeps (see
    /// [`EventListener::timed_wait`] for why).
    ///
    /// The timeout has the kernel's timer resolution (`ppoll`), but a deadline that must
    /// be met still belongs to a loop that checks the clock: a wait ends early, with
    /// [`Wake::Interrupted`], on SIGINT or SIGTERM once a [`ShutdownFlag`](super::ShutdownFlag)
    /// is installed (its pipe is polled too). With no listener it sleeps `timeout` and returns [`Wake::Timeout`] (a bridge
    /// that sends only setpoints, say).
    pub fn wait(&self, timeout: Duration) -> Result<Wake> {
        let mut drained = 0u64;
        for (i, l) in self.listeners.iter().enumerate() {
            if l.fired.load(std::sync::atomic::Ordering::Relaxed) {
                l.drain()?;
                drained |= 1 << i;
            }
        }
        if drained != 0 {
            return Ok(Wake::Events(drained));
        }
        let n = self.listeners.len();
        let mut fds = [libc::pollfd {
            fd: -1,
            events: 0,
            revents: 0,
        }; MAX_LISTENERS];
        for (p, l) in fds.iter_mut().zip(&self.listeners) {
            p.fd = l.raw_fd();
            p.events = libc::POLLIN;
        }
        let ready = match poll(&mut fds[..n], timeout) {
            Ok(Polled::Timeout) => return Ok(Wake::Timeout),
            Ok(Polled::Stop) => return Ok(Wake::Interrupted),
            Ok(Polled::Ready) => fds[..n].iter().map(|p| p.revents != 0),
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {
                return Ok(Wake::Interrupted);
            }
            Err(e) => {
                return Err(TransportError::Wait {
                    step: Some("ppoll".into()),
                    source: e.into(),
                });
            }
        };
        let mut fired = 0u64;
        for (i, r) in ready.enumerate() {
            if r {
                fired |= 1 << i;
                self.listeners[i]
                    .fired
                    .store(true, std::sync::atomic::Ordering::Relaxed);
            }
        }
        Ok(if fired == 0 {
            Wake::Timeout
        } else {
            Wake::Events(fired)
        })
    }
}

/// What [`poll`] saw.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Polled {
    /// Some of the descriptors are ready (their `revents` say which).
    Ready,
    /// None is, and the timeout passed.
    Timeout,
    /// A stop request came (the shutdown flag's pipe; see the module docs of `transport`,
    /// "Signals").
    Stop,
}

/// One `ppoll` for at most `timeout` on `fds` (at most [`MAX_LISTENERS`] + 1) and, while
/// the installed shutdown flag is down, on its pipe: every wait of the process ends at once
/// on a stop request. The `revents` of `fds` are written back.
pub(super) fn poll(fds: &mut [libc::pollfd], timeout: Duration) -> std::io::Result<Polled> {
    let n = fds.len();
    assert!(
        n <= MAX_LISTENERS + 1,
        "at most {} descriptors",
        MAX_LISTENERS + 1
    );
    let mut all = [libc::pollfd {
        fd: -1,
        events: 0,
        revents: 0,
    }; MAX_LISTENERS + 2];
    all[..n].copy_from_slice(fds);
    let watched = match super::signals::wake_fd() {
        Some(fd) => {
            all[n].fd = fd;
            all[n].events = libc::POLLIN;
            n + 1
        }
        None => n,
    };
    let ts = libc::timespec {
        tv_sec: timeout.as_secs().min(i64::MAX as u64) as libc::time_t,
        tv_nsec: timeout.subsec_nanos() as libc::c_long,
    };
    // SAFETY: `all[..watched]` is a valid slice of pollfd for the call's duration; `ts`
    // outlives it; a null signal mask keeps the thread's own.
    let r = unsafe {
        libc::ppoll(
            all.as_mut_ptr(),
            watched as libc::nfds_t,
            &ts,
            std::ptr::null(),
        )
    };
    if r < 0 {
        return Err(std::io::Error::last_os_error());
    }
    fds.copy_from_slice(&all[..n]);
    Ok(if watched > n && all[n].revents != 0 {
        Polled::Stop
    } else if fds.iter().any(|p| p.revents != 0) {
        Polled::Ready
    } else {
        Polled::Timeout
    })
}

impl EventListener {
    /// The listener's socket (iceoryx2's unix-datagram event), polled by a wait.
    pub(super) fn raw_fd(&self) -> i32 {
        // SAFETY: the descriptor stays open for the life of the listener, which outlives
        // every wait that borrows it.
        unsafe { self.listener.file_descriptor().native_handle() }
    }
}
