//! One live progress line on a terminal (indicatif) for long work: `hil run`, `hil soak`,
//! `hil identify --live` and the long `hil bench` subcommands. It shows the units done
//! against those expected (ticks, round trips), the time elapsed and left, and a message
//! (misses and watchdog trips so far, the last y against y_r, ...). Nothing is drawn when
//! stdout is not a terminal: a pipe or CI sees only the command's usual lines.
//!
//! The line is redrawn by its own thread every [`TICK`] from a `poll` closure, so the work
//! it follows only stores counters (a relaxed atomic, a file it writes anyway) and never
//! waits for the terminal.

use std::io::IsTerminal;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::thread::JoinHandle;
use std::time::Duration;

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// Redraw interval of the line.
pub const TICK: Duration = Duration::from_millis(250);

/// What the line shows at one redraw.
#[derive(Debug, Clone, PartialEq)]
pub struct Status {
    /// Units done so far (capped at the expected count).
    pub done: u64,
    /// The message after the times.
    pub message: String,
}

/// The message of a line that follows a stack: misses, watchdog trips, and y against y_r
/// when known (`last` = (y_r, y), units of y).
pub fn stack_message(misses: u64, trips: u64, last: Option<(f64, f64)>) -> String {
    let y = last
        .map(|(y_r, y)| format!(" · y {y:.3} vs y_r {y_r:.3}"))
        .unwrap_or_default();
    format!("misses {misses} · watchdog trips {trips}{y}")
}

/// The indicatif template of a line counting `unit`s.
fn template(unit: &str) -> String {
    format!(
        "{{prefix}}{{bar:24}} {{pos}}/{{len}} {unit} · {{elapsed}} elapsed, {{eta}} left · {{msg}}"
    )
}

/// A running progress line; [`Line::finish`] (or drop) clears it.
pub struct Line {
    bar: ProgressBar,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
}

impl Line {
    /// Start a line labelled `label` (may be empty) counting `expected` `unit`s, redrawn
    /// every [`TICK`] from the `poll` that `make` builds on the line's thread (so `poll`
    /// may hold what cannot leave a thread, such as iceoryx2 ports); `poll` returns `None`
    /// while there is nothing to show yet (the line appears at its first `Some`). `None`
    /// when stdout is not a terminal, and then nothing is built or polled.
    pub fn start<M, P>(label: &str, expected: u64, unit: &str, make: M) -> Option<Self>
    where
        M: FnOnce() -> P + Send + 'static,
        P: FnMut() -> Option<Status>,
    {
        if !std::io::stdout().is_terminal() {
            return None;
        }
        Self::drawn_on(ProgressDrawTarget::stdout(), label, expected, unit, make)
    }

    fn drawn_on<M, P>(
        target: ProgressDrawTarget,
        label: &str,
        expected: u64,
        unit: &str,
        make: M,
    ) -> Option<Self>
    where
        M: FnOnce() -> P + Send + 'static,
        P: FnMut() -> Option<Status>,
    {
        let bar = ProgressBar::with_draw_target(Some(expected), ProgressDrawTarget::hidden());
        bar.set_style(
            ProgressStyle::with_template(&template(unit))
                .expect("a valid template")
                .progress_chars("█▌ "),
        );
        if !label.is_empty() {
            bar.set_prefix(format!("{label} "));
        }
        let stop = Arc::new(AtomicBool::new(false));
        let (b, flag) = (bar.clone(), stop.clone());
        let thread = std::thread::Builder::new()
            .name("progress".into())
            .spawn(move || {
                let mut poll = make();
                let mut target = Some(target);
                while !flag.load(Ordering::Relaxed) {
                    if let Some(s) = poll() {
                        if let Some(t) = target.take() {
                            b.set_draw_target(t);
                        }
                        b.set_position(s.done.min(expected));
                        b.set_message(s.message);
                    }
                    std::thread::sleep(TICK);
                }
                b.finish_and_clear();
            })
            .ok()?;
        Some(Self {
            bar,
            stop,
            thread: Some(thread),
        })
    }

    /// Print `text` above the line (the line is drawn again below it).
    pub fn println(&self, text: &str) {
        if self.bar.is_hidden() {
            println!("{text}");
        } else {
            self.bar.println(text);
        }
    }

    /// Clear the line and stop drawing.
    pub fn finish(mut self) {
        self.halt();
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Line {
    fn drop(&mut self) {
        self.halt();
    }
}

/// Print `text` above `line` when one is drawn, else as a plain line on stdout.
pub fn say(line: Option<&Line>, text: &str) {
    match line {
        Some(l) => l.println(text),
        None => println!("{text}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU64;

    #[test]
    fn the_message_of_a_stack() {
        assert_eq!(
            stack_message(4, 1, Some((1.0, 0.18))),
            "misses 4 · watchdog trips 1 · y 0.180 vs y_r 1.000"
        );
        assert_eq!(stack_message(0, 0, None), "misses 0 · watchdog trips 0");
    }

    #[test]
    fn the_line_follows_its_poll_and_caps_at_the_expected_count() {
        let polls = Arc::new(AtomicU64::new(0));
        let p = polls.clone();
        let poll = move || {
            move || {
                let n = p.fetch_add(1, Ordering::Relaxed);
                (n > 0).then(|| Status {
                    done: 7 * n,
                    message: format!("poll {n}"),
                })
            }
        };
        let line = Line::drawn_on(ProgressDrawTarget::hidden(), "run 1/2", 10, "ticks", poll)
            .expect("a thread");
        let t0 = std::time::Instant::now();
        while polls.load(Ordering::Relaxed) < 3 {
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "the line never polled"
            );
            std::thread::sleep(Duration::from_millis(10));
        }
        // Polled at least twice with `Some`: 14 and more, capped at 10.
        std::thread::sleep(TICK);
        assert_eq!(line.bar.position(), 10);
        assert_eq!(line.bar.prefix(), "run 1/2 ");
        assert!(line.bar.message().starts_with("poll "));
        line.finish();
        let after = polls.load(Ordering::Relaxed);
        std::thread::sleep(TICK * 2);
        assert_eq!(polls.load(Ordering::Relaxed), after, "polled after finish");
    }
}
