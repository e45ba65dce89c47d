//! The checks themselves, one function each, generic over the backend: each panics with the
//! subject's name and what it saw when the subject fails it (see the module docs of
//! [`crate::conformance`] for what each asks).

use std::rc::Rc;
use std::time::{Duration, Instant};

use hil_common::clock::ManualClock;
use hil_common::samples::{quality, sensor_flags};
use hil_common::scenario::{OverrunPolicy, WatchdogSpec};

use super::harness::{Call, Recorder, ScriptedBus};
use super::{Check, FieldProbe, Kind, Subject};
use crate::backend::{Measurement, PlantError};
use crate::process::{Clocked, Outcome, PlantLoop, PlantLoopConfig, ProcessBackend, Timing};

/// Ticks of the short runs, k = 0 .. TICKS − 1.
pub const TICKS: u64 = 12;
/// Longest run a model is given to leave a narrowed range, ticks.
pub const DIVERGE_WITHIN: u64 = 400;
/// How long a device's log may lag behind the answer to a write.
pub const WRITE_VISIBLE_WITHIN: Duration = Duration::from_secs(2);
/// How long a release may take after the drop (a session's close).
pub const RELEASE_WITHIN: Duration = Duration::from_secs(5);

/// Run one check.
pub fn run<B: ProcessBackend>(check: Check, s: &mut Subject<B>) {
    match check {
        Check::StepLength => step_length(s),
        Check::OnePeriodPerTick => one_period_per_tick(s),
        Check::HeldInput => held_input(s),
        Check::CommandReady => command_ready(s),
        Check::SafeValue => safe_value(s),
        Check::TimeReporting => time_reporting(s),
        Check::FailureReporting => failure_reporting(s),
        Check::Shutdown => shutdown(s),
    }
}

/// `tick(k, u)`, which must succeed.
fn tick<B: ProcessBackend>(name: &str, b: &mut B, k: u64, u: f64) -> Measurement {
    b.tick(k, u)
        .unwrap_or_else(|e| panic!("{name}: tick({k}, {u}) failed: {e}"))
}

/// Bit-for-bit equality of two measurements (NaN included).
fn same(a: &Measurement, b: &Measurement) -> bool {
    let bits = |m: &Measurement| {
        (
            m.k,
            m.y.to_bits(),
            m.u_applied.to_bits(),
            m.x.map(f64::to_bits),
            m.disturbance.to_bits(),
            m.noise.to_bits(),
            m.quality,
        )
    };
    bits(a) == bits(b)
}

/// Whether a device's actuator received `u`: exactly, or as the nearest f32 (a register).
fn written_as(u: f64, w: f64) -> bool {
    w == u || w == f64::from(u as f32)
}

/// The midpoint of u0 and the subject's step.
fn mid<B>(s: &Subject<B>) -> f64 {
    0.5 * (s.scenario.plant.u0 + s.step_u)
}

/// Wait until the device's last written value is `u`; panics with `what` after
/// [`WRITE_VISIBLE_WITHIN`].
fn await_written(name: &str, probe: &FieldProbe, u: f64, what: &str) {
    let t0 = Instant::now();
    loop {
        let w = (probe.written)();
        if w.last().is_some_and(|&w| written_as(u, w)) {
            return;
        }
        assert!(
            t0.elapsed() < WRITE_VISIBLE_WITHIN,
            "{name}: {what}: the device's actuator last received {:?}, not {u}",
            w.last()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The field probe of a field subject.
fn field<B>(s: &Subject<B>) -> Option<&FieldProbe> {
    match &s.kind {
        Kind::Field(p) => Some(p),
        Kind::Model => None,
    }
}

/// Ticks come in order and say their k; `period_s` is `ts`; a model is deterministic.
pub fn step_length<B: ProcessBackend>(s: &mut Subject<B>) {
    let name = s.name.clone();
    let (ts, u0) = (s.scenario.ts, s.scenario.plant.u0);
    let mut b = s.fresh();
    assert_eq!(b.period_s(), ts, "{name}: period_s() before the first tick");
    let mut reference = Vec::new();
    for k in 0..TICKS {
        let m = tick(&name, &mut b, k, u0);
        assert_eq!(
            m.k, k,
            "{name}: the measurement of tick {k} says k = {}",
            m.k
        );
        assert_eq!(b.period_s(), ts, "{name}: period_s() after tick {k}");
        reference.push(m);
    }
    // Out of order: refused, and nothing changes.
    let mut b = s.fresh();
    let refused = |b: &mut B, k: u64, expected: u64| {
        let r = b.tick(k, u0);
        assert_eq!(
            r,
            Err(PlantError::OutOfOrder { expected, got: k }),
            "{name}: tick({k}) when {expected} is next"
        );
    };
    refused(&mut b, 1, 0);
    let m0 = tick(&name, &mut b, 0, u0);
    refused(&mut b, 0, 1);
    refused(&mut b, 3, 1);
    let m1 = tick(&name, &mut b, 1, u0);
    assert_eq!((m0.k, m1.k), (0, 1), "{name}");
    if matches!(s.kind, Kind::Field(_)) {
        return;
    }
    for (k, m) in [m0, m1].iter().enumerate() {
        assert!(
            same(m, &reference[k]),
            "{name}: tick {k} after refused calls differs: {m:?} vs {:?}",
            reference[k]
        );
    }
    // Determinism: the `skip` policy and lockstep rely on it.
    let mut b = s.fresh();
    for (k, r) in reference.iter().enumerate() {
        let m = tick(&name, &mut b, k as u64, u0);
        assert!(
            same(&m, r),
            "{name}: two fresh runs differ at tick {k}: {m:?} vs {r:?}"
        );
    }
}

/// A model's tick is one period: over [0, Ts] with u = step_u, one tick at Ts and two at
/// Ts / 2 move it by the same amount (to the integrator's error), not by half or twice.
/// A device runs on its own clock: nothing to check.
pub fn one_period_per_tick<B: ProcessBackend>(s: &mut Subject<B>) {
    if field(s).is_some() {
        return;
    }
    let name = s.name.clone();
    let (ts, u0) = (s.scenario.ts, s.scenario.plant.u0);
    let step = s.step_u;
    let mut full = s.fresh();
    let a0 = tick(&name, &mut full, 0, u0).x[1];
    let a1 = tick(&name, &mut full, 1, step).x[1];
    let mut half = s.fresh_with(|sc| sc.ts = ts / 2.0);
    assert_eq!(half.period_s(), ts / 2.0, "{name}: period_s() at ts / 2");
    let h0 = tick(&name, &mut half, 0, u0).x[1];
    tick(&name, &mut half, 1, step);
    let h2 = tick(&name, &mut half, 2, step).x[1];
    let (d_full, d_half) = (a1 - a0, h2 - h0);
    assert!(
        d_full.is_finite() && d_full != 0.0,
        "{name}: step_u = {step} does not move the model over one period ({a0} → {a1})"
    );
    let ratio = d_half / d_full;
    assert!(
        (0.8..=1.25).contains(&ratio),
        "{name}: over [0, Ts] one tick at Ts moved the model by {d_full:.6e}, two at Ts / 2 by \
         {d_half:.6e} (ratio {ratio:.3}): a tick is not one period of the model"
    );
}

/// The tick's `u_prev` is what acts over [t_{k−1}, t_k].
pub fn held_input<B: ProcessBackend>(s: &mut Subject<B>) {
    let name = s.name.clone();
    let (u0, step, mid) = (s.scenario.plant.u0, s.step_u, mid(s));
    if field(s).is_some() {
        let mut b = s.fresh();
        let probe = field(s).expect("a field subject");
        for (k, u) in [(0, u0), (1, step), (2, mid), (3, step), (4, u0)] {
            let m = tick(&name, &mut b, k, u);
            assert!(
                written_as(u, m.u_applied),
                "{name}: tick {k} given {u} reports u_applied = {}",
                m.u_applied
            );
            await_written(&name, probe, u, &format!("after tick({k}, {u})"));
        }
        return;
    }
    let j = 3;
    let mut a = s.fresh();
    let mut b = s.fresh();
    for k in 0..=j + 2 {
        let ub = if k >= j { step } else { u0 };
        let ma = tick(&name, &mut a, k, u0);
        let mb = tick(&name, &mut b, k, ub);
        assert_eq!(ma.u_applied, u0, "{name}: tick {k}: u_applied");
        assert_eq!(mb.u_applied, ub, "{name}: tick {k}: u_applied");
        if k < j {
            assert!(
                same(&ma, &mb),
                "{name}: tick {k} answers an input given only at tick {j}"
            );
        }
        if k == j {
            assert_ne!(
                ma.x[1].to_bits(),
                mb.x[1].to_bits(),
                "{name}: y({j}) does not answer the u_prev given at tick {j} (held over \
                 [t_{{k−1}}, t_k])"
            );
        }
    }
}

/// `command_ready` before the tick: a model ignores it, a device's actuator gets it at
/// once; the tick's `u_prev` stays applied.
pub fn command_ready<B: ProcessBackend>(s: &mut Subject<B>) {
    let name = s.name.clone();
    let (u0, step, mid) = (s.scenario.plant.u0, s.step_u, mid(s));
    if field(s).is_some() {
        let mut b = s.fresh();
        let probe = field(s).expect("a field subject");
        tick(&name, &mut b, 0, u0);
        b.command_ready(0, step);
        await_written(
            &name,
            probe,
            step,
            "after command_ready(0, step_u), before tick 1",
        );
        let m = tick(&name, &mut b, 1, step);
        assert!(written_as(step, m.u_applied), "{name}: tick 1: {m:?}");
        await_written(&name, probe, step, "after tick(1, step_u)");
        b.command_ready(1, mid);
        await_written(&name, probe, mid, "after command_ready(1, mid)");
        // The guard held u0 instead (or clamped): the tick's value is what stays.
        let m = tick(&name, &mut b, 2, u0);
        assert!(
            written_as(u0, m.u_applied),
            "{name}: tick(2, u0) after command_ready(1, mid) reports {}",
            m.u_applied
        );
        await_written(
            &name,
            probe,
            u0,
            "after command_ready(1, mid) then tick(2, u0)",
        );
        return;
    }
    let inputs = [u0, step, mid, step, u0, mid, mid, step];
    let mut plain = s.fresh();
    let mut announced = s.fresh();
    let mut overridden = s.fresh();
    for (k, &u) in inputs.iter().enumerate() {
        let k = k as u64;
        if k > 0 {
            announced.command_ready(k - 1, u);
            overridden.command_ready(k - 1, u + (step - u0));
        }
        let p = tick(&name, &mut plain, k, u);
        let a = tick(&name, &mut announced, k, u);
        let o = tick(&name, &mut overridden, k, u);
        assert!(
            same(&p, &a),
            "{name}: tick {k}: command_ready changed the model: {a:?} vs {p:?}"
        );
        assert!(
            same(&p, &o),
            "{name}: tick {k}: command_ready's value, not the tick's u_prev, was applied: \
             {o:?} vs {p:?}"
        );
    }
}

/// Through the loop: a controller that answers ticks 0..3, then goes silent; the watchdog
/// (2 periods, safe value = the midpoint) puts its safe value on the plant.
pub fn safe_value<B: ProcessBackend>(s: &mut Subject<B>) {
    let name = s.name.clone();
    let (u0, step, safe) = (s.scenario.plant.u0, s.step_u, mid(s));
    let samples = 12;
    let answered = 3;
    let cfg = PlantLoopConfig {
        samples,
        u0,
        timing: Timing::Clocked(Clocked {
            period_ns: 1_000_000,
            guard_ns: 100_000,
            spin_ns: 0,
            lead_ns: 1_000_000,
            overrun: OverrunPolicy::Slip,
        }),
        watchdog: WatchdogSpec {
            periods: 2,
            safe_value: Some(safe),
            hold: false,
        },
        u_range: [f64::NEG_INFINITY, f64::INFINITY],
    };
    let clock = ManualClock::new(1_000_000_000);
    let bus = ScriptedBus::new(
        clock.clone(),
        50_000,
        Rc::new(move |k| (k < answered).then_some(step)),
    );
    let mut lp = PlantLoop::new(
        Recorder::new(s.fresh()),
        bus.clone(),
        bus.clone(),
        clock,
        Box::new(|| false),
        cfg,
    );
    let outcome = lp.run();
    assert!(
        matches!(outcome, Ok(Outcome::Done)),
        "{name}: the loop ended with {outcome:?}"
    );
    let (rec, _, _) = lp.into_parts();
    let log = bus.log.borrow();
    // The loop's calls: ticks 0..samples in order, each answered command announced first.
    let ticks: Vec<(u64, f64)> = rec
        .calls
        .iter()
        .filter_map(|c| match *c {
            Call::Tick { k, u_prev } => Some((k, u_prev)),
            Call::CommandReady { .. } => None,
        })
        .collect();
    assert_eq!(
        ticks.iter().map(|t| t.0).collect::<Vec<_>>(),
        (0..samples).collect::<Vec<_>>(),
        "{name}: the loop's ticks"
    );
    for j in 0..answered {
        let at = rec
            .calls
            .iter()
            .position(|c| *c == Call::CommandReady { k: j, u: step });
        let before = rec
            .calls
            .iter()
            .position(|c| matches!(c, Call::Tick { k, .. } if *k == j + 1));
        assert!(
            at.is_some() && at < before,
            "{name}: command_ready({j}, {step}) before tick {}: {:?}",
            j + 1,
            rec.calls
        );
    }
    let safe_samples: Vec<_> = log
        .samples
        .iter()
        .filter(|x| x.flags & sensor_flags::SAFE_STATE != 0)
        .collect();
    assert!(
        !safe_samples.is_empty(),
        "{name}: the watchdog never tripped: {:?}",
        log.samples
    );
    for x in &safe_samples {
        let given = ticks[x.k as usize].1;
        assert_eq!(
            given, safe,
            "{name}: tick {} in the safe state was given {given}",
            x.k
        );
        assert!(
            written_as(safe, x.u_applied),
            "{name}: tick {} in the safe state reports u_applied = {}",
            x.k,
            x.u_applied
        );
    }
    let backend = rec.inner;
    match &s.kind {
        Kind::Field(probe) => {
            await_written(&name, probe, safe, "after the watchdog tripped");
            drop(backend);
        }
        Kind::Model => {
            // The published y is the model's answer to exactly the inputs given.
            drop(backend);
            let mut replay = s.fresh();
            for (&(k, u), x) in ticks.iter().zip(log.samples.iter()) {
                let m = tick(&name, &mut replay, k, u);
                assert_eq!(
                    (m.y.to_bits(), m.u_applied.to_bits()),
                    (x.y.to_bits(), x.u_applied.to_bits()),
                    "{name}: tick {k}: the loop published {x:?}, a replay gives {m:?}"
                );
            }
        }
    }
}

/// `last_work_ns` within the tick's wall time; a model's measurements finite and `GOOD`.
pub fn time_reporting<B: ProcessBackend>(s: &mut Subject<B>) {
    let name = s.name.clone();
    let (u0, step) = (s.scenario.plant.u0, s.step_u);
    let model = matches!(s.kind, Kind::Model);
    let mut b = s.fresh();
    assert_eq!(
        b.last_work_ns(),
        0,
        "{name}: last_work_ns() before any tick"
    );
    for k in 0..TICKS {
        let u = if k % 2 == 0 { u0 } else { step };
        let t0 = Instant::now();
        let m = tick(&name, &mut b, k, u);
        let wall = u64::try_from(t0.elapsed().as_nanos()).unwrap_or(u64::MAX);
        let work = b.last_work_ns();
        // A microsecond for the two clocks' readings.
        assert!(
            work <= wall + 1_000,
            "{name}: tick {k}: last_work_ns() = {work} ns, but the tick took {wall} ns"
        );
        assert_eq!(m.k, k, "{name}");
        if model {
            assert!(
                m.y.is_finite() && m.quality == quality::GOOD,
                "{name}: tick {k}: {m:?}"
            );
        }
    }
}

/// Divergence at the tick it happens, with its time; a lost device, an implausible one.
pub fn failure_reporting<B: ProcessBackend>(s: &mut Subject<B>) {
    if field(s).is_some() {
        return lost_device(s);
    }
    let name = s.name.clone();
    let (ts, u0, step) = (s.scenario.ts, s.scenario.plant.u0, s.step_u);
    // The nominal run under step_u, and a bound halfway to its largest excursion.
    let mut b = s.fresh();
    let nominal: Vec<Measurement> = (0..DIVERGE_WITHIN)
        .map(|k| tick(&name, &mut b, k, if k == 0 { u0 } else { step }))
        .collect();
    drop(b);
    let x0 = nominal[0].x[1];
    let far = nominal
        .iter()
        .map(|m| m.x[1])
        .max_by(|a, b| (a - x0).abs().total_cmp(&(b - x0).abs()))
        .expect("a run");
    assert!(far != x0, "{name}: step_u = {step} does not move the model");
    let bound = x0 + 0.5 * (far - x0);
    let range = if far > x0 {
        [f64::MIN, bound]
    } else {
        [bound, f64::MAX]
    };
    let outside = |v: f64| !(range[0] <= v && v <= range[1]);
    let first = nominal
        .iter()
        .position(|m| outside(m.x[1]))
        .expect("the excursion passes its own midpoint") as u64;
    let mut b = s.fresh_with(|sc| sc.plant.x2_range = range);
    for k in 0..first {
        let m = tick(&name, &mut b, k, if k == 0 { u0 } else { step });
        assert!(
            same(&m, &nominal[k as usize]),
            "{name}: tick {k} inside the range differs from the nominal run"
        );
    }
    let m = &nominal[first as usize];
    match b.tick(first, step) {
        Err(PlantError::Diverged { k, t_s, reason }) => {
            assert_eq!(k, first, "{name}: diverged at the wrong tick: {reason}");
            let t = first as f64 * ts;
            assert!(
                (t_s - t).abs() <= 1e-9 * t.max(1.0),
                "{name}: diverged at k = {k} says t = {t_s} s, not k·Ts = {t} s"
            );
        }
        other => panic!(
            "{name}: tick {first}: the model's output {} left plant.x2_range {range:?}, but the \
             tick gave {other:?}",
            m.x[1]
        ),
    }
    assert!(
        matches!(b.tick(first + 1, step), Err(PlantError::Diverged { .. })),
        "{name}: a diverged model must stay diverged"
    );
}

/// The device lost, back, and implausible.
fn lost_device<B: ProcessBackend>(s: &mut Subject<B>) {
    let name = s.name.clone();
    let (u0, y0) = (s.scenario.plant.u0, s.scenario.plant.x0[1]);
    let mut b = s.fresh();
    let Kind::Field(probe) = &mut s.kind else {
        unreachable!("a field subject")
    };
    let mut k = 0;
    let t0 = Instant::now();
    // Read once good, then once more: the last good y before the loss.
    let mut goods = 0;
    let mut last_good = f64::NAN;
    while goods < 2 {
        let m = tick(&name, &mut b, k, u0);
        k += 1;
        if m.quality == quality::GOOD {
            goods += 1;
            last_good = m.y;
            continue;
        }
        goods = 0;
        assert!(
            t0.elapsed() < probe.reconnect_within,
            "{name}: no good read from the live device within {:?}: {m:?}",
            probe.reconnect_within
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    b.log();
    (probe.lose)();
    let mut said = Vec::new();
    for _ in 0..5 {
        let t0 = Instant::now();
        let r = b.tick(k, u0);
        let took = t0.elapsed();
        // The loop forwards the backend's log after every tick: it must drain.
        said.extend(b.log());
        assert!(b.log().is_empty(), "{name}: log() repeats its lines");
        let m = r.unwrap_or_else(|e| panic!("{name}: tick {k} of a lost device is an error: {e}"));
        assert!(
            took <= probe.tick_budget,
            "{name}: tick {k} of a lost device took {took:?} (budget {:?})",
            probe.tick_budget
        );
        assert!(
            m.quality & quality::BAD_READ != 0,
            "{name}: tick {k} of a lost device: {m:?}"
        );
        assert_eq!(
            m.y.to_bits(),
            last_good.to_bits(),
            "{name}: tick {k} of a lost device must repeat the last good y {last_good}"
        );
        k += 1;
    }
    assert!(
        !said.is_empty(),
        "{name}: the loss of the device is not in the process log"
    );
    (probe.restore)();
    let t0 = Instant::now();
    loop {
        let m = tick(&name, &mut b, k, u0);
        k += 1;
        if m.quality == quality::GOOD {
            break;
        }
        assert!(
            t0.elapsed() < probe.reconnect_within,
            "{name}: the restored device was not read within {:?}: {m:?}",
            probe.reconnect_within
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    drop(b);
    // Nothing the device says is plausible: OUT_OF_RANGE, y0 repeated.
    let mut b = s.fresh_with(|sc| sc.plant.x2_range = [1e300, f64::MAX]);
    let Kind::Field(probe) = &s.kind else {
        unreachable!("a field subject")
    };
    let t0 = Instant::now();
    let mut k = 0;
    loop {
        let m = tick(&name, &mut b, k, u0);
        k += 1;
        assert_ne!(
            m.quality,
            quality::GOOD,
            "{name}: an implausible y is good: {m:?}"
        );
        assert_eq!(
            m.y.to_bits(),
            y0.to_bits(),
            "{name}: before any good read y must be plant.x0[1]: {m:?}"
        );
        if m.quality & quality::OUT_OF_RANGE != 0 {
            break;
        }
        assert!(
            t0.elapsed() < probe.reconnect_within,
            "{name}: no reading flagged OUT_OF_RANGE: {m:?}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
}

/// `finish` writes its report (or nothing) and fails cleanly; drop releases.
pub fn shutdown<B: ProcessBackend>(s: &mut Subject<B>) {
    let name = s.name.clone();
    let u0 = s.scenario.plant.u0;
    let dir = tempfile::Builder::new()
        .prefix("hil-conformance")
        .tempdir()
        .expect("a scratch directory");
    let mut b = s.fresh();
    for k in 0..3 {
        tick(&name, &mut b, k, u0);
    }
    b.finish(None)
        .unwrap_or_else(|e| panic!("{name}: finish(None): {e}"));
    let out = dir.path().join("run");
    b.finish(Some(&out))
        .unwrap_or_else(|e| panic!("{name}: finish({}): {e}", out.display()));
    let listed = |d: &std::path::Path| -> Vec<String> {
        std::fs::read_dir(d)
            .map(|r| {
                r.flatten()
                    .map(|e| e.file_name().to_string_lossy().into_owned())
                    .collect()
            })
            .unwrap_or_default()
    };
    match s.report_file {
        Some(file) => {
            let p = out.join(file);
            let text = std::fs::read_to_string(&p)
                .unwrap_or_else(|e| panic!("{name}: finish wrote no {}: {e}", p.display()));
            if let Err(e) = serde_json::from_str::<serde_json::Value>(&text) {
                panic!("{name}: {} is not JSON: {e}\n{text}", p.display());
            }
            // Where it cannot be written: an error, not a panic.
            let blocker = dir.path().join("a-file");
            std::fs::write(&blocker, "").expect("a file");
            let r = b.finish(Some(&blocker.join("run")));
            assert!(
                matches!(r, Err(crate::process::FinishError::Write { .. })),
                "{name}: finish into a path under a file gave {r:?}"
            );
        }
        None => assert!(
            listed(&out).is_empty(),
            "{name}: finish wrote {:?}, but the subject has no report",
            listed(&out)
        ),
    }
    // Drop releases what the backend held.
    if let Some(release) = &s.release {
        let held = release(&b);
        assert!(
            held().is_some(),
            "{name}: the release probe sees nothing held by a live backend"
        );
        drop(b);
        let t0 = Instant::now();
        while let Some(what) = held() {
            assert!(
                t0.elapsed() < RELEASE_WITHIN,
                "{name}: {what} still held {RELEASE_WITHIN:?} after the drop"
            );
            std::thread::sleep(Duration::from_millis(20));
        }
    } else {
        drop(b);
    }
    // A model's report after a divergence (the run ends there; the report is still due).
    if matches!(s.kind, Kind::Model) {
        // A non-finite input (the loop never gives one: the guard) diverges every model.
        let mut b = s.fresh();
        tick(&name, &mut b, 0, u0);
        let r = b.tick(1, f64::NAN);
        assert!(
            matches!(r, Err(PlantError::Diverged { .. })),
            "{name}: tick(1, NaN) gave {r:?}"
        );
        let out = dir.path().join("diverged");
        b.finish(Some(&out))
            .unwrap_or_else(|e| panic!("{name}: finish after a divergence: {e}"));
        if let Some(file) = s.report_file {
            assert!(
                out.join(file).is_file(),
                "{name}: no {file} after a divergence"
            );
        }
    }
}
