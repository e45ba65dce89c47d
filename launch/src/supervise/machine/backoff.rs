//! The restarts of one process: how many were made, the wait before the next one (the
//! first wait doubled after each restart) and when the pending one is due.

use super::secs_to_ns;

/// Restarts of one process over a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Restarts {
    /// Restarts allowed over the run.
    pub max: u32,
    /// Wait before the first restart, s; doubled after each further one.
    pub backoff_s: f64,
    /// Restarts made so far.
    pub made: u32,
    /// When the pending restart is due, ns on the supervisor's clock (`None`: none pending).
    pub due_ns: Option<u64>,
}

impl Restarts {
    /// No restart made yet, at most `max`, the first after `backoff_s` seconds.
    pub fn new(max: u32, backoff_s: f64) -> Self {
        Self {
            max,
            backoff_s,
            made: 0,
            due_ns: None,
        }
    }

    /// Every allowed restart was made.
    pub fn exhausted(&self) -> bool {
        self.made >= self.max
    }

    /// A restart is pending.
    pub fn pending(&self) -> bool {
        self.due_ns.is_some()
    }

    /// The wait before the next restart, s: `backoff_s · 2^made` (the exponent capped at 16).
    pub fn wait_s(&self) -> f64 {
        self.backoff_s * f64::from(1u32 << self.made.min(16))
    }

    /// Schedule the next restart [`Self::wait_s`] after `now_ns`; returns the wait, s.
    pub fn schedule(&mut self, now_ns: u64) -> f64 {
        let wait = self.wait_s();
        self.due_ns = Some(now_ns + secs_to_ns(wait));
        wait
    }

    /// Whether the pending restart is due at `now_ns`; if so it counts as made.
    pub fn take_due(&mut self, now_ns: u64) -> bool {
        if self.due_ns.is_some_and(|t| now_ns >= t) {
            self.made += 1;
            self.due_ns = None;
            true
        } else {
            false
        }
    }

    /// Drop the pending restart; returns whether there was one.
    pub fn cancel(&mut self) -> bool {
        self.due_ns.take().is_some()
    }
}
