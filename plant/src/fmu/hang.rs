//! The plant's guard against an FMU that never returns from DoStep: a thread that ends the
//! plant process when one tick's steps have not returned within `plant.fmu.step_timeout_s`.
//!
//! An FMU's code runs in the plant's own thread, so nothing can interrupt a DoStep that
//! hangs; without this guard a lockstep run (and `hil simulate`) would wait forever. The
//! guard prints one line that names the tick, the timeout and the FMU's last message (the
//! line `hil run` quotes as the plant's last words), then aborts the process (SIGABRT):
//! the monitor sees the loop gone and writes the report of the ticks before. Only time the
//! guard's thread saw passing counts (at most two polls per look), so a plant stopped by
//! SIGSTOP or starved by a stalling host in the middle of a DoStep is not taken for hung.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use super::log::LogSink;

/// Shared between the plant's thread and the guard.
#[derive(Debug)]
struct State {
    /// The tick being stepped plus one, 0 when idle: the plant's thread only stores it (no
    /// clock read on the tick's path); the guard times how long one value stays.
    stepping: AtomicU64,
    stop: AtomicBool,
}

/// The guard (its thread ends when this is dropped).
#[derive(Debug)]
pub struct HangGuard {
    state: Arc<State>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl HangGuard {
    /// Start the guard: a tick whose steps take longer than `timeout` (give or take a
    /// tenth of it, the guard's poll) ends the process.
    pub fn start(timeout: Duration, log: Arc<LogSink>) -> Self {
        let state = Arc::new(State {
            stepping: AtomicU64::new(0),
            stop: AtomicBool::new(false),
        });
        let s = state.clone();
        let poll = (timeout / 10).clamp(Duration::from_millis(1), Duration::from_millis(100));
        let thread = std::thread::Builder::new()
            .name("fmu-hang-guard".into())
            .spawn(move || {
                // (the tick seen stepping, how long it has been seen so, when last looked)
                let mut seen: Option<(u64, Duration, Instant)> = None;
                while !s.stop.load(Ordering::Relaxed) {
                    std::thread::park_timeout(poll);
                    let g = s.stepping.load(Ordering::Relaxed);
                    if g == 0 {
                        seen = None;
                        continue;
                    }
                    let now = Instant::now();
                    let stuck = match seen {
                        // Only time the guard itself saw passing counts, at most two polls
                        // a look: a process stopped (SIGSTOP, a debugger) or starved by a
                        // stalling host is not an FMU that hangs.
                        Some((sg, stuck, last)) if sg == g => {
                            stuck + now.duration_since(last).min(2 * poll)
                        }
                        _ => Duration::ZERO,
                    };
                    seen = Some((g, stuck, now));
                    if stuck > timeout {
                        let last = log
                            .last()
                            .map(|l| format!("; the FMU's last message: {l}"))
                            .unwrap_or_else(|| "; the FMU logged nothing".into());
                        eprintln!(
                            "hil-plant: fmu [hil] Fatal: the DoStep calls of tick {} have not returned within {:.1} s (plant.fmu.step_timeout_s): ending the plant{last}",
                            g - 1,
                            timeout.as_secs_f64()
                        );
                        std::process::abort();
                    }
                }
            })
            .expect("the hang guard's thread starts");
        Self {
            state,
            thread: Some(thread),
        }
    }

    /// The steps of tick `k` begin.
    pub fn enter(&self, k: u64) {
        self.state.stepping.store(k + 1, Ordering::Relaxed);
    }

    /// The steps returned.
    pub fn leave(&self) {
        self.state.stepping.store(0, Ordering::Relaxed);
    }
}

impl Drop for HangGuard {
    fn drop(&mut self) {
        self.state.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            t.thread().unpark();
            let _ = t.join();
        }
    }
}
