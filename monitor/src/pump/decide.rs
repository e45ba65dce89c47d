//! The pump's decisions as a small state machine, `(state, event, now_ns) -> action`
//! ([`Decider::step`]): no I/O and no clock inside. The loop ([`super::pump_loop`]) reads
//! the time, performs each [`Action`] on its edge and feeds back what came of it.
//!
//! One round: [`Event::Round`] (the stop flag) gives [`Action::Wait`], or [`Action::Drain`]
//! right after a stop; the loop waits, drains, records, flushes and reads the time once,
//! then [`Event::Recorded`] (what the recorder says) gives [`Action::End`], [`Action::Look`]
//! or [`Action::Next`]; after a look, [`Event::Looked`] (the edge's answer, at the same
//! time) gives [`Action::End`] or [`Action::Next`].
//!
//! Every time is an absolute reading of the loop's clock, ns; every interval is compared
//! as a [`Duration`].

use super::config::PumpConfig;
use crate::record::Record;
use crate::recorder::Recorder;
use crate::report::EndReason;
use std::time::Duration;

/// What the recorder says after a batch, and what the batch was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Progress {
    /// The `END_OF_RUN` sensor sample and its command were both recorded.
    pub run_complete: bool,
    /// The `END_OF_RUN` sensor sample was recorded.
    pub end_of_run: bool,
    /// Plant and controller both sent their final stats.
    pub peers_finished: bool,
    /// A process sent stats but not yet its final ones.
    pub stats_pending: bool,
    /// The batch held a sample the loop's processes published (anything but a setpoint).
    pub loop_sent: bool,
}

impl Progress {
    /// What `rec` says once it recorded `batch`.
    pub fn of(rec: &Recorder, batch: &[Record]) -> Self {
        Self {
            run_complete: rec.run_complete(),
            end_of_run: rec.end_of_run().is_some(),
            peers_finished: rec.peers_finished(),
            stats_pending: rec.stats_pending(),
            loop_sent: batch.iter().any(|r| r.sample.is_from_loop()),
        }
    }
}

/// What happened, fed to [`Decider::step`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Event {
    /// A round begins; `stopping`: the stop flag (SIGINT/SIGTERM) is raised.
    Round {
        /// The stop flag.
        stopping: bool,
    },
    /// The round's batch was drained and recorded.
    Recorded(Progress),
    /// The edge's answer to [`Action::Look`]: whether the loop's processes are there
    /// (`None`: it cannot tell).
    Looked(Option<bool>),
}

/// What the loop does next.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Sleep on the edge for at most this long, then drain and record.
    Wait(Duration),
    /// Drain and record at once, without sleeping (the round right after the stop).
    Drain,
    /// Ask the edge whether the loop's processes are there, then send [`Event::Looked`].
    Look,
    /// The round is over: begin the next one.
    Next,
    /// The run is over.
    End(EndReason),
}

/// The pump's state: when each end condition was first seen, and what is known of the
/// loop's processes. Times are readings of the loop's clock, ns.
#[derive(Debug, Clone)]
pub struct Decider {
    cfg: PumpConfig,
    /// The stop flag of the current round.
    stopping: bool,
    /// The first round that saw the stop flag.
    stopped_at: Option<u64>,
    /// The first round that saw `END_OF_RUN` without its command being complete.
    end_seen_at: Option<u64>,
    /// The first round that saw the run complete.
    complete_at: Option<u64>,
    /// The first round that saw both peers' final stats (without a complete run).
    peers_done_at: Option<u64>,
    /// The loop's processes were seen (or this monitor was resumed).
    loop_seen: bool,
    /// The first look that found the loop gone, since it was last seen.
    loop_gone_at: Option<u64>,
    /// The last look at the loop: a listing, or samples from it.
    looked_at: Option<u64>,
}

/// Time from `since_ns` to `now_ns` (zero if the clock reads earlier).
fn elapsed(now_ns: u64, since_ns: u64) -> Duration {
    Duration::from_nanos(now_ns.saturating_sub(since_ns))
}

impl Decider {
    /// The state before the first round.
    pub fn new(cfg: PumpConfig) -> Self {
        Self {
            cfg,
            stopping: false,
            stopped_at: None,
            end_seen_at: None,
            complete_at: None,
            peers_done_at: None,
            loop_seen: cfg.resumed,
            loop_gone_at: None,
            looked_at: None,
        }
    }

    /// Take `event`, which happened at `now_ns` (the loop's clock, ns), and say what to do.
    pub fn step(&mut self, event: Event, now_ns: u64) -> Action {
        match event {
            Event::Round { stopping } => self.round(stopping),
            Event::Recorded(p) => self.recorded(p, now_ns),
            Event::Looked(present) => self.looked(present, now_ns),
        }
    }

    /// Right after the stop, drain what is queued at once; then wait as usual: for at most
    /// [`PumpConfig::idle`] while nothing is pending, [`PumpConfig::poll`] otherwise.
    fn round(&mut self, stopping: bool) -> Action {
        self.stopping = stopping;
        if stopping && self.stopped_at.is_none() {
            Action::Drain
        } else if self.idle() {
            Action::Wait(self.cfg.idle)
        } else {
            Action::Wait(self.cfg.poll)
        }
    }

    /// Nothing has a deadline but the next look at the loop: no stop, no end of the run
    /// seen, the loop seen (by a look) and not found gone since.
    fn idle(&self) -> bool {
        !self.stopping
            && self.end_seen_at.is_none()
            && self.complete_at.is_none()
            && self.peers_done_at.is_none()
            && self.loop_gone_at.is_none()
            && self.loop_seen
            && self.looked_at.is_some()
    }

    fn recorded(&mut self, p: Progress, now: u64) -> Action {
        if self.stopping {
            // Wait for the final stats of every process that sent stats, `stop_grace` at most.
            let since = *self.stopped_at.get_or_insert(now);
            if !p.stats_pending || elapsed(now, since) >= self.cfg.stop_grace {
                return Action::End(EndReason::Signal);
            }
            return Action::Next;
        }
        if p.run_complete {
            // The processes send their final stats after the last tick: wait for them.
            let since = *self.complete_at.get_or_insert(now);
            if p.peers_finished || elapsed(now, since) >= self.cfg.grace {
                return Action::End(EndReason::EndOfRun);
            }
            return Action::Next;
        }
        if p.end_of_run && elapsed(now, *self.end_seen_at.get_or_insert(now)) >= self.cfg.grace {
            return Action::End(EndReason::EndOfRunWithoutCommand);
        }
        if p.peers_finished
            && elapsed(now, *self.peers_done_at.get_or_insert(now)) >= self.cfg.grace
        {
            return Action::End(EndReason::PeersFinished);
        }
        // Samples from the loop since the last look say it is there, so the nodes are
        // listed only once they stop (a listing reads the stack's node directory, some
        // fifty system calls). The first look is always a listing: a resumed monitor's
        // first samples are the services' history, which says nothing of who is alive.
        if self.looked_at.is_some() && p.loop_sent {
            self.looked_at = Some(now);
            self.seen();
        } else if self
            .looked_at
            .is_none_or(|t| elapsed(now, t) >= self.cfg.loop_look)
        {
            self.looked_at = Some(now);
            return Action::Look;
        }
        self.gone_long_enough(now)
    }

    fn looked(&mut self, present: Option<bool>, now: u64) -> Action {
        match present {
            Some(true) => self.seen(),
            Some(false) if self.loop_seen => {
                self.loop_gone_at.get_or_insert(now);
            }
            _ => {}
        }
        self.gone_long_enough(now)
    }

    fn seen(&mut self) {
        self.loop_seen = true;
        self.loop_gone_at = None;
    }

    /// The loop's processes have been gone for `loop_grace`: a restart by `hil run` takes
    /// less, so they are not coming back.
    fn gone_long_enough(&self, now: u64) -> Action {
        if self
            .loop_gone_at
            .is_some_and(|t| elapsed(now, t) >= self.cfg.loop_grace)
        {
            Action::End(EndReason::LoopGone)
        } else {
            Action::Next
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const MS: u64 = 1_000_000;

    fn cfg() -> PumpConfig {
        PumpConfig {
            poll: Duration::from_millis(100),
            grace: Duration::from_secs(1),
            stop_grace: Duration::from_millis(500),
            loop_grace: Duration::from_secs(10),
            loop_look: Duration::from_secs(1),
            idle: Duration::from_millis(100),
            resumed: false,
        }
    }

    /// One ordinary round at `now` with progress `p`; a look answered with `present`.
    fn round(d: &mut Decider, p: Progress, present: Option<bool>, now: u64) -> Action {
        assert_eq!(
            d.step(Event::Round { stopping: false }, now),
            Action::Wait(cfg().poll)
        );
        match d.step(Event::Recorded(p), now) {
            Action::Look => d.step(Event::Looked(present), now),
            other => other,
        }
    }

    #[test]
    fn it_sleeps_long_only_while_nothing_is_pending() {
        let cfg = PumpConfig {
            idle: Duration::from_secs(1),
            ..cfg()
        };
        let mut d = Decider::new(cfg);
        let wait = |d: &mut Decider, stopping| d.step(Event::Round { stopping }, 0);
        let sent = Progress {
            loop_sent: true,
            stats_pending: true,
            ..Default::default()
        };
        assert_eq!(
            wait(&mut d, false),
            Action::Wait(cfg.poll),
            "loop not seen yet"
        );
        assert_eq!(d.step(Event::Recorded(sent), 0), Action::Look);
        assert_eq!(d.step(Event::Looked(Some(true)), 0), Action::Next);
        assert_eq!(wait(&mut d, false), Action::Wait(cfg.idle), "samples flow");
        assert_eq!(d.step(Event::Recorded(sent), 100 * MS), Action::Next);
        assert_eq!(wait(&mut d, false), Action::Wait(cfg.idle));
        // Silent for a look interval, then found gone: the loop grace runs on the poll.
        let silent = Progress::default();
        assert_eq!(d.step(Event::Recorded(silent), 1100 * MS), Action::Look);
        assert_eq!(d.step(Event::Looked(Some(false)), 1100 * MS), Action::Next);
        assert_eq!(wait(&mut d, false), Action::Wait(cfg.poll), "loop gone");
        assert_eq!(d.step(Event::Recorded(sent), 1200 * MS), Action::Next);
        assert_eq!(wait(&mut d, false), Action::Wait(cfg.idle), "back");
        // The end of the run, and a stop, have deadlines.
        let eor = Progress {
            end_of_run: true,
            ..sent
        };
        assert_eq!(d.step(Event::Recorded(eor), 1300 * MS), Action::Next);
        assert_eq!(
            wait(&mut d, false),
            Action::Wait(cfg.poll),
            "end of run seen"
        );
        let mut d = Decider::new(cfg);
        assert_eq!(wait(&mut d, false), Action::Wait(cfg.poll));
        assert_eq!(d.step(Event::Recorded(sent), 0), Action::Look);
        assert_eq!(d.step(Event::Looked(Some(true)), 0), Action::Next);
        assert_eq!(wait(&mut d, true), Action::Drain, "the stop");
        assert_eq!(d.step(Event::Recorded(sent), 0), Action::Next);
        assert_eq!(wait(&mut d, true), Action::Wait(cfg.poll), "stopping");
    }

    #[test]
    fn the_end_of_run_with_its_command_waits_for_the_final_stats_at_most_the_grace() {
        let complete = Progress {
            run_complete: true,
            end_of_run: true,
            stats_pending: true,
            loop_sent: true,
            ..Default::default()
        };
        let mut d = Decider::new(cfg());
        assert_eq!(round(&mut d, complete, None, 0), Action::Next);
        assert_eq!(round(&mut d, complete, None, 999 * MS), Action::Next);
        assert_eq!(
            round(&mut d, complete, None, 1000 * MS),
            Action::End(EndReason::EndOfRun)
        );
        // With both final stats in, at once.
        let mut d = Decider::new(cfg());
        let done = Progress {
            peers_finished: true,
            stats_pending: false,
            ..complete
        };
        assert_eq!(
            round(&mut d, done, None, 0),
            Action::End(EndReason::EndOfRun)
        );
    }

    #[test]
    fn end_of_run_without_its_command_and_finished_peers_end_after_the_grace() {
        let eor = Progress {
            end_of_run: true,
            ..Default::default()
        };
        let mut d = Decider::new(cfg());
        assert_eq!(round(&mut d, eor, None, 5 * MS), Action::Next);
        assert_eq!(
            round(&mut d, eor, None, 1005 * MS),
            Action::End(EndReason::EndOfRunWithoutCommand)
        );
        let peers = Progress {
            peers_finished: true,
            ..Default::default()
        };
        let mut d = Decider::new(cfg());
        assert_eq!(round(&mut d, peers, None, 0), Action::Next);
        assert_eq!(
            round(&mut d, peers, None, 1000 * MS),
            Action::End(EndReason::PeersFinished)
        );
    }

    #[test]
    fn a_stop_drains_at_once_then_waits_for_pending_stats_at_most_the_stop_grace() {
        let pending = Progress {
            stats_pending: true,
            ..Default::default()
        };
        let mut d = Decider::new(cfg());
        assert_eq!(d.step(Event::Round { stopping: true }, 0), Action::Drain);
        assert_eq!(d.step(Event::Recorded(pending), 0), Action::Next);
        assert_eq!(
            d.step(Event::Round { stopping: true }, 0),
            Action::Wait(cfg().poll),
            "only the first round after the stop skips the wait"
        );
        assert_eq!(d.step(Event::Recorded(pending), 499 * MS), Action::Next);
        assert_eq!(
            d.step(Event::Round { stopping: true }, 0),
            Action::Wait(cfg().poll)
        );
        assert_eq!(
            d.step(Event::Recorded(pending), 500 * MS),
            Action::End(EndReason::Signal)
        );
        // Nothing pending: at once, whatever else the recorder says.
        let mut d = Decider::new(cfg());
        d.step(Event::Round { stopping: true }, 0);
        let eor = Progress {
            end_of_run: true,
            ..Default::default()
        };
        assert_eq!(
            d.step(Event::Recorded(eor), 0),
            Action::End(EndReason::Signal)
        );
    }

    #[test]
    fn the_loop_is_listed_first_then_only_once_it_stops_sending() {
        let sending = Progress {
            loop_sent: true,
            ..Default::default()
        };
        let mut d = Decider::new(cfg());
        d.step(Event::Round { stopping: false }, 0);
        assert_eq!(
            d.step(Event::Recorded(sending), 0),
            Action::Look,
            "the first look is a listing"
        );
        assert_eq!(d.step(Event::Looked(Some(true)), 0), Action::Next);
        for t in 1..50 {
            d.step(Event::Round { stopping: false }, t * 100 * MS);
            assert_eq!(
                d.step(Event::Recorded(sending), t * 100 * MS),
                Action::Next,
                "samples say the loop is there"
            );
        }
        // Silence: a listing a look interval after the last samples.
        let quiet = Progress::default();
        d.step(Event::Round { stopping: false }, 0);
        assert_eq!(d.step(Event::Recorded(quiet), 5_800 * MS), Action::Next);
        d.step(Event::Round { stopping: false }, 0);
        assert_eq!(d.step(Event::Recorded(quiet), 5_900 * MS), Action::Look);
    }

    #[test]
    fn a_loop_gone_ends_the_run_after_the_loop_grace_unless_it_comes_back() {
        let quiet = Progress::default();
        let mut d = Decider::new(cfg());
        assert_eq!(round(&mut d, quiet, Some(true), 0), Action::Next);
        // Gone at 1 s, back at 9 s (a restart): tolerated.
        assert_eq!(round(&mut d, quiet, Some(false), 1000 * MS), Action::Next);
        assert_eq!(round(&mut d, quiet, Some(true), 9000 * MS), Action::Next);
        // Gone again at 10 s: the grace counts from there.
        assert_eq!(round(&mut d, quiet, Some(false), 10_000 * MS), Action::Next);
        assert_eq!(round(&mut d, quiet, None, 19_000 * MS), Action::Next);
        assert_eq!(
            round(&mut d, quiet, Some(false), 20_000 * MS),
            Action::End(EndReason::LoopGone)
        );
    }

    #[test]
    fn a_loop_never_seen_is_not_gone_unless_the_monitor_was_resumed() {
        let quiet = Progress::default();
        let mut d = Decider::new(cfg());
        for t in 0..100 {
            assert_eq!(
                round(&mut d, quiet, Some(false), t * 1000 * MS),
                Action::Next
            );
        }
        let mut d = Decider::new(cfg().resumed(true));
        assert_eq!(round(&mut d, quiet, Some(false), 0), Action::Next);
        assert_eq!(
            round(&mut d, quiet, Some(false), 10_000 * MS),
            Action::End(EndReason::LoopGone)
        );
    }
}
