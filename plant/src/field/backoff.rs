//! Exponential reconnect backoff: after a failure, wait `initial`, then twice as long after
//! each further failure, at most `max`; a success resets it.

use std::time::{Duration, Instant};

/// When the next connection attempt is allowed.
#[derive(Debug, Clone)]
pub struct Backoff {
    initial: Duration,
    max: Duration,
    next_delay: Duration,
    not_before: Option<Instant>,
}

impl Backoff {
    /// Waits starting at `initial`, doubling up to `max` (`max` is raised to `initial`).
    pub fn new(initial: Duration, max: Duration) -> Self {
        Self {
            initial,
            max: max.max(initial),
            next_delay: initial,
            not_before: None,
        }
    }

    /// `Ok` if an attempt may start at `now`, else how long is left to wait.
    pub fn ready(&self, now: Instant) -> Result<(), Duration> {
        match self.not_before {
            Some(t) if now < t => Err(t - now),
            _ => Ok(()),
        }
    }

    /// An attempt (or the link) failed at `now`: the next one waits the current delay, and
    /// the delay after it doubles. Returns the wait.
    pub fn failed(&mut self, now: Instant) -> Duration {
        let wait = self.next_delay;
        self.not_before = Some(now + wait);
        self.next_delay = (self.next_delay * 2).min(self.max);
        wait
    }

    /// The connection is up: the next failure waits `initial` again.
    pub fn succeeded(&mut self) {
        self.next_delay = self.initial;
        self.not_before = None;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waits_double_up_to_the_maximum_and_reset_on_success() {
        let ms = Duration::from_millis;
        let mut b = Backoff::new(ms(50), ms(300));
        let t0 = Instant::now();
        assert_eq!(b.ready(t0), Ok(()));
        let waits: Vec<Duration> = (0..5).map(|_| b.failed(t0)).collect();
        assert_eq!(waits, [ms(50), ms(100), ms(200), ms(300), ms(300)]);
        assert_eq!(b.ready(t0 + ms(100)), Err(ms(200)));
        assert_eq!(b.ready(t0 + ms(300)), Ok(()));
        b.succeeded();
        assert_eq!(b.ready(t0), Ok(()));
        assert_eq!(b.failed(t0), ms(50));
    }
}
