//! A child process on a pseudo-terminal of its own, as on a user's terminal: `hil bench
//! watch` runs a real `hil top` this way for a whole run and reads (and counts) what it
//! draws, so that the view's drawing is part of what is measured.

use std::ffi::CStr;
use std::fs::{File, OpenOptions};
use std::io::{self, Read, Write};
use std::os::fd::{AsRawFd, FromRawFd, OwnedFd};
use std::os::unix::fs::OpenOptionsExt;
use std::os::unix::process::CommandExt;
use std::process::{Child, Command, ExitStatus};
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// A child whose stdin and stdout are the slave side of a pty (its controlling terminal),
/// with a thread that reads everything it draws from the master side.
pub struct PtyChild {
    child: Child,
    master: File,
    drawn: Arc<AtomicU64>,
    reader: Option<JoinHandle<()>>,
}

fn os_err(what: &str) -> io::Error {
    let e = io::Error::last_os_error();
    io::Error::new(e.kind(), format!("{what}: {e}"))
}

impl PtyChild {
    /// Spawn `cmd` on a new pty of `cols` × `rows` characters: stdin and stdout on it, in a
    /// session of its own with the pty as its controlling terminal (stderr stays as `cmd`
    /// set it). `cmd` is consumed so that no copy of the slave side outlives the spawn.
    pub fn spawn(mut cmd: Command, cols: u16, rows: u16) -> io::Result<Self> {
        // SAFETY: posix_openpt has no preconditions; its result is checked before use.
        let fd = unsafe { libc::posix_openpt(libc::O_RDWR | libc::O_NOCTTY | libc::O_CLOEXEC) };
        if fd < 0 {
            return Err(os_err("posix_openpt"));
        }
        // SAFETY: `fd` is a new descriptor that nothing else owns.
        let master = File::from(unsafe { OwnedFd::from_raw_fd(fd) });
        let mut name = [0 as libc::c_char; 128];
        // SAFETY: `master` is an open pty master; `name` is a writable buffer of the length
        // passed, which ptsname_r NUL-terminates on success.
        unsafe {
            if libc::grantpt(master.as_raw_fd()) != 0 {
                return Err(os_err("grantpt"));
            }
            if libc::unlockpt(master.as_raw_fd()) != 0 {
                return Err(os_err("unlockpt"));
            }
            if libc::ptsname_r(master.as_raw_fd(), name.as_mut_ptr(), name.len()) != 0 {
                return Err(os_err("ptsname_r"));
            }
        }
        // SAFETY: NUL-terminated by ptsname_r above.
        let path = unsafe { CStr::from_ptr(name.as_ptr()) }
            .to_string_lossy()
            .into_owned();
        let slave = OpenOptions::new()
            .read(true)
            .write(true)
            .custom_flags(libc::O_NOCTTY)
            .open(&path)?;
        let ws = libc::winsize {
            ws_row: rows,
            ws_col: cols,
            ws_xpixel: 0,
            ws_ypixel: 0,
        };
        // SAFETY: `slave` is an open terminal and `ws` a valid winsize for TIOCSWINSZ.
        if unsafe { libc::ioctl(slave.as_raw_fd(), libc::TIOCSWINSZ, &ws) } != 0 {
            return Err(os_err("TIOCSWINSZ"));
        }
        cmd.stdin(slave.try_clone()?).stdout(slave);
        // SAFETY: only async-signal-safe calls (setsid, ioctl) run between fork and exec.
        unsafe {
            cmd.pre_exec(|| {
                if libc::setsid() < 0 {
                    return Err(io::Error::last_os_error());
                }
                if libc::ioctl(0, libc::TIOCSCTTY, 0) != 0 {
                    return Err(io::Error::last_os_error());
                }
                Ok(())
            });
        }
        let child = cmd.spawn()?;
        drop(cmd);
        let drawn = Arc::new(AtomicU64::new(0));
        let (mut r, n) = (master.try_clone()?, drawn.clone());
        let reader = std::thread::Builder::new()
            .name("pty-reader".into())
            .spawn(move || {
                let mut buf = [0u8; 8192];
                // EIO once the child and every copy of the slave side are gone.
                while let Ok(k @ 1..) = r.read(&mut buf) {
                    n.fetch_add(k as u64, Ordering::Relaxed);
                }
            })?;
        Ok(Self {
            child,
            master,
            drawn,
            reader: Some(reader),
        })
    }

    /// The child's pid.
    pub fn id(&self) -> u32 {
        self.child.id()
    }

    /// Bytes the child has written to its terminal so far.
    pub fn drawn_bytes(&self) -> u64 {
        self.drawn.load(Ordering::Relaxed)
    }

    /// Type `keys` on the child's terminal.
    pub fn type_keys(&mut self, keys: &[u8]) -> io::Result<()> {
        self.master.write_all(keys)
    }

    /// The child's exit status if it exited within `limit`; otherwise it is killed
    /// (SIGKILL) and `None` is returned. The reader is joined either way.
    pub fn wait_for(&mut self, limit: Duration) -> io::Result<Option<ExitStatus>> {
        let t0 = Instant::now();
        let status = loop {
            if let Some(st) = self.child.try_wait()? {
                break Some(st);
            }
            if t0.elapsed() >= limit {
                self.child.kill()?;
                self.child.wait()?;
                break None;
            }
            std::thread::sleep(Duration::from_millis(20));
        };
        if let Some(r) = self.reader.take() {
            let _ = r.join();
        }
        Ok(status)
    }
}

impl Drop for PtyChild {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            let _ = self.child.kill();
            let _ = self.child.wait();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_child_sees_a_terminal_of_the_size_asked_and_its_output_is_counted() {
        let mut cmd = Command::new("sh");
        cmd.args([
            "-c",
            "test -t 0 && test -t 1 && stty size && read k && echo got $k",
        ]);
        let mut c = PtyChild::spawn(cmd, 120, 40).expect("spawn on a pty");
        c.type_keys(b"q\n").unwrap();
        let st = c.wait_for(Duration::from_secs(10)).unwrap();
        assert!(st.is_some_and(|s| s.success()), "{st:?}");
        // "40 120\r\n", the echo of "q\r\n" and "got q\r\n".
        assert!(c.drawn_bytes() >= 8 + 3 + 7, "{} bytes", c.drawn_bytes());
    }
}
