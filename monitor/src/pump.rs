//! The monitor's loop, independent of the transport: wait, drain, record, decide to stop.
//!
//! A [`SampleSource`] is whatever delivers the stack's samples (the iceoryx2 subscription in
//! the process, a scripted sequence in tests). The loop only ever reads: it never publishes
//! or notifies, so it cannot slow the control loop down.
//!
//! It stops
//! - when the `END_OF_RUN` sensor sample and its command have both been recorded, and plant
//!   and controller have sent their final stats (waited for at most `grace`: a short run,
//!   lockstep in particular, may end before their first periodic stats, and the final ones
//!   carry what the report needs, e.g. their real-time settings);
//! - `grace` after `END_OF_RUN` if its command never comes;
//! - `grace` after both plant and controller sent their final stats (a run stopped
//!   without `END_OF_RUN`);
//! - `loop_grace` after the loop's processes (plant, controller, the bridge on a host of
//!   several) are gone, once they were seen or when this monitor was restarted mid-run: a monitor
//!   restarted as the run ended subscribes after their last samples and would otherwise
//!   wait for an end it can no longer see;
//! - when the stop flag is set (SIGINT/SIGTERM), after recording what is already queued
//!   and the final stats of every process that sent stats (waited for at most
//!   `stop_grace`): a Ctrl-C reaches plant and controller too, and their final stats,
//!   sent after their last tick, carry the run's last counts (the deadline misses by
//!   cause among them), which their periodic stats of up to a second before do not;
//! - when the source fails.
//!
//! A failed output file does not stop it: the session gives the file up and records on in
//! memory ([`crate::output`]).

use crate::record::Record;
use crate::report::EndReason;
use crate::session::Session;
use std::time::{Duration, Instant};

/// Where the samples come from.
pub trait SampleSource {
    /// Why the source failed.
    type Error: std::fmt::Display;

    /// Sleep until samples may be available, at most `timeout`.
    fn wait(&mut self, timeout: Duration) -> Result<(), Self::Error>;

    /// Append every sample received so far to `out`, each with its receive time.
    fn drain(&mut self, out: &mut Vec<Record>) -> Result<(), Self::Error>;

    /// Whether the processes that publish the loop's samples are there: `Some(false)` once
    /// they are all gone, `None` when the source cannot tell (the default, for scripted
    /// sources). Asked at most once per [`PumpConfig::loop_look`].
    fn loop_present(&mut self) -> Option<bool> {
        None
    }
}

/// Longest [`PumpConfig::stop_grace`]: half of `hil run`'s 3 s between forwarding a stop
/// and killing what still runs, so that the monitor writes its files in time.
pub const MAX_STOP_GRACE: Duration = Duration::from_millis(1500);

/// Default [`PumpConfig::loop_grace`]: `hil run` restarts a process within a second or two
/// (its back-off doubles from 0.1 s), and ends a run 30 s after its first process finished.
pub const LOOP_GRACE: Duration = Duration::from_secs(10);

/// Timing of the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PumpConfig {
    /// Longest sleep between two looks at the stop flag.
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
    /// This monitor was restarted mid-run (`--resume`): a loop already gone when it starts
    /// counts as gone (a fresh monitor starts before the loop and waits for it).
    pub resumed: bool,
}

impl PumpConfig {
    /// Poll 100 ms; grace 3 periods, at least 1 s (`period` is `None` in lockstep); stop
    /// grace the grace, at most [`MAX_STOP_GRACE`]; loop grace [`LOOP_GRACE`] or the grace
    /// if that is longer.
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
            resumed: false,
        }
    }

    /// The same, for a monitor restarted mid-run (see [`PumpConfig::resumed`]).
    pub fn resumed(self, resumed: bool) -> Self {
        Self { resumed, ..self }
    }
}

/// How the loop ended: the reason and, for a failure, what failed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PumpEnd {
    /// Why.
    pub reason: EndReason,
    /// The failure, if any.
    pub error: Option<String>,
}

impl PumpEnd {
    fn ok(reason: EndReason) -> Self {
        Self {
            reason,
            error: None,
        }
    }
}

/// Record from `src` into `session` until the run is over (see the module doc); `stop`
/// tells whether SIGINT/SIGTERM arrived.
pub fn pump<S: SampleSource>(
    src: &mut S,
    session: &mut Session,
    stop: &dyn Fn() -> bool,
    cfg: &PumpConfig,
) -> PumpEnd {
    let mut buf = Vec::with_capacity(256);
    let mut end_seen_at: Option<Instant> = None;
    let mut complete_at: Option<Instant> = None;
    let mut peers_done_at: Option<Instant> = None;
    let mut loop_seen = cfg.resumed;
    let mut loop_gone_at: Option<Instant> = None;
    let mut looked_at: Option<Instant> = None;
    let mut stopped_at: Option<Instant> = None;
    loop {
        let stopping = stop();
        // Right after the stop, drain what is queued at once; then wait as usual.
        if (!stopping || stopped_at.is_some())
            && let Err(e) = src.wait(cfg.poll)
        {
            return transport_failed(e);
        }
        buf.clear();
        if let Err(e) = src.drain(&mut buf) {
            return transport_failed(e);
        }
        record_all(session, &buf);
        if stopping {
            let now = Instant::now();
            let since = *stopped_at.get_or_insert(now);
            if !session.recorder().stats_pending() || now - since >= cfg.stop_grace {
                return PumpEnd::ok(EndReason::Signal);
            }
            continue;
        }

        let rec = session.recorder();
        let now = Instant::now();
        if rec.run_complete() {
            // The processes send their final stats after the last tick: wait for them.
            if rec.peers_finished() || now - *complete_at.get_or_insert(now) >= cfg.grace {
                return PumpEnd::ok(EndReason::EndOfRun);
            }
            continue;
        }
        if rec.end_of_run().is_some() && now - *end_seen_at.get_or_insert(now) >= cfg.grace {
            return PumpEnd::ok(EndReason::EndOfRunWithoutCommand);
        }
        if rec.peers_finished() && now - *peers_done_at.get_or_insert(now) >= cfg.grace {
            return PumpEnd::ok(EndReason::PeersFinished);
        }
        // Samples from the loop since the last look say it is there, so the nodes are
        // listed only once they stop (a listing reads the stack's node directory, some
        // fifty system calls). The first look is always a listing: a resumed monitor's
        // first samples are the services' history, which says nothing of who is alive.
        if looked_at.is_some() && buf.iter().any(|r| r.sample.is_from_loop()) {
            looked_at = Some(now);
            loop_seen = true;
            loop_gone_at = None;
        } else if looked_at.is_none_or(|t| now - t >= cfg.loop_look) {
            looked_at = Some(now);
            match src.loop_present() {
                Some(true) => {
                    loop_seen = true;
                    loop_gone_at = None;
                }
                Some(false) if loop_seen => {
                    loop_gone_at.get_or_insert(now);
                }
                _ => {}
            }
        }
        if loop_gone_at.is_some_and(|t| now - t >= cfg.loop_grace) {
            return PumpEnd::ok(EndReason::LoopGone);
        }
    }
}

fn record_all(session: &mut Session, buf: &[Record]) {
    if buf.is_empty() {
        return;
    }
    for r in buf {
        session.record(r);
    }
    session.flush();
}

fn transport_failed(e: impl std::fmt::Display) -> PumpEnd {
    PumpEnd {
        reason: EndReason::TransportError,
        error: Some(e.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::record::{Sample, read_file};
    use crate::recorder::RecorderConfig;
    use crate::recorder::tests::{command, sensor};
    use crate::report::{PhiParams, RunMeta, TimeMode};
    use crate::session::files;
    use hil_common::samples::{Stats, sensor_flags, stats_source};
    use std::collections::VecDeque;
    use std::path::PathBuf;
    use std::sync::atomic::{AtomicBool, Ordering};

    fn never() -> bool {
        false
    }

    /// Delivers one scripted batch per wait; optionally raises the stop flag after a batch.
    struct Script {
        batches: VecDeque<Vec<Sample>>,
        t: u64,
        waits: usize,
        fail_after: Option<usize>,
        /// What `loop_present` answers, look by look; the last answer repeats.
        present: VecDeque<Option<bool>>,
        /// How often `loop_present` was asked.
        looks: usize,
    }

    impl Script {
        fn new(batches: Vec<Vec<Sample>>) -> Self {
            Self {
                batches: batches.into(),
                t: 0,
                waits: 0,
                fail_after: None,
                present: VecDeque::from([None]),
                looks: 0,
            }
        }
    }

    impl SampleSource for Script {
        type Error = String;
        fn wait(&mut self, timeout: Duration) -> Result<(), String> {
            self.waits += 1;
            if self.fail_after.is_some_and(|n| self.waits > n) {
                return Err("subscriber gone".into());
            }
            if self.batches.is_empty() {
                std::thread::sleep(timeout);
            }
            Ok(())
        }
        fn drain(&mut self, out: &mut Vec<Record>) -> Result<(), String> {
            if let Some(b) = self.batches.pop_front() {
                for sample in b {
                    self.t += 1;
                    out.push(Record {
                        t_recv_ns: self.t,
                        sample,
                    });
                }
            }
            Ok(())
        }
        fn loop_present(&mut self) -> Option<bool> {
            self.looks += 1;
            if self.present.len() > 1 {
                self.present.pop_front().flatten()
            } else {
                self.present[0]
            }
        }
    }

    fn dir(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("hil-monitor-pump-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn session(d: &std::path::Path, n: u64) -> Session {
        let meta = RunMeta {
            scenario: "synthetic".into(),
            stack: "test".into(),
            plant_kind: "cstr".into(),
            min_good_fraction: 0.5,
            law: "gpc".into(),
            time_mode: TimeMode::Scaled(100.0),
            ts_s: 0.3,
            expected_samples: n,
            phi: PhiParams {
                lambda: 1.0,
                ny: 3,
                d: 1,
            },
            monitor_rt: None,
        };
        let phi = meta.phi;
        Session::create(d, meta, RecorderConfig::new(0.3, phi)).unwrap()
    }

    /// Ticks 0..n, one batch per tick (sensor then command); the last one is END_OF_RUN.
    fn run_batches(n: u64, answer_last: bool) -> Vec<Vec<Sample>> {
        (0..n)
            .map(|k| {
                let mut s = sensor(k, k, 20_000, 0);
                if k + 1 == n {
                    s.flags |= sensor_flags::END_OF_RUN;
                }
                let mut b = vec![Sample::Sensor(s)];
                if k + 1 < n || answer_last {
                    b.push(Sample::Command(command(&s, k, 40_000)));
                }
                b
            })
            .collect()
    }

    fn fast() -> PumpConfig {
        PumpConfig {
            poll: Duration::from_millis(5),
            grace: Duration::from_millis(30),
            stop_grace: Duration::from_millis(30),
            loop_grace: Duration::from_millis(40),
            loop_look: Duration::from_millis(5),
            resumed: false,
        }
    }

    #[test]
    fn stops_after_end_of_run_and_its_command_and_writes_every_file() {
        let d = dir("eor");
        let mut s = session(&d, 20);
        let mut batches = run_batches(20, true);
        // Both peers' final stats come with the last tick ...
        for source in [stats_source::PLANT, stats_source::CONTROLLER] {
            batches[19].push(Sample::Stats(Stats {
                source,
                final_sample: 1,
                ..Default::default()
            }));
        }
        let mut src = Script::new(batches);
        // ... so something queued after the end is not waited for.
        src.batches.push_back(vec![]);
        let end = pump(&mut src, &mut s, &never, &fast());
        assert_eq!(end, PumpEnd::ok(EndReason::EndOfRun));
        assert_eq!(src.waits, 20);
        let report = s.finish(end.reason, end.error);
        assert_eq!(report.samples, 20);

        let csv = std::fs::read_to_string(d.join(files::TRAJECTORY_CSV)).unwrap();
        let rows = hil_common::trajectory::read_csv(&csv).unwrap();
        assert_eq!(rows.len(), 20);
        assert!(rows.windows(2).all(|w| w[0].t < w[1].t));
        let recs = read_file(&d.join(files::SAMPLES_BIN)).unwrap();
        assert_eq!(recs.len(), 42);
        assert!(matches!(recs[0].sample, Sample::Sensor(_)));
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(files::REPORT_JSON)).unwrap())
                .unwrap();
        assert_eq!(json["samples"], 20);
        assert_eq!(json["end_reason"], "end-of-run");
        let p50 = json["latency"]["sensor_to_command_us"]["p50"]
            .as_f64()
            .unwrap();
        assert!((p50 - 40.0).abs() < 0.05, "{p50}");
        let md = std::fs::read_to_string(d.join(files::REPORT_MD)).unwrap();
        assert!(md.contains("| samples (complete rows) | 20 of 20 |"));
        for svg in [files::TRAJECTORY_SVG, files::LATENCY_SVG] {
            let text = std::fs::read_to_string(d.join(svg)).unwrap();
            assert!(text.contains("<svg") && text.contains("<polyline"), "{svg}");
        }
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn rows_are_on_disk_before_the_end() {
        let d = dir("live");
        let mut s = session(&d, 5);
        let mut src = Script::new(run_batches(5, true));
        src.batches.truncate(3);
        let stop = AtomicBool::new(false);
        // Three batches, then nothing: a run that was killed mid-way.
        let mut cfg = fast();
        cfg.grace = Duration::from_secs(60);
        for _ in 0..3 {
            src.wait(cfg.poll).unwrap();
            let mut buf = Vec::new();
            src.drain(&mut buf).unwrap();
            record_all(&mut s, &buf);
        }
        let csv = std::fs::read_to_string(d.join(files::TRAJECTORY_CSV)).unwrap();
        assert_eq!(hil_common::trajectory::read_csv(&csv).unwrap().len(), 3);
        assert_eq!(read_file(&d.join(files::SAMPLES_BIN)).unwrap().len(), 6);
        stop.store(true, Ordering::Relaxed);
        let stopped = || stop.load(Ordering::Relaxed);
        assert_eq!(
            pump(&mut src, &mut s, &stopped, &cfg).reason,
            EndReason::Signal
        );
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn the_final_stats_after_the_end_are_waited_for() {
        let stats = |seq, final_sample| {
            Sample::Stats(Stats {
                seq,
                source: stats_source::PLANT,
                deadline_misses: 2 + seq,
                final_sample,
                ..Default::default()
            })
        };
        // Final stats one batch after the end: recorded.
        let d = dir("final");
        let mut s = session(&d, 3);
        let mut batches = run_batches(3, true);
        batches[0].push(stats(0, 0));
        batches.push(vec![stats(1, 1)]);
        let mut src = Script::new(batches);
        let end = pump(&mut src, &mut s, &never, &fast());
        assert_eq!(end.reason, EndReason::EndOfRun);
        let r = s.finish(end.reason, end.error);
        assert!(r.processes["plant"].stats.unwrap().final_seen);
        assert_eq!(r.deadline_misses, 3);
        std::fs::remove_dir_all(&d).unwrap();

        // Final stats that never come: the end waits `grace`, no more.
        let d = dir("nofinal");
        let mut s = session(&d, 3);
        let mut batches = run_batches(3, true);
        batches[0].push(stats(0, 0));
        let mut src = Script::new(batches);
        let t0 = Instant::now();
        let end = pump(&mut src, &mut s, &never, &fast());
        assert_eq!(end.reason, EndReason::EndOfRun);
        assert!(t0.elapsed() >= fast().grace);
        assert!(t0.elapsed() < fast().grace * 20);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_signal_waits_for_the_final_stats_of_the_processes_that_sent_stats() {
        let stats = |seq, source, misses, final_sample| {
            Sample::Stats(Stats {
                seq,
                source,
                deadline_misses: misses,
                misses_command_late: misses,
                final_sample,
                ..Default::default()
            })
        };
        let (plant, controller) = (stats_source::PLANT, stats_source::CONTROLLER);
        let always = || true;
        // Stopped while the loop runs: the periodic stats are a second old, the final ones
        // (sent after the processes' last tick) come one and two batches later.
        let d = dir("sigfinal");
        let mut s = session(&d, 100);
        let mut batches = run_batches(3, true);
        batches[0].extend([stats(0, plant, 1, 0), stats(0, controller, 0, 0)]);
        batches.push(vec![stats(1, plant, 4, 1)]);
        batches.push(vec![stats(1, controller, 0, 1)]);
        let mut src = Script::new(batches);
        let mut cfg = fast();
        cfg.stop_grace = Duration::from_secs(60);
        let end = pump(&mut src, &mut s, &always, &cfg);
        assert_eq!(end.reason, EndReason::Signal);
        let r = s.finish(end.reason, end.error);
        assert!(r.processes["plant"].stats.unwrap().final_seen);
        assert!(r.processes["controller"].stats.unwrap().final_seen);
        assert_eq!(r.deadline_misses, 4);
        assert_eq!(r.deadline_misses_by_cause.command_late, 4);
        std::fs::remove_dir_all(&d).unwrap();

        // Final stats that never come (a process killed): the stop waits `stop_grace`.
        let d = dir("signofinal");
        let mut s = session(&d, 100);
        let mut batches = run_batches(3, true);
        batches[0].push(stats(0, plant, 1, 0));
        let mut src = Script::new(batches);
        let t0 = Instant::now();
        let end = pump(&mut src, &mut s, &always, &fast());
        assert_eq!(end.reason, EndReason::Signal);
        assert!(t0.elapsed() >= fast().stop_grace);
        assert!(t0.elapsed() < fast().stop_grace * 20);
        std::fs::remove_dir_all(&d).unwrap();

        // No process sent stats (nothing ran): the stop is at once.
        let d = dir("sigstats");
        let mut s = session(&d, 100);
        let mut src = Script::new(run_batches(3, true));
        let mut cfg = fast();
        cfg.stop_grace = Duration::from_secs(60);
        let t0 = Instant::now();
        assert_eq!(
            pump(&mut src, &mut s, &always, &cfg).reason,
            EndReason::Signal
        );
        assert!(t0.elapsed() < Duration::from_secs(10));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn final_stats_are_waited_for_when_no_stats_came_before_the_end() {
        // A lockstep run shorter than the stats interval: the only stats are the final ones,
        // after END_OF_RUN.
        let d = dir("onlyfinal");
        let mut s = session(&d, 3);
        let fin = |source| {
            Sample::Stats(Stats {
                source,
                final_sample: 1,
                ..Default::default()
            })
        };
        let mut batches = run_batches(3, true);
        batches.push(vec![]);
        batches.push(vec![fin(stats_source::PLANT)]);
        batches.push(vec![fin(stats_source::CONTROLLER)]);
        let mut src = Script::new(batches);
        let end = pump(&mut src, &mut s, &never, &fast());
        assert_eq!(end.reason, EndReason::EndOfRun);
        let r = s.finish(end.reason, end.error);
        assert!(r.processes["plant"].stats.unwrap().final_seen);
        assert!(r.processes["controller"].stats.unwrap().final_seen);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_missing_last_command_ends_after_the_grace() {
        let d = dir("grace");
        let mut s = session(&d, 4);
        let mut src = Script::new(run_batches(4, false));
        let t0 = Instant::now();
        let end = pump(&mut src, &mut s, &never, &fast());
        assert_eq!(end.reason, EndReason::EndOfRunWithoutCommand);
        assert!(t0.elapsed() >= fast().grace);
        let r = s.finish(end.reason, end.error);
        assert_eq!(r.samples, 3);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn finished_peers_end_the_run_without_end_of_run() {
        let d = dir("peers");
        let mut s = session(&d, 100);
        let fin = |source| {
            Sample::Stats(Stats {
                source,
                final_sample: 1,
                ..Default::default()
            })
        };
        let mut batches = run_batches(3, true);
        batches[2] = vec![fin(stats_source::PLANT), fin(stats_source::CONTROLLER)];
        let mut src = Script::new(batches);
        let end = pump(&mut src, &mut s, &never, &fast());
        assert_eq!(end.reason, EndReason::PeersFinished);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_loop_seen_then_gone_ends_the_run_after_the_grace_with_what_was_queued() {
        // A monitor restarted just before the end: the last samples and the END_OF_RUN were
        // published before it subscribed, so it never sees the end; the loop's processes
        // then exit.
        let d = dir("gone");
        let mut s = session(&d, 100);
        let mut src = Script::new(run_batches(5, true)[..4].to_vec());
        src.present = VecDeque::from([Some(true), Some(true), Some(false)]);
        let t0 = Instant::now();
        let end = pump(&mut src, &mut s, &never, &fast());
        assert_eq!(end.reason, EndReason::LoopGone);
        assert!(t0.elapsed() >= fast().loop_grace);
        let r = s.finish(end.reason, end.error);
        assert_eq!(r.samples, 4, "every queued tick recorded");
        assert_eq!(r.end_reason.as_str(), "loop-gone");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_resumed_monitor_ends_when_the_loop_is_gone_at_its_start() {
        let d = dir("gonestart");
        let mut s = session(&d, 100);
        let mut src = Script::new(Vec::new());
        src.present = VecDeque::from([Some(false)]);
        let end = pump(&mut src, &mut s, &never, &fast().resumed(true));
        assert_eq!(end.reason, EndReason::LoopGone);
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_fresh_monitor_waits_for_a_loop_it_has_not_seen_yet() {
        // It starts before the loop: a loop not there yet is not a loop gone.
        let d = dir("notyet");
        let mut s = session(&d, 100);
        let mut src = Script::new(Vec::new());
        src.present = VecDeque::from([Some(false)]);
        let waits = std::cell::Cell::new(0);
        let stop = || {
            waits.set(waits.get() + 1);
            waits.get() > 40
        };
        let end = pump(&mut src, &mut s, &stop, &fast());
        assert_eq!(end.reason, EndReason::Signal, "40 polls, 6 graces, no end");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_failing_source_ends_the_run_with_its_error() {
        let d = dir("fail");
        let mut s = session(&d, 100);
        let mut src = Script::new(run_batches(10, true));
        src.fail_after = Some(2);
        let end = pump(&mut src, &mut s, &never, &fast());
        assert_eq!(end.reason, EndReason::TransportError);
        assert_eq!(end.error.as_deref(), Some("subscriber gone"));
        let r = s.finish(end.reason, end.error);
        assert_eq!(r.samples, 2);
        assert_eq!(r.error.as_deref(), Some("subscriber gone"));
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn a_full_device_gives_the_file_up_and_the_recording_goes_on() {
        // samples.bin on /dev/full: every write fails with ENOSPC (no root needed).
        let d = dir("full");
        std::fs::create_dir_all(&d).unwrap();
        std::os::unix::fs::symlink("/dev/full", d.join(files::SAMPLES_BIN)).unwrap();
        let mut s = session(&d, 20);
        let mut src = Script::new(run_batches(20, true));
        let end = pump(&mut src, &mut s, &never, &fast());
        let r = s.finish(end.reason, end.error);
        assert_eq!(r.end_reason, EndReason::EndOfRun);
        assert_eq!(r.samples, 20, "the recorder saw every tick");
        assert_eq!(r.output_errors.len(), 1, "{:?}", r.output_errors);
        let f = &r.output_errors[0];
        assert_eq!(f.file, files::SAMPLES_BIN);
        assert!(f.out_of_space && f.error.contains("os error 28"), "{f:?}");
        assert_eq!(f.items_before + f.items_not_written, 40, "{f:?}");
        assert_eq!(crate::output::exit_code_of(&r.output_errors), Some(3));
        // Everything else was written, the report with the failure in it.
        let csv = std::fs::read_to_string(d.join(files::TRAJECTORY_CSV)).unwrap();
        assert_eq!(hil_common::trajectory::read_csv(&csv).unwrap().len(), 20);
        let json: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(d.join(files::REPORT_JSON)).unwrap())
                .unwrap();
        assert_eq!(json["output_errors"][0]["file"], "samples.bin");
        let md = std::fs::read_to_string(d.join(files::REPORT_MD)).unwrap();
        assert!(md.contains("## Output errors"), "{md}");
        assert!(!d.join(crate::output::RESERVE_FILE).exists());
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn the_nodes_are_listed_only_once_the_loop_stops_sending() {
        // 40 ticks, one per wait, a wait of 5 ms each where a look is due every 5 ms: with
        // samples coming, only the first look lists the nodes.
        let d = dir("looks");
        let mut s = session(&d, 40);
        let mut src = Script::new(run_batches(40, true));
        src.present = VecDeque::from([Some(true)]);
        let cfg = PumpConfig {
            loop_look: Duration::ZERO,
            ..fast()
        };
        let end = pump(&mut src, &mut s, &never, &cfg);
        assert_eq!(end.reason, EndReason::EndOfRun);
        assert_eq!(src.looks, 1, "listed while samples came");
        std::fs::remove_dir_all(&d).unwrap();
    }

    #[test]
    fn grace_follows_the_period() {
        assert_eq!(PumpConfig::for_period(None).grace, Duration::from_secs(1));
        assert_eq!(
            PumpConfig::for_period(Some(Duration::from_millis(300))).grace,
            Duration::from_secs(1)
        );
        assert_eq!(
            PumpConfig::for_period(Some(Duration::from_secs(2))).grace,
            Duration::from_secs(6)
        );
        assert_eq!(PumpConfig::for_period(None).loop_grace, LOOP_GRACE);
        assert_eq!(
            PumpConfig::for_period(Some(Duration::from_secs(5))).loop_grace,
            Duration::from_secs(15)
        );
    }
}
