//! Lines to stdout and stderr that never panic: `println!` panics when its stream cannot be
//! written (a log on a full disk), and the monitor must not die of its own messages.

use std::io::Write;

/// One line to stdout; a failed write is ignored.
pub fn out(line: &str) {
    let _ = writeln!(std::io::stdout().lock(), "{line}");
}

/// One line to stderr; a failed write is ignored.
pub fn err(line: &str) {
    let _ = writeln!(std::io::stderr().lock(), "{line}");
}
