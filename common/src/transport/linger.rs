//! The shortest life of a publisher that others must hear: iceoryx2 attaches a subscriber
//! to a publisher lazily, on the subscriber's next receive, and the samples queued before
//! that attach are lost when the publisher goes first. A run that ends in its first ticks
//! (a lockstep run that diverges at k = 3 ends within a millisecond) can end before the
//! monitor woke up once; so the loop processes keep their publishers until
//! [`MIN_PUBLISHER_LIFE`] after their loop started. A run that lasted longer pays nothing.
//!
//! ```
//! use std::time::{Duration, Instant};
//! use hil_common::transport::{MIN_PUBLISHER_LIFE, linger_left};
//!
//! let start = Instant::now();
//! assert!(linger_left(start, start) == MIN_PUBLISHER_LIFE);
//! assert_eq!(linger_left(start, start + Duration::from_secs(1)), Duration::ZERO);
//! ```

use std::time::{Duration, Instant};

/// How long after its loop started a process keeps its publishers at the least: many
/// wake-ups of a loaded host (its longest stall measured ~10 ms; the monitor also drains
/// every 100 ms without an event).
pub const MIN_PUBLISHER_LIFE: Duration = Duration::from_millis(250);

/// What is left of [`MIN_PUBLISHER_LIFE`] at `now` for a loop that started at `start`.
pub fn linger_left(start: Instant, now: Instant) -> Duration {
    MIN_PUBLISHER_LIFE.saturating_sub(now.saturating_duration_since(start))
}

/// Sleep for what is left of [`MIN_PUBLISHER_LIFE`] since `start` (nothing after a run of
/// a quarter of a second or more).
pub fn linger_since(start: Instant) {
    std::thread::sleep(linger_left(start, Instant::now()));
}
