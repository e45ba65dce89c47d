//! The pump's timing: poll, the graces after the end, after a stop and after the loop is
//! gone, and how often the loop's presence is looked at.

use std::time::Duration;

/// Longest [`PumpConfig::stop_grace`]: half of `hil run`'s 3 s between forwarding a stop
/// and killing what still runs, so that the monitor writes its files in time.
pub const MAX_STOP_GRACE: Duration = Duration::from_millis(1500);

/// Default [`PumpConfig::loop_grace`]: `hil run` restarts a process within a second or two
/// (its back-off doubles from 0.1 s), and ends a run 30 s after its first process finished.
pub const LOOP_GRACE: Duration = Duration::from_secs(10);

/// Timing of the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PumpConfig {
    /// Longest sleep between two looks at the stop flag; also the longest time between two
    /// batches, and so between two flushes of the record files while samples come.
    pub poll: Duration,
    /// How long to wait for the last command after `END_OF_RUN` (or for stragglers after
    /// both peers finished).
    pub grace: Duration,
    /// After the stop flag, how long to wait for the final stats of the processes that sent
    /// stats: shorter than `hil run`'s 3 s between its stop request and its SIGKILL.
    pub stop_grace: Duration,
    /// How long the loop's processes must stay gone before the monitor ends: longer than a
    /// restart of plant and controller by `hil run` takes.
    pub loop_grace: Duration,
    /// How often to ask the source whether the loop is there (it lists the stack's nodes).
    pub loop_look: Duration,
    /// Longest sleep while nothing is pending: no stop, no end of the run seen, the loop seen
    /// and not missed. The loop's samples wake the monitor and a stop request ends the sleep
    /// at once (the shutdown flag's pipe), so only the look at a loop that went silent needs
    /// a bound: [`Self::loop_look`] by default. (At 0.3 s, a [`Self::poll`] of 100 ms here
    /// cost three wake-ups per tick for nothing.)
    pub idle: Duration,
    /// This monitor was restarted mid-run (`--resume`): a loop already gone when it starts
    /// counts as gone (a fresh monitor starts before the loop and waits for it).
    pub resumed: bool,
}

impl PumpConfig {
    /// Poll 100 ms; grace 3 periods, at least 1 s (`period` is `None` in lockstep); stop
    /// grace the grace, at most [`MAX_STOP_GRACE`]; loop grace [`LOOP_GRACE`] or the grace
    /// if that is longer; a look at the loop and the idle sleep every second.
    pub fn for_period(period: Option<Duration>) -> Self {
        let grace = period.map_or(Duration::from_secs(1), |p| {
            (p * 3).max(Duration::from_secs(1))
        });
        Self {
            poll: Duration::from_millis(100),
            grace,
            stop_grace: grace.min(MAX_STOP_GRACE),
            loop_grace: grace.max(LOOP_GRACE),
            loop_look: Duration::from_secs(1),
            idle: Duration::from_secs(1),
            resumed: false,
        }
    }

    /// The same, for a monitor restarted mid-run (see [`PumpConfig::resumed`]).
    pub fn resumed(self, resumed: bool) -> Self {
        Self { resumed, ..self }
    }
}
