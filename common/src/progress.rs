//! One live progress line on a terminal (indicatif) for long work: `hil run`, `hil soak`,
//! `hil identify --live` and the long `hil bench` subcommands. It shows the units done
//! against those expected (ticks, round trips), the time elapsed and left, and a message
//! (misses and watchdog trips so far, the last y against y_r, ...). Nothing is drawn when
//! stdout is not a terminal: a pipe or CI sees only the command's usual lines.
//!
//! The line is redrawn by its own thread every [`TICK`] from a `poll` closure, so the work
//! it follows only stores counters (a relaxed atomic, a file it writes anyway) and never
//! waits for the terminal. It ends cleared ([`Line::finish`]) or drawn one last time with
//! the work's final figures and left on the terminal ([`Line::finish_at`]: `hil run`'s
//! line ends showing what its summary line says).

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

/// A running progress line; [`Line::finish`] (or drop) clears it, [`Line::finish_at`] leaves
/// its last state drawn.
pub struct Line {
    expected: u64,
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
            })
            .ok()?;
        Some(Self {
            expected,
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
        self.bar.finish_and_clear();
    }

    /// Stop drawing, and leave the line on the terminal drawn once more with `last` (the
    /// final figures of the work). A line that never appeared (no `Some` from its poll yet)
    /// stays hidden.
    pub fn finish_at(mut self, last: Status) {
        self.halt();
        if self.bar.is_hidden() {
            self.bar.finish_and_clear();
        } else {
            self.bar.set_position(last.done.min(self.expected));
            self.bar.set_message(last.message);
            self.bar.abandon();
        }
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
        // Not finished by `finish` or `finish_at` (which took the thread): clear it.
        if self.thread.is_some() {
            self.halt();
            self.bar.finish_and_clear();
        }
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

    /// A terminal that keeps what is drawn on it, line by line.
    #[derive(Debug, Clone, Default)]
    struct Screen(Arc<std::sync::Mutex<Vec<String>>>);

    impl indicatif::TermLike for Screen {
        fn width(&self) -> u16 {
            160
        }
        fn move_cursor_up(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_down(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_right(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn move_cursor_left(&self, _: usize) -> std::io::Result<()> {
            Ok(())
        }
        fn write_line(&self, s: &str) -> std::io::Result<()> {
            self.write_str(s)
        }
        fn write_str(&self, s: &str) -> std::io::Result<()> {
            if !s.is_empty() {
                self.0.lock().unwrap().push(s.to_string());
            }
            Ok(())
        }
        fn clear_line(&self) -> std::io::Result<()> {
            self.0.lock().unwrap().push("<clear>".into());
            Ok(())
        }
        fn flush(&self) -> std::io::Result<()> {
            Ok(())
        }
    }

    #[test]
    fn a_line_finished_at_its_last_state_stays_drawn_with_it() {
        let screen = Screen::default();
        let target = ProgressDrawTarget::term_like(Box::new(screen.clone()));
        let poll = || {
            || {
                Some(Status {
                    done: 3,
                    message: "misses 0 · watchdog trips 0".into(),
                })
            }
        };
        let line = Line::drawn_on(target, "", 700, "ticks", poll).expect("a thread");
        let t0 = std::time::Instant::now();
        while !screen
            .0
            .lock()
            .unwrap()
            .iter()
            .any(|l| l.contains("3/700 ticks"))
        {
            assert!(t0.elapsed() < Duration::from_secs(10), "never drawn");
            std::thread::sleep(Duration::from_millis(10));
        }
        line.finish_at(Status {
            done: 698,
            message: "lost 2 · misses 3 (1 plant late, 2 command late)".into(),
        });
        let drawn = screen.0.lock().unwrap().clone();
        // The last text drawn (a redraw pads the rest of the line with spaces).
        let at = drawn
            .iter()
            .rposition(|l| !l.trim().is_empty() && l != "<clear>")
            .expect("drawn");
        let last = &drawn[at];
        assert!(
            !drawn[at..].iter().any(|l| l == "<clear>"),
            "cleared after its last state: {drawn:?}"
        );
        assert!(
            last.contains("698/700 ticks")
                && last.ends_with("lost 2 · misses 3 (1 plant late, 2 command late)"),
            "{drawn:?}"
        );
        // A line that never appeared stays hidden.
        let never = Screen::default();
        let target = ProgressDrawTarget::term_like(Box::new(never.clone()));
        let line = Line::drawn_on(target, "", 10, "ticks", || || None).expect("a thread");
        line.finish_at(Status {
            done: 10,
            message: "done".into(),
        });
        assert!(
            !never.0.lock().unwrap().iter().any(|l| l.contains("ticks")),
            "{:?}",
            never.0.lock().unwrap()
        );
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
