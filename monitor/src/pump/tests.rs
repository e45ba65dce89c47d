//! The pump on a fake edge and a manual clock: no iceoryx2, no sleeps. The fake delivers
//! scripted batches, one per wait, or samples published at set times of the clock; the
//! session is a real one, so the files are checked as they are on disk.

use super::pump_loop::record_all;
use super::*;
use crate::record::{Record, Sample, read_file};
use crate::recorder::RecorderConfig;
use crate::recorder::tests::{command, sensor};
use crate::report::{EndReason, PhiParams, RunMeta, TimeMode};
use crate::session::{Session, files};
use hil_common::clock::{Clock, ManualClock};
use hil_common::samples::{Setpoint, Stats, sensor_flags, stats_source};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

const MS: u64 = 1_000_000;

fn never() -> bool {
    false
}

fn ns(d: Duration) -> u64 {
    d.as_nanos() as u64
}

/// What `loop_present` answers at a time of the clock, ns.
type PresentAt = Box<dyn Fn(u64) -> Option<bool>>;

/// The fake edge. A wait with a scripted batch pending takes no time; otherwise it sleeps
/// on the manual clock until the next timed sample is due, `timeout` at most (a wait woken
/// by the sample's event), plus a stall set on the clock (a monitor stopped meanwhile).
struct Script {
    clock: ManualClock,
    /// One batch per drain.
    batches: VecDeque<Vec<Sample>>,
    /// Samples published at a time of the clock (ns, in order): drained once due, each
    /// stamped with the time of its drain.
    timed: VecDeque<(u64, Sample)>,
    /// Receive time of the last scripted sample (they count 1, 2, ...).
    t: u64,
    waits: usize,
    fail_after: Option<usize>,
    /// What `loop_present` answers, look by look; the last answer repeats.
    present: VecDeque<Option<bool>>,
    /// Instead of `present`: the answer at the time of the look.
    present_at: Option<PresentAt>,
    /// How often `loop_present` was asked.
    looks: usize,
    /// Every wait: (clock, timeout, drained so far, on disk in `samples.bin` if watched).
    log: Vec<(u64, Duration, usize, usize)>,
    /// The run directory whose `samples.bin` each wait counts.
    watch: Option<PathBuf>,
    drained: usize,
    /// (at, for): the first wait at or after `at` oversleeps by `for` (ns): the monitor
    /// stopped (SIGSTOP) or starved meanwhile.
    stall: Option<(u64, u64)>,
}

impl Script {
    fn new(batches: Vec<Vec<Sample>>) -> Self {
        Self {
            clock: ManualClock::new(0),
            batches: batches.into(),
            timed: VecDeque::new(),
            t: 0,
            waits: 0,
            fail_after: None,
            present: VecDeque::from([None]),
            present_at: None,
            looks: 0,
            log: Vec::new(),
            watch: None,
            drained: 0,
            stall: None,
        }
    }

    /// Samples published at their times (ns), nothing scripted.
    fn timed(timed: Vec<(u64, Sample)>) -> Self {
        let mut s = Self::new(Vec::new());
        s.timed = timed.into();
        s
    }

    fn now_ns(&self) -> u64 {
        self.clock.now_ns()
    }
}

impl SampleSource for Script {
    type Error = String;
    fn wait(&mut self, timeout: Duration) -> Result<(), String> {
        self.waits += 1;
        // The file's header goes out with the first flush: empty before, no records.
        let on_disk = self.watch.as_ref().map_or(0, |d| on_disk(d));
        self.log
            .push((self.now_ns(), timeout, self.drained, on_disk));
        if self.fail_after.is_some_and(|n| self.waits > n) {
            return Err("subscriber gone".into());
        }
        if let Some((at, dt)) = self.stall
            && self.now_ns() >= at
        {
            self.stall = None;
            self.clock.stall_next_sleep(dt);
        }
        if self.batches.is_empty() {
            let limit = self.now_ns() + ns(timeout);
            let due = self.timed.front().map_or(limit, |&(t, _)| t.min(limit));
            self.clock.sleep_until_ns(due);
        }
        Ok(())
    }
    fn drain(&mut self, out: &mut Vec<Record>) -> Result<(), String> {
        let before = out.len();
        if let Some(b) = self.batches.pop_front() {
            for sample in b {
                self.t += 1;
                out.push(Record {
                    t_recv_ns: self.t,
                    sample,
                });
            }
        }
        let now = self.now_ns();
        while self.timed.front().is_some_and(|&(t, _)| t <= now) {
            let (_, sample) = self.timed.pop_front().unwrap();
            out.push(Record {
                t_recv_ns: now,
                sample,
            });
        }
        self.drained += out.len() - before;
        Ok(())
    }
    fn loop_present(&mut self) -> Option<bool> {
        self.looks += 1;
        if let Some(f) = &self.present_at {
            return f(self.now_ns());
        }
        if self.present.len() > 1 {
            self.present.pop_front().flatten()
        } else {
            self.present[0]
        }
    }
}

/// [`pump`] on the fake's clock.
fn run(src: &mut Script, s: &mut Session, stop: &dyn Fn() -> bool, cfg: &PumpConfig) -> PumpEnd {
    let clock = src.clock.clone();
    pump(src, s, stop, cfg, &clock)
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hil-monitor-pump-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn session(d: &Path, n: u64) -> Session {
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

/// Tick `k` of `n`: its sensor sample, END_OF_RUN on the last one.
fn tick(k: u64, n: u64) -> (Sample, Sample) {
    let mut s = sensor(k, k, 20_000, 0);
    if k + 1 == n {
        s.flags |= sensor_flags::END_OF_RUN;
    }
    (Sample::Sensor(s), Sample::Command(command(&s, k, 40_000)))
}

/// Ticks 0..n, one batch per tick (sensor then command); the last one is END_OF_RUN.
fn run_batches(n: u64, answer_last: bool) -> Vec<Vec<Sample>> {
    (0..n)
        .map(|k| {
            let (s, c) = tick(k, n);
            let mut b = vec![s];
            if k + 1 < n || answer_last {
                b.push(c);
            }
            b
        })
        .collect()
}

/// Ticks 0..n published live: sensor k at k·`period_ns`, its command 1 ms later (the last
/// one END_OF_RUN, answered).
fn timed_run(n: u64, period_ns: u64) -> Vec<(u64, Sample)> {
    (0..n)
        .flat_map(|k| {
            let (s, c) = tick(k, n);
            [(k * period_ns, s), (k * period_ns + MS, c)]
        })
        .collect()
}

/// Final (or periodic) stats of `source`.
fn stats_of(source: u32, seq: u64, final_sample: u32) -> Sample {
    Sample::Stats(Stats {
        seq,
        source,
        final_sample,
        ..Default::default()
    })
}

/// Insert `more` into the time-ordered `timed`.
fn with(
    mut timed: Vec<(u64, Sample)>,
    more: impl IntoIterator<Item = (u64, Sample)>,
) -> Vec<(u64, Sample)> {
    timed.extend(more);
    timed.sort_by_key(|&(t, _)| t);
    timed
}

/// Records in `samples.bin` of run directory `d` (none while the file is empty).
fn on_disk(d: &Path) -> usize {
    let path = d.join(files::SAMPLES_BIN);
    if std::fs::metadata(&path).unwrap().len() == 0 {
        return 0;
    }
    read_file(&path).unwrap().len()
}

fn fast() -> PumpConfig {
    PumpConfig {
        poll: Duration::from_millis(5),
        grace: Duration::from_millis(30),
        stop_grace: Duration::from_millis(30),
        loop_grace: Duration::from_millis(40),
        loop_look: Duration::from_millis(5),
        idle: Duration::from_millis(5),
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
    let end = run(&mut src, &mut s, &never, &fast());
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
        run(&mut src, &mut s, &stopped, &cfg).reason,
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
    let end = run(&mut src, &mut s, &never, &fast());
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
    let end = run(&mut src, &mut s, &never, &fast());
    assert_eq!(end.reason, EndReason::EndOfRun);
    // The batches take no time: the run is complete at 0, and waits of `poll` follow.
    assert_eq!(src.now_ns(), ns(fast().grace), "the grace, to the poll");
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
    let end = run(&mut src, &mut s, &always, &cfg);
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
    let end = run(&mut src, &mut s, &always, &fast());
    assert_eq!(end.reason, EndReason::Signal);
    assert_eq!(
        src.now_ns(),
        ns(fast().stop_grace),
        "the stop grace, to the poll"
    );
    std::fs::remove_dir_all(&d).unwrap();

    // No process sent stats (nothing ran): the stop is at once.
    let d = dir("sigstats");
    let mut s = session(&d, 100);
    let mut src = Script::new(run_batches(3, true));
    let mut cfg = fast();
    cfg.stop_grace = Duration::from_secs(60);
    assert_eq!(
        run(&mut src, &mut s, &always, &cfg).reason,
        EndReason::Signal
    );
    assert_eq!(src.now_ns(), 0);
    assert_eq!(src.waits, 0, "what was queued is drained without a wait");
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
    let end = run(&mut src, &mut s, &never, &fast());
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
    let end = run(&mut src, &mut s, &never, &fast());
    assert_eq!(end.reason, EndReason::EndOfRunWithoutCommand);
    assert_eq!(src.now_ns(), ns(fast().grace));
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
    let end = run(&mut src, &mut s, &never, &fast());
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
    let end = run(&mut src, &mut s, &never, &fast());
    assert_eq!(end.reason, EndReason::LoopGone);
    // Batches take no time: the third look, two polls in, finds the loop gone.
    assert_eq!(src.now_ns(), 2 * ns(fast().poll) + ns(fast().loop_grace));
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
    let end = run(&mut src, &mut s, &never, &fast().resumed(true));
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
    let end = run(&mut src, &mut s, &stop, &fast());
    assert_eq!(end.reason, EndReason::Signal, "40 polls, 6 graces, no end");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_failing_source_ends_the_run_with_its_error() {
    let d = dir("fail");
    let mut s = session(&d, 100);
    let mut src = Script::new(run_batches(10, true));
    src.fail_after = Some(2);
    let end = run(&mut src, &mut s, &never, &fast());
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
    let end = run(&mut src, &mut s, &never, &fast());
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
    let end = run(&mut src, &mut s, &never, &cfg);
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

/// A loop at 10 ms, with the process's timing.
const PERIOD: u64 = 10 * MS;

fn live() -> PumpConfig {
    PumpConfig::for_period(Some(Duration::from_nanos(PERIOD)))
}

#[test]
fn a_live_run_ends_at_its_end_of_run_once_both_final_stats_are_in() {
    let d = dir("live-eor");
    let mut s = session(&d, 50);
    let last = 49 * PERIOD + MS; // the last command
    let timed = with(
        timed_run(50, PERIOD),
        [
            (last + 2 * MS, stats_of(stats_source::PLANT, 0, 1)),
            (last + 30 * MS, stats_of(stats_source::CONTROLLER, 0, 1)),
        ],
    );
    let mut src = Script::timed(timed);
    src.present = VecDeque::from([Some(true)]);
    let end = run(&mut src, &mut s, &never, &live());
    assert_eq!(end, PumpEnd::ok(EndReason::EndOfRun));
    assert_eq!(
        src.now_ns(),
        last + 30 * MS,
        "the round that took the controller's final stats"
    );
    assert_eq!(src.looks, 1, "samples came all along");
    assert_eq!(on_disk(&d), 102);
    let r = s.finish(end.reason, end.error);
    assert_eq!(r.samples, 50);
    assert!(r.processes["plant"].stats.unwrap().final_seen);
    assert!(r.processes["controller"].stats.unwrap().final_seen);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_monitor_that_never_sees_the_end_of_run_ends_once_the_loop_is_gone() {
    // The plant dies after tick 19 of 50, the controller with it: no END_OF_RUN ever.
    let d = dir("died");
    let mut s = session(&d, 50);
    let died = 19 * PERIOD + 5 * MS;
    let timed: Vec<_> = timed_run(50, PERIOD)
        .into_iter()
        .filter(|&(t, _)| t < died)
        .collect();
    let mut src = Script::timed(timed);
    src.present_at = Some(Box::new(move |t| Some(t < died)));
    let cfg = live();
    let end = run(&mut src, &mut s, &never, &cfg);
    assert_eq!(end, PumpEnd::ok(EndReason::LoopGone));
    // Listed a look interval after the last samples, gone from then on for the loop grace.
    let last = 19 * PERIOD + MS;
    assert_eq!(src.now_ns(), last + ns(cfg.loop_look) + ns(cfg.loop_grace));
    assert!(src.now_ns() >= died + ns(cfg.loop_grace));
    assert!(src.now_ns() <= died + ns(cfg.loop_grace + cfg.loop_look + cfg.poll));
    assert_eq!(on_disk(&d), 40);
    let r = s.finish(end.reason, end.error);
    assert_eq!(r.samples, 20, "every tick published before the plant died");
    assert_eq!(r.end_reason.as_str(), "loop-gone");
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_stalled_publisher_is_tolerated_while_its_node_lives_then_declared_gone() {
    // Ticks 0..10, then the loop stalls (SIGSTOP: its nodes stay) for 60 s and is killed.
    let d = dir("stall");
    let mut s = session(&d, 100);
    let killed = 60_000 * MS;
    let mut src = Script::timed(timed_run(100, PERIOD)[..20].to_vec());
    src.present_at = Some(Box::new(move |t| Some(t < killed)));
    let cfg = live();
    let end = run(&mut src, &mut s, &never, &cfg);
    assert_eq!(end, PumpEnd::ok(EndReason::LoopGone));
    assert!(
        src.now_ns() >= killed + ns(cfg.loop_grace),
        "{}",
        src.now_ns()
    );
    assert!(src.now_ns() <= killed + ns(cfg.loop_grace + cfg.loop_look + cfg.poll));
    // While it stalled, the nodes were listed once a look interval.
    let looks = (killed + ns(cfg.loop_grace)) / ns(cfg.loop_look);
    assert!(
        src.looks.abs_diff(looks as usize) <= 2,
        "{} looks",
        src.looks
    );
    assert_eq!(s.finish(end.reason, end.error).samples, 10);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_loop_gone_for_less_than_the_loop_grace_is_a_restart_and_the_run_goes_on() {
    // Plant and controller gone from 0.35 s to 5.3 s (restarted by `hil run`), then the run
    // goes on to its END_OF_RUN.
    let d = dir("restart");
    let mut s = session(&d, 100);
    let (gone, back) = (350 * MS, 5_300 * MS);
    let timed: Vec<_> = timed_run(100, PERIOD)
        .into_iter()
        .map(|(t, x)| (if t < gone { t } else { t + back }, x))
        .collect();
    let last = timed.last().unwrap().0;
    let timed = with(
        timed,
        [stats_source::PLANT, stats_source::CONTROLLER].map(|p| (last + MS, stats_of(p, 0, 1))),
    );
    let mut src = Script::timed(timed);
    src.present_at = Some(Box::new(move |t| Some(!(gone..back).contains(&t))));
    let end = run(&mut src, &mut s, &never, &live());
    assert_eq!(end, PumpEnd::ok(EndReason::EndOfRun));
    assert_eq!(src.now_ns(), last + MS);
    assert_eq!(s.finish(end.reason, end.error).samples, 100);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_stop_mid_run_drains_at_once_and_ends_with_the_final_stats() {
    // SIGINT at 0.5 s reaches the whole stack: plant and controller finish the tick in
    // hand and send their final stats, 5 and 20 ms later.
    let d = dir("sigint");
    let mut s = session(&d, 100);
    let stop_at = 500 * MS;
    let timed: Vec<_> = timed_run(100, PERIOD)
        .into_iter()
        .filter(|&(t, _)| t <= stop_at + MS)
        .collect();
    let timed = with(
        timed,
        [
            (0, stats_of(stats_source::PLANT, 0, 0)),
            (0, stats_of(stats_source::CONTROLLER, 0, 0)),
            (stop_at + 5 * MS, stats_of(stats_source::PLANT, 1, 1)),
            (stop_at + 20 * MS, stats_of(stats_source::CONTROLLER, 1, 1)),
        ],
    );
    let mut src = Script::timed(timed);
    src.present = VecDeque::from([Some(true)]);
    let clock = src.clock.clone();
    let stop = move || clock.now_ns() >= stop_at;
    let cfg = live();
    let end = run(&mut src, &mut s, &stop, &cfg);
    assert_eq!(end, PumpEnd::ok(EndReason::Signal));
    assert_eq!(
        src.now_ns(),
        stop_at + 20 * MS,
        "the controller's final stats"
    );
    // The round that saw the stop drained without a wait: no wait at 0.5 s before the
    // one that took tick 50's command.
    let at_stop: Vec<_> = src.log.iter().filter(|w| w.0 == stop_at).collect();
    assert_eq!(at_stop.len(), 1, "{at_stop:?}");
    assert_eq!(on_disk(&d), 51 * 2 + 4);
    let r = s.finish(end.reason, end.error);
    assert_eq!(r.samples, 51);
    assert!(r.processes["plant"].stats.unwrap().final_seen);
    assert!(r.processes["controller"].stats.unwrap().final_seen);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn the_record_files_are_on_disk_before_every_wait_and_samples_wake_every_batch() {
    // README, "What a killed monitor can lose": batches at most every 100 ms, the files
    // written after each one.
    let cfg = PumpConfig::for_period(Some(Duration::from_millis(250)));
    assert_eq!(cfg.poll, crate::source::BATCH);
    let d = dir("flush");
    let mut s = session(&d, 8);
    let period = 250 * MS;
    let last = 7 * period + MS;
    let timed = with(
        timed_run(8, period),
        [stats_source::PLANT, stats_source::CONTROLLER].map(|p| (last + MS, stats_of(p, 0, 1))),
    );
    let mut src = Script::timed(timed);
    src.present = VecDeque::from([Some(true)]);
    src.watch = Some(d.clone());
    let end = run(&mut src, &mut s, &never, &cfg);
    assert_eq!(end.reason, EndReason::EndOfRun);
    assert!(
        src.log.len() >= 8,
        "{} waits: one per tick at least",
        src.log.len()
    );
    for &(t, timeout, drained, on_disk) in &src.log {
        assert!(
            timeout == cfg.poll || timeout == cfg.idle,
            "at {t}: {timeout:?}"
        );
        assert_eq!(on_disk, drained, "at {t}: everything taken is on disk");
    }
    assert!(
        src.log.iter().any(|w| w.1 == cfg.idle),
        "samples flowing, nothing pending: the idle sleep"
    );
    // The samples wake it: one batch per tick at the latest while they come.
    for w in src.log.windows(2) {
        assert!(w[1].0 - w[0].0 <= ns(cfg.poll).max(period), "{w:?}");
    }
    let csv = std::fs::read_to_string(d.join(files::TRAJECTORY_CSV)).unwrap();
    assert_eq!(hil_common::trajectory::read_csv(&csv).unwrap().len(), 8);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn samples_after_the_end_of_run_are_recorded_until_the_end_and_not_after() {
    let d = dir("after");
    let mut s = session(&d, 10);
    let last = 9 * PERIOD + MS;
    let setpoint = |seq| {
        Sample::Setpoint(Setpoint {
            seq,
            value: 2.0,
            ..Default::default()
        })
    };
    let timed = with(
        timed_run(10, PERIOD),
        [
            (last + 4 * MS, setpoint(0)),
            (last + 5 * MS, stats_of(stats_source::PLANT, 0, 0)),
            (last + 30 * MS, stats_of(stats_source::PLANT, 1, 1)),
            (last + 60 * MS, stats_of(stats_source::CONTROLLER, 0, 1)),
            (last + 400 * MS, setpoint(1)),
        ],
    );
    let mut src = Script::timed(timed);
    src.present = VecDeque::from([Some(true)]);
    let end = run(&mut src, &mut s, &never, &live());
    assert_eq!(end, PumpEnd::ok(EndReason::EndOfRun));
    assert_eq!(src.now_ns(), last + 60 * MS);
    assert_eq!(
        src.timed.len(),
        1,
        "the setpoint after the end is not taken"
    );
    let recs = read_file(&d.join(files::SAMPLES_BIN)).unwrap();
    assert_eq!(recs.len(), 20 + 4, "those before the end are");
    assert!(matches!(recs[20].sample, Sample::Setpoint(_)));
    let r = s.finish(end.reason, end.error);
    assert_eq!(r.samples, 10);
    assert!(r.processes["controller"].stats.unwrap().final_seen);
    std::fs::remove_dir_all(&d).unwrap();
}

#[test]
fn a_monitor_stalled_past_the_grace_drains_the_queue_and_counts_the_grace_from_its_wake() {
    // The monitor is stopped for 5 s at 0.1 s; meanwhile the run ends without the last
    // command. It wakes with everything queued, sees END_OF_RUN then, and waits the grace
    // from there: not from when END_OF_RUN was published.
    let d = dir("monstall");
    let mut s = session(&d, 30);
    let mut timed = timed_run(30, PERIOD);
    timed.pop();
    let mut src = Script::timed(timed);
    src.present = VecDeque::from([Some(true)]);
    src.stall = Some((100 * MS, 5_000 * MS));
    let cfg = live();
    let end = run(&mut src, &mut s, &never, &cfg);
    assert_eq!(end, PumpEnd::ok(EndReason::EndOfRunWithoutCommand));
    let woke = 101 * MS + 5_000 * MS; // tick 10's command was due next
    assert_eq!(src.now_ns(), woke + ns(cfg.grace));
    let after: Vec<_> = src.log.iter().filter(|w| w.0 >= woke).collect();
    assert_eq!(
        after[0].2, 59,
        "one batch took all that queued during the stall"
    );
    assert_eq!(on_disk(&d), 59);
    assert_eq!(s.finish(end.reason, end.error).samples, 29);
    std::fs::remove_dir_all(&d).unwrap();
}
