//! Unit tests of the recorder, and the synthetic ticks the report's tests feed it.

use super::*;
use hil_common::samples::command_flags;

/// A live tick k: scheduled at 1 s + k·10 ms, published `late` ns after, command sent
/// `s2c` ns after the publish, arriving at the plant `arrive` ns after the publish.
pub(crate) struct Tick {
    pub k: u64,
    pub late: u64,
    pub s2c: u64,
    pub arrive: u64,
}

pub(crate) const T0: u64 = 1_000_000_000;
pub(crate) const PERIOD: u64 = 10_000_000;

pub(crate) fn sensor(k: u64, seq: u64, late: u64, prev_arrival: u64) -> SensorSample {
    SensorSample {
        seq,
        k,
        t_sched_ns: T0 + k * PERIOD,
        t_pub_ns: T0 + k * PERIOD + late,
        cmd_arrival_ns: prev_arrival,
        y: 0.5 * k as f64,
        u_applied: 0.0,
        quality: quality::GOOD,
        flags: 0,
    }
}

pub(crate) fn command(s: &SensorSample, seq: u64, s2c: u64) -> ActuatorCommand {
    ActuatorCommand {
        seq,
        k: s.k,
        t_recv_ns: s.t_pub_ns + s2c / 2,
        compute_ns: 1_000 + s.k,
        t_send_ns: s.t_pub_ns + s2c,
        u: s.k as f64,
        du: 1.0,
        y_r: 1.0,
        flags: 0,
        _pad: 0,
    }
}

/// Feed ticks 0..n in the live order (sensor k, command k), with the given latencies.
pub(crate) fn feed(rec: &mut Recorder, ticks: &[Tick]) {
    let mut prev_arrival = 0;
    for t in ticks {
        let s = sensor(t.k, t.k, t.late, prev_arrival);
        let c = command(&s, t.k, t.s2c);
        rec.on_sensor(&s);
        rec.on_command(&c);
        prev_arrival = s.t_pub_ns + t.arrive;
    }
}

fn cfg() -> RecorderConfig {
    RecorderConfig::new(
        0.3,
        PhiParams {
            lambda: 0.0,
            ny: 1,
            d: 1,
        },
    )
}

#[test]
fn pairs_ticks_into_rows_in_order() {
    let mut rec = Recorder::new(cfg());
    let ticks: Vec<Tick> = (0..5)
        .map(|k| Tick {
            k,
            late: 100_000,
            s2c: 30_000,
            arrive: 40_000,
        })
        .collect();
    feed(&mut rec, &ticks);
    let rows = rec.rows();
    assert_eq!(rows.len(), 5);
    for (k, r) in rows.iter().enumerate() {
        assert_eq!(r.t, hil_common::scenario::sample_time(k as u64, 0.3));
        assert_eq!(r.y, 0.5 * k as f64);
        assert_eq!(r.u, k as f64);
        assert_eq!((r.y_r, r.du), (1.0, 1.0));
    }
    let ix = rec.indices();
    assert_eq!(ix.samples, 5);
    // e = 1 − 0.5k for k = 0..4: 1, 0.5, 0, −0.5, −1
    assert_eq!(ix.iae, 3.0);
    assert_eq!(ix.ise, 2.5);
    assert_eq!(ix.tvc, 5.0);
    assert_eq!(ix.isu, 30.0);
    assert_eq!(rec.lost_samples(), 0);
    assert_eq!(rec.loop_counts().incomplete_ticks, 0);
}

#[test]
fn memory_stays_bounded_over_a_long_run() {
    let mut rec = Recorder::new(cfg());
    let n = 3 * PLOT_ROWS as u64 + 7;
    for k in 0..n {
        let s = sensor(k, k, 0, 0);
        rec.on_sensor(&s);
        rec.on_command(&command(&s, k, 10));
        if k % 100 == 0 {
            rec.take_rows();
        }
    }
    assert_eq!(rec.completed_rows(), n);
    assert!(rec.rows().len() < 100, "the writer takes the rows");
    let p = rec.plot_rows();
    assert!(
        p.len() <= PLOT_ROWS && p.len() > PLOT_ROWS / 4,
        "{}",
        p.len()
    );
    assert!(
        p.windows(2).all(|w| w[1].t > w[0].t),
        "plot rows stay in order"
    );
    assert_eq!(p[0].t, 0.0);
}

#[test]
fn a_command_before_its_sensor_still_pairs() {
    let mut rec = Recorder::new(cfg());
    let s0 = sensor(0, 0, 0, 0);
    let s1 = sensor(1, 1, 0, 0);
    rec.on_command(&command(&s0, 0, 10));
    rec.on_command(&command(&s1, 1, 10));
    assert!(rec.rows().is_empty());
    rec.on_sensor(&s0);
    rec.on_sensor(&s1);
    assert_eq!(rec.rows().len(), 2);
    assert_eq!(rec.rows()[1].t, 0.3);
}

#[test]
fn lost_halves_give_up_their_tick_and_count_gaps() {
    let mut rec = Recorder::new(cfg());
    let s: Vec<SensorSample> = (0..6).map(|k| sensor(k, k, 0, 0)).collect();
    rec.on_sensor(&s[0]);
    rec.on_command(&command(&s[0], 0, 10));
    // Sensor 1 arrives, its command (seq 1) is lost.
    rec.on_sensor(&s[1]);
    // Sensor 2 (seq 2) is lost; command 2 (seq 2) arrives.
    rec.on_command(&command(&s[2], 2, 10));
    rec.on_sensor(&s[3]);
    rec.on_command(&command(&s[3], 3, 10));
    // Row 3 completes: ticks 1 and 2 are given up.
    let ks: Vec<f64> = rec.rows().iter().map(|r| r.t / 0.3).collect();
    assert_eq!(ks.len(), 2);
    assert!((ks[1] - 3.0).abs() < 1e-12);
    assert_eq!(rec.loop_counts().incomplete_ticks, 2);
    assert_eq!(rec.services()["sensor"].lost, 1);
    assert_eq!(rec.services()["command"].lost, 1);
    assert_eq!(rec.lost_samples(), 2);
    // A late command for a given-up tick is counted, not written.
    rec.on_command(&command(&s[1], 4, 10));
    assert_eq!(rec.rows().len(), 2);
    assert_eq!(rec.loop_counts().late_samples, 1);
}

#[test]
fn a_silent_controller_does_not_grow_the_pending_set_forever() {
    let mut c = cfg();
    c.pending_ticks = 4;
    let mut rec = Recorder::new(c);
    for k in 0..20 {
        rec.on_sensor(&sensor(k, k, 0, 0));
    }
    assert!(rec.pairing.pending_sensors() <= 5);
    // Newest tick 19: ticks 0..15 are more than 4 behind and given up.
    assert_eq!(rec.loop_counts().incomplete_ticks, 15);
    assert!(rec.rows().is_empty());
}

#[test]
fn a_restarted_controller_is_not_a_gap() {
    let mut rec = Recorder::new(cfg());
    for k in 0..4u64 {
        let s = sensor(k, k, 0, 0);
        rec.on_sensor(&s);
        // The controller restarts after tick 1: its seq counts from 0 again.
        let seq = if k < 2 { k } else { k - 2 };
        rec.on_command(&command(&s, seq, 10));
    }
    assert_eq!(rec.rows().len(), 4);
    assert_eq!(rec.services()["command"].restarts, 1);
    assert_eq!(rec.lost_samples(), 0);
}

#[test]
fn ticks_no_controller_answered_are_not_produced_not_lost() {
    let mut rec = Recorder::new(cfg());
    for k in 0..20u64 {
        let s = sensor(k, k, 0, 0);
        rec.on_sensor(&s);
        // Killed after tick 4; the next controller answers from tick 9 on (seq from 0),
        // killed after tick 12; the third from tick 16. Ticks 5..=8 and 13..=15 never had a
        // command.
        match k {
            0..=4 => rec.on_command(&command(&s, k, 10)),
            9..=12 => rec.on_command(&command(&s, k - 9, 10)),
            16.. => rec.on_command(&command(&s, k - 16, 10)),
            _ => {}
        }
    }
    let np = rec.not_produced();
    assert_eq!(np.ticks, 7);
    assert_eq!(np.ranges, vec![[5, 8], [13, 15]]);
    assert_eq!(rec.lost_samples(), 0);
    assert_eq!(rec.services()["command"].restarts, 2);
    // A controller that answers the very next tick leaves nothing out.
    let mut rec = Recorder::new(cfg());
    for k in 0..4u64 {
        let s = sensor(k, k, 0, 0);
        rec.on_sensor(&s);
        rec.on_command(&command(&s, if k < 2 { k } else { k - 2 }, 10));
    }
    assert_eq!(rec.not_produced().ticks, 0);
}

#[test]
fn latencies_from_known_time_stamps() {
    let mut rec = Recorder::new(cfg());
    // Tick lateness 100 µs, sensor-to-command 20..=119 µs, arrival 50 µs after publish.
    let ticks: Vec<Tick> = (0..100)
        .map(|k| Tick {
            k,
            late: 100_000,
            s2c: 20_000 + k * 1_000,
            arrive: 50_000,
        })
        .collect();
    feed(&mut rec, &ticks);
    let l = rec.latencies();
    let close = |a: f64, b: f64| (a - b).abs() <= b * 1e-3;
    let s2c = l.sensor_to_command.summary(hil_common::histogram::Unit::Us);
    assert_eq!(s2c.count, 100);
    assert!(close(s2c.p50, 69.0), "{s2c:?}");
    assert!(close(s2c.p90, 109.0), "{s2c:?}");
    assert!(close(s2c.p99, 118.0), "{s2c:?}");
    assert_eq!(s2c.max, 119.0);
    let late = l.tick_lateness.summary(hil_common::histogram::Unit::Us);
    assert_eq!(late.count, 100);
    assert!(close(late.p50, 100.0) && close(late.max, 100.0));
    // Margin of command k: t_sched(k+1) − (t_pub(k) + 50 µs) = 10 ms − 150 µs.
    let m = l.command_margin.summary(hil_common::histogram::Unit::Us);
    assert_eq!(m.count, 99);
    assert!(close(m.p50, 9_850.0), "{m:?}");
    let cl = l.command_latency.summary(hil_common::histogram::Unit::Us);
    assert_eq!(cl.count, 99);
    assert!(close(cl.p99, 50.0), "{cl:?}");
    let law = l.control_law.summary(hil_common::histogram::Unit::Ns);
    assert_eq!(law.count, 100);
    assert_eq!(law.max, 1_099.0);
}

#[test]
fn lockstep_has_no_tick_lateness() {
    let mut rec = Recorder::new(cfg());
    for k in 0..3 {
        let mut s = sensor(k, k, 0, if k > 0 { 5_000 } else { 0 });
        s.t_sched_ns = 0;
        s.t_pub_ns = 1_000 * (k + 1);
        rec.on_sensor(&s);
        rec.on_command(&command(&s, k, 10));
    }
    assert_eq!(rec.latencies().tick_lateness.count(), 0);
    assert_eq!(rec.latencies().command_margin.count(), 0);
    assert_eq!(rec.latencies().command_latency.count(), 2);
    assert_eq!(rec.rows().len(), 3);
}

#[test]
fn flags_quality_and_end_of_run() {
    let mut rec = Recorder::new(cfg());
    let mut s0 = sensor(0, 0, 0, 0);
    s0.quality = quality::BAD_READ;
    let mut s1 = sensor(1, 1, 0, 123);
    s1.flags = sensor_flags::DEADLINE_MISSED;
    let mut s2 = sensor(2, 2, 0, 0);
    s2.quality = quality::DIVERGED | quality::OUT_OF_RANGE;
    s2.flags = sensor_flags::END_OF_RUN | sensor_flags::SAFE_STATE;
    for s in [s0, s1] {
        rec.on_sensor(&s);
        rec.on_command(&command(&s, s.k, 10));
    }
    assert!(rec.end_of_run().is_none());
    rec.on_sensor(&s2);
    assert_eq!(rec.end_of_run(), Some(2));
    assert!(!rec.run_complete());
    let mut c2 = command(&s2, 2, 10);
    c2.flags = command_flags::HELD | command_flags::SATURATED;
    rec.on_command(&c2);
    assert!(rec.run_complete());
    let q = rec.quality();
    assert_eq!(
        (q.bad, q.bad_read, q.out_of_range, q.diverged),
        (2, 1, 1, 1)
    );
    assert_eq!(rec.diverged_at_s(), Some(0.6));
    let lc = rec.loop_counts();
    assert_eq!(lc.deadline_missed_flags, 1);
    assert_eq!(lc.safe_state_samples, 1);
    assert_eq!((lc.held_commands, lc.saturated_commands), (1, 1));
    assert_eq!(rec.deadline_misses(), 1);
    // The flagged sample's arrival stamp is not command 0's: left out.
    assert_eq!(rec.latencies().command_margin.count(), 0);
}

#[test]
fn process_stats_sum_over_restarts() {
    let mut rec = Recorder::new(cfg());
    let st = |seq, source, misses, stale, rejected, final_sample| Stats {
        seq,
        source,
        deadline_misses: misses,
        stale_commands: stale,
        rejected_inputs: rejected,
        final_sample,
        ..Default::default()
    };
    rec.on_stats(&st(0, stats_source::PLANT, 1, 0, 0, 0));
    rec.on_stats(&st(0, stats_source::CONTROLLER, 0, 0, 2, 0));
    rec.on_stats(&st(1, stats_source::PLANT, 3, 1, 0, 0));
    // The controller restarts: its counters start over.
    rec.on_stats(&st(0, stats_source::CONTROLLER, 0, 0, 1, 0));
    rec.on_stats(&st(2, stats_source::PLANT, 4, 2, 0, 1));
    assert!(!rec.peers_finished());
    rec.on_stats(&st(1, stats_source::CONTROLLER, 0, 0, 5, 1));
    assert!(rec.peers_finished());
    assert_eq!(rec.deadline_misses(), 4);
    assert_eq!(rec.stale_commands(), 2);
    assert_eq!(rec.rejected_inputs(), 2 + 5);
    assert_eq!(rec.process(stats_source::CONTROLLER).unwrap().restarts, 1);
    // Per-source tracking: the two publishers' seqs do not look like gaps.
    assert_eq!(rec.lost_samples(), 0);
    assert_eq!(rec.services()["stats/plant"].received, 3);
    assert_eq!(rec.services()["stats/controller"].restarts, 1);
}
