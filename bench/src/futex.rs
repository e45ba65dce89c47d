//! The sleeping floor without any middleware: two futex words and one slot per sample in a
//! shared file mapping. The writer stores the sample, bumps its word (release) and
//! `FUTEX_WAKE`s; the reader `FUTEX_WAIT`s until the word moves, then reads (acquire).

use std::cell::UnsafeCell;
use std::fs::OpenOptions;
use std::os::fd::AsRawFd;
use std::path::Path;
use std::sync::atomic::{AtomicU32, Ordering};

use anyhow::Context;
use hil_common::clock::now_ns;
use hil_common::samples::{ActuatorCommand, SensorSample};

use crate::link::{PingLink, PongLink};

/// The shared page.
#[repr(C)]
struct Shared {
    /// Bumped by the ping after writing `sensor`.
    ping_seq: AtomicU32,
    /// Bumped by the pong after writing `command`.
    pong_seq: AtomicU32,
    sensor: UnsafeCell<SensorSample>,
    command: UnsafeCell<ActuatorCommand>,
}

/// Which end of the mapping this is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum End {
    /// Writes `sensor`, reads `command`.
    Ping,
    /// Writes `command`, reads `sensor`.
    Pong,
}

/// One end of the futex ping-pong.
#[derive(Debug)]
pub struct FutexSide {
    shared: *mut Shared,
    end: End,
    /// Our word's value after our last write.
    sent: u32,
    /// The other word's value we consumed last.
    seen: u32,
}

impl FutexSide {
    /// Map `path` (created, zeroed and sized by the first opener).
    pub fn open(path: &Path, end: End) -> anyhow::Result<Self> {
        let f = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .with_context(|| format!("open {}", path.display()))?;
        let len = std::mem::size_of::<Shared>();
        f.set_len(len as u64)?;
        // SAFETY: a fresh shared mapping of a file we just sized; checked for MAP_FAILED.
        let p = unsafe {
            libc::mmap(
                std::ptr::null_mut(),
                len,
                libc::PROT_READ | libc::PROT_WRITE,
                libc::MAP_SHARED,
                f.as_raw_fd(),
                0,
            )
        };
        anyhow::ensure!(
            p != libc::MAP_FAILED,
            "mmap {}: {}",
            path.display(),
            std::io::Error::last_os_error()
        );
        Ok(Self {
            shared: p.cast(),
            end,
            sent: 0,
            seen: 0,
        })
    }

    fn shared(&self) -> &Shared {
        // SAFETY: the mapping lives until drop; its fields are atomics and UnsafeCells.
        unsafe { &*self.shared }
    }

    fn words(&self) -> (&AtomicU32, &AtomicU32) {
        let s = self.shared();
        match self.end {
            End::Ping => (&s.ping_seq, &s.pong_seq),
            End::Pong => (&s.pong_seq, &s.ping_seq),
        }
    }

    fn publish(&mut self) {
        let v = self.sent.wrapping_add(1);
        self.sent = v;
        let (own, _) = self.words();
        own.store(v, Ordering::Release);
        // SAFETY: FUTEX_WAKE on a valid, aligned u32 in a shared mapping.
        unsafe {
            libc::syscall(
                libc::SYS_futex,
                own.as_ptr(),
                libc::FUTEX_WAKE,
                1,
                std::ptr::null::<libc::timespec>(),
                std::ptr::null::<u32>(),
                0,
            );
        }
    }

    /// Wait until the other word moves past what we saw, or the deadline; whether it moved.
    fn wait_until(&mut self, deadline_ns: u64) -> bool {
        loop {
            let seen = self.seen;
            let (_, other) = self.words();
            let v = other.load(Ordering::Acquire);
            if v != seen {
                self.seen = v;
                return true;
            }
            let now = now_ns();
            if now >= deadline_ns {
                return false;
            }
            let left = deadline_ns - now;
            let ts = libc::timespec {
                tv_sec: (left / 1_000_000_000) as libc::time_t,
                tv_nsec: (left % 1_000_000_000) as libc::c_long,
            };
            // SAFETY: FUTEX_WAIT on a valid u32 with a relative timeout; returns at once if
            // the word is no longer `v` (no lost wake-up).
            unsafe {
                libc::syscall(
                    libc::SYS_futex,
                    other.as_ptr(),
                    libc::FUTEX_WAIT,
                    v,
                    &ts as *const libc::timespec,
                    std::ptr::null::<u32>(),
                    0,
                );
            }
        }
    }
}

impl Drop for FutexSide {
    fn drop(&mut self) {
        // SAFETY: unmapping our own mapping once.
        unsafe { libc::munmap(self.shared.cast(), std::mem::size_of::<Shared>()) };
    }
}

impl PingLink for FutexSide {
    fn send(&mut self, s: &SensorSample) -> anyhow::Result<()> {
        // SAFETY: only the ping writes `sensor`, and the pong reads it only after the
        // release store of `ping_seq` that follows.
        unsafe { *self.shared().sensor.get() = *s };
        self.publish();
        Ok(())
    }
    fn recv(&mut self, deadline_ns: u64) -> anyhow::Result<Option<ActuatorCommand>> {
        // SAFETY: read after the acquire load that saw the pong's release store.
        Ok(self
            .wait_until(deadline_ns)
            .then(|| unsafe { *self.shared().command.get() }))
    }
}

impl PongLink for FutexSide {
    fn recv(&mut self, slice_ns: u64) -> anyhow::Result<Option<SensorSample>> {
        // SAFETY: as in the ping's recv, for `sensor`.
        Ok(self
            .wait_until(now_ns() + slice_ns)
            .then(|| unsafe { *self.shared().sensor.get() }))
    }
    fn send(&mut self, c: &ActuatorCommand) -> anyhow::Result<()> {
        // SAFETY: only the pong writes `command`.
        unsafe { *self.shared().command.get() = *c };
        self.publish();
        Ok(())
    }
}
