//! A child's output: both of its pipes copied line by line into `<dir>/<name>.log`, and the
//! last [`TAIL_LINES`] lines of its stderr kept in memory.
//!
//! The log is written by `hil run`, not by the child, so a log that cannot be written (a
//! full disk, a removed run directory) never makes the child fail on its own messages. The
//! first failed write is said once on `hil run`'s stderr (path and OS error), the file is
//! given up, and the tail stays in memory: `hil run` prints it when the log could not be
//! written or the child failed.

use std::collections::VecDeque;
use std::fs::File;
use std::io::{self, BufRead, BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex, MutexGuard};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

/// Lines of a child's stderr kept in memory.
pub const TAIL_LINES: usize = 50;

/// Longest line kept in the tail, bytes (the log gets the whole line).
const TAIL_LINE_BYTES: usize = 1000;

/// How a log failed: the file, the OS error, whether it was a full file system.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogFailure {
    /// `cannot write PATH: ERROR`.
    pub message: String,
    /// The error means no space left ([`hil_common::exit_code::is_out_of_space`]).
    pub out_of_space: bool,
}

#[derive(Debug)]
struct State {
    path: PathBuf,
    file: Option<File>,
    failure: Option<LogFailure>,
    tail: VecDeque<String>,
}

/// The log of one process (shared by its restarts).
#[derive(Debug, Clone)]
pub struct ChildLog {
    name: String,
    state: Arc<Mutex<State>>,
}

impl ChildLog {
    /// Create (truncate) `path` for process `name`; a file that cannot be created is a
    /// failure of the log, not an error: the tail is kept all the same.
    pub fn create(name: &str, path: &Path) -> Self {
        let log = Self {
            name: name.into(),
            state: Arc::new(Mutex::new(State {
                path: path.to_path_buf(),
                file: None,
                failure: None,
                tail: VecDeque::with_capacity(TAIL_LINES),
            })),
        };
        match File::create(path) {
            Ok(f) => log.lock().file = Some(f),
            Err(e) => log.fail(&mut log.lock(), &e),
        }
        log
    }

    fn lock(&self) -> MutexGuard<'_, State> {
        // A panicking copier thread cannot leave the state half-updated in a way that
        // matters (a line or a flag); keep using it.
        self.state.lock().unwrap_or_else(|p| p.into_inner())
    }

    fn fail(&self, st: &mut State, e: &io::Error) {
        st.file = None;
        let f = LogFailure {
            message: format!("cannot write {}: {e}", st.path.display()),
            out_of_space: hil_common::exit_code::is_out_of_space(e),
        };
        let _ = writeln!(
            io::stderr().lock(),
            "hil run: {}; {} output goes on in memory (its last {TAIL_LINES} stderr lines are kept)",
            f.message,
            self.name
        );
        st.failure = Some(f);
    }

    /// Copy one line (with its newline) to the file and, from stderr, to the tail.
    fn line(&self, bytes: &[u8], from_stderr: bool) {
        let mut st = self.lock();
        if let Some(f) = &mut st.file
            && let Err(e) = f.write_all(bytes)
        {
            self.fail(&mut st, &e);
        }
        if from_stderr {
            if st.tail.len() == TAIL_LINES {
                st.tail.pop_front();
            }
            let text = String::from_utf8_lossy(&bytes[..bytes.len().min(TAIL_LINE_BYTES)]);
            st.tail
                .push_back(text.trim_end_matches(['\n', '\r']).to_string());
        }
    }

    /// Start a thread that copies `pipe` line by line until it closes.
    pub fn copy(&self, pipe: impl Read + Send + 'static, from_stderr: bool) -> JoinHandle<()> {
        let log = self.clone();
        std::thread::spawn(move || {
            let mut r = BufReader::new(pipe);
            let mut buf = Vec::new();
            loop {
                buf.clear();
                match r.read_until(b'\n', &mut buf) {
                    Ok(0) => break,
                    Ok(_) => log.line(&buf, from_stderr),
                    Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
                    Err(_) => break,
                }
            }
        })
    }

    /// The log's path.
    pub fn path(&self) -> PathBuf {
        self.lock().path.clone()
    }

    /// How the log failed, if it did.
    pub fn failure(&self) -> Option<LogFailure> {
        self.lock().failure.clone()
    }

    /// The last [`TAIL_LINES`] lines of stderr, oldest first.
    pub fn tail(&self) -> Vec<String> {
        self.lock().tail.iter().cloned().collect()
    }
}

/// The line of a process's log that says most about how it ended: the last message of
/// an FMU (`fmu [category] status: ...`, see `hil_plant::fmu::log`) if it logged one, else
/// the last line. Read from the file's last 64 KiB.
pub fn last_words(log: &std::path::Path) -> Option<String> {
    use std::io::{Read, Seek, SeekFrom};
    let mut f = std::fs::File::open(log).ok()?;
    let len = f.metadata().ok()?.len();
    f.seek(SeekFrom::Start(len.saturating_sub(64 << 10))).ok()?;
    let mut buf = Vec::new();
    f.read_to_end(&mut buf).ok()?;
    let text = String::from_utf8_lossy(&buf);
    let lines: Vec<&str> = text
        .lines()
        .map(str::trim)
        .filter(|l| !l.is_empty())
        .collect();
    lines
        .iter()
        .rev()
        .find(|l| l.contains(": fmu ["))
        .or(lines.last())
        .map(|l| l.to_string())
}

/// Wait for the copier threads to see their pipes close, at most `timeout` (a grandchild
/// that inherited a pipe could hold it open).
pub fn join_copiers(copiers: &mut Vec<JoinHandle<()>>, timeout: Duration) {
    let t0 = Instant::now();
    while copiers.iter().any(|h| !h.is_finished()) && t0.elapsed() < timeout {
        std::thread::sleep(Duration::from_millis(2));
    }
    for h in std::mem::take(copiers) {
        if h.is_finished() {
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lines_go_to_the_file_and_the_last_stderr_lines_to_the_tail() {
        let d = std::env::temp_dir().join(format!("hil-childlog-{}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        let log = ChildLog::create("plant", &d.join("plant.log"));
        let out = "out 1\nout 2\n".as_bytes().to_vec();
        let err: String = (0..60).map(|i| format!("err {i}\n")).collect();
        let mut hs = vec![
            log.copy(io::Cursor::new(out), false),
            log.copy(io::Cursor::new(err.into_bytes()), true),
        ];
        join_copiers(&mut hs, Duration::from_secs(5));
        let text = std::fs::read_to_string(d.join("plant.log")).unwrap();
        assert!(text.contains("out 2\n") && text.contains("err 59\n") && text.contains("err 0\n"));
        let tail = log.tail();
        assert_eq!(tail.len(), TAIL_LINES);
        assert_eq!(tail[0], "err 10");
        assert_eq!(tail[TAIL_LINES - 1], "err 59");
        assert_eq!(log.failure(), None);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_log_on_a_full_device_fails_once_and_keeps_the_tail() {
        // /dev/full: every write fails with ENOSPC.
        let log = ChildLog::create("monitor", Path::new("/dev/full"));
        let mut hs = vec![log.copy(io::Cursor::new(b"a\nb\n".to_vec()), true)];
        join_copiers(&mut hs, Duration::from_secs(5));
        let f = log.failure().expect("the write failed");
        assert!(f.out_of_space, "{f:?}");
        assert!(f.message.contains("/dev/full"), "{}", f.message);
        assert_eq!(log.tail(), ["a", "b"]);
    }

    #[test]
    fn a_log_that_cannot_be_created_keeps_the_tail() {
        let log = ChildLog::create("x", Path::new("/nonexistent-dir-hil/x.log"));
        let f = log.failure().unwrap();
        assert!(!f.out_of_space && f.message.contains("/nonexistent-dir-hil/x.log"));
        let mut hs = vec![log.copy(io::Cursor::new(b"only in memory\n".to_vec()), true)];
        join_copiers(&mut hs, Duration::from_secs(5));
        assert_eq!(log.tail(), ["only in memory"]);
    }
}
