//! The FMU's log callback: every message goes to the plant's standard error at once (it is
//! `plant.log` under `hil run`), prefixed with its category and status, so that the last
//! line before a crash of the FMU's own code is on disk; the last message is also kept for
//! the error that ends a run.
//!
//! FMI 2.0's logger is variadic: `csrc/fmi2_logger.c` formats it and calls [`hil_fmu_log`];
//! FMI 3.0's is not and lands in [`fmi3_log`].

use std::ffi::{CStr, c_char, c_int, c_void};
use std::io::Write;
use std::sync::Mutex;

/// What the FMU said last.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct LogLine {
    /// The message's category (e.g. `logStatusError`).
    pub category: String,
    /// The status the FMU gave it (`OK`, `Warning`, `Discard`, `Error`, `Fatal`, `Pending`).
    pub status: &'static str,
    /// The message text.
    pub message: String,
}

impl std::fmt::Display for LogLine {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "[{}] {}: {}", self.category, self.status, self.message)
    }
}

/// Where an FMU instance's messages go; its address is the instance environment the FMU
/// passes back to the callback, so it lives in a `Box` for as long as the instance.
#[derive(Debug, Default)]
pub struct LogSink {
    last: Mutex<Option<LogLine>>,
    /// Prefix of the lines written to standard error (the instance name).
    prefix: String,
    /// Write each message to standard error (off in tools that collect them).
    echo: bool,
}

impl LogSink {
    /// A sink that echoes to standard error as `PREFIX: fmu [category] status: message`.
    pub fn new(prefix: &str, echo: bool) -> Self {
        Self {
            last: Mutex::new(None),
            prefix: prefix.to_string(),
            echo,
        }
    }

    /// The last message, if any.
    pub fn last(&self) -> Option<LogLine> {
        self.last.lock().unwrap_or_else(|e| e.into_inner()).clone()
    }

    fn push(&self, line: LogLine) {
        if self.echo {
            let mut err = std::io::stderr().lock();
            let _ = writeln!(err, "{}: fmu {line}", self.prefix);
            let _ = err.flush();
        }
        *self.last.lock().unwrap_or_else(|e| e.into_inner()) = Some(line);
    }
}

/// The name of an FMI status value (the two versions number them alike; 5 is FMI 2's
/// `fmi2Pending`).
pub fn status_name(status: c_int) -> &'static str {
    match status {
        0 => "OK",
        1 => "Warning",
        2 => "Discard",
        3 => "Error",
        4 => "Fatal",
        5 => "Pending",
        _ => "unknown status",
    }
}

/// # Safety
/// `p` is null or a NUL-terminated string.
unsafe fn text(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        // SAFETY: the caller guarantees a NUL-terminated string.
        unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned()
    }
}

/// Called by the FMI 2.0 shim with the formatted message.
///
/// # Safety
/// `env` is the [`LogSink`] given as the component environment (or null); the strings are
/// null or NUL-terminated.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn hil_fmu_log(
    env: *mut c_void,
    _instance: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    if env.is_null() {
        return;
    }
    // SAFETY: env is the LogSink boxed for the instance's lifetime (see the callers).
    let sink = unsafe { &*(env as *const LogSink) };
    sink.push(LogLine {
        // SAFETY: the FMU passes NUL-terminated strings or null.
        category: unsafe { text(category) },
        status: status_name(status),
        // SAFETY: as above; the shim passes its own NUL-terminated buffer.
        message: unsafe { text(message) },
    });
}

/// The FMI 3.0 log message callback (`fmi3LogMessageCallback`).
///
/// # Safety
/// As [`hil_fmu_log`].
pub unsafe extern "C" fn fmi3_log(
    env: *mut c_void,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
) {
    // SAFETY: the same contract as hil_fmu_log's.
    unsafe { hil_fmu_log(env, std::ptr::null(), status, category, message) }
}

unsafe extern "C" {
    /// The variadic FMI 2.0 logger of `csrc/fmi2_logger.c`.
    pub fn hil_fmi2_logger(
        env: *mut c_void,
        instance: *const c_char,
        status: c_int,
        category: *const c_char,
        format: *const c_char,
        ...
    );
}
