//! `hil soak --chaos SEED`: faults injected at seeded random times into a running stack,
//! and what each one cost.
//!
//! The faults: SIGKILL of the controller (the supervisor restarts it), SIGSTOP of the plant
//! for a few periods then SIGCONT, and a burst of malformed setpoints (NaN, ±inf, ±1e300:
//! outside `plant.x2_range`) published on the stack's setpoint service, each of which the
//! controller refuses and counts. The plan is drawn from the seed
//! alone (same seed, same kinds at the same offsets); the injector logs the CLOCK_MONOTONIC
//! time of each fault's start and end. After the run, [`Fault::measure`] finds in
//! `samples.bin` the tick at which each fault happened and its recovery: the time from the
//! fault's end to the first command the controller sent after it, i.e. until the loop ran
//! again.

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use hil_common::clock::now_ns;
use hil_common::samples::Setpoint;
use hil_common::services::StackNames;
use hil_common::transport::Transport;
use hil_monitor::record::{RecordReader, Sample};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use serde::Serialize;

/// Values of a malformed-setpoint burst, in order.
pub const MALFORMED: [f64; 5] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300];

/// Controller kills per soak: fewer than the default restart policy's 3 restarts.
pub const CONTROLLER_KILLS: usize = 2;

/// What a fault does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// SIGKILL of `hil-controller`.
    KillController,
    /// SIGSTOP of `hil-plant` for `periods` periods, then SIGCONT.
    StopPlant {
        /// Periods stopped.
        periods: u32,
    },
    /// One setpoint of each of [`MALFORMED`].
    MalformedSetpoints,
}

/// One fault: planned, injected, measured.
#[derive(Debug, Clone, Serialize)]
pub struct Fault {
    /// What it does.
    pub kind: FaultKind,
    /// Planned offset from the start of the soak, s.
    pub at_s: f64,
    /// Start and end of the injection, CLOCK_MONOTONIC ns (0: not injected).
    pub start_ns: u64,
    /// End of the injection (SIGCONT, last setpoint, the kill), CLOCK_MONOTONIC ns.
    pub end_ns: u64,
    /// The pid it hit, if it signalled one.
    pub pid: Option<i32>,
    /// Why it could not be injected, if it was not.
    pub skipped: Option<String>,
    /// The plant's tick when it started (the last sensor sample published before it).
    pub tick: Option<u64>,
    /// From its end to the first command sent after it, s (null: the loop never resumed).
    pub recovery_s: Option<f64>,
}

/// The seeded plan for a soak of `duration`: the faults in order of time, between 15 %
/// and 85 % of the run, at least 1 s apart where the duration allows.
pub fn plan(seed: u64, duration: Duration) -> Vec<Fault> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut kinds = vec![FaultKind::KillController; CONTROLLER_KILLS];
    for _ in 0..2 {
        let periods = 3 + (rng.next_u64() % 8) as u32;
        kinds.push(FaultKind::StopPlant { periods });
        kinds.push(FaultKind::MalformedSetpoints);
    }
    // Shuffle the kinds, then spread them over slots so that no two overlap.
    for i in (1..kinds.len()).rev() {
        let j = (rng.next_u64() % (i as u64 + 1)) as usize;
        kinds.swap(i, j);
    }
    let d = duration.as_secs_f64();
    let (lo, hi) = (0.15 * d, 0.85 * d);
    let slot = (hi - lo) / kinds.len() as f64;
    kinds
        .into_iter()
        .enumerate()
        .map(|(i, kind)| {
            let jitter = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            Fault {
                kind,
                at_s: lo + slot * (i as f64 + 0.2 + 0.6 * jitter),
                start_ns: 0,
                end_ns: 0,
                pid: None,
                skipped: None,
                tick: None,
                recovery_s: None,
            }
        })
        .collect()
}

fn signal(pid: i32, sig: i32) {
    // SAFETY: kill(2) on a process of the soak's own stack, found by its command line.
    unsafe { libc::kill(pid, sig) };
}

/// Inject `faults` into stack `names` (processes found with `find`), `period` per tick,
/// timed from `t0`; stops early when `stop` is set. Returns the faults with their times.
pub fn inject(
    mut faults: Vec<Fault>,
    names: &StackNames,
    period: Duration,
    t0: Instant,
    stop: &Arc<AtomicBool>,
    find: &dyn Fn(&str) -> Option<i32>,
) -> Vec<Fault> {
    for f in &mut faults {
        let at = t0 + Duration::from_secs_f64(f.at_s);
        while Instant::now() < at {
            if stop.load(Ordering::Relaxed) {
                f.skipped = Some("the run ended first".into());
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        if f.skipped.is_some() {
            continue;
        }
        match f.kind {
            FaultKind::KillController => match find("hil-controller") {
                Some(pid) => {
                    f.start_ns = now_ns();
                    signal(pid, libc::SIGKILL);
                    f.end_ns = now_ns();
                    f.pid = Some(pid);
                }
                None => f.skipped = Some("no controller running".into()),
            },
            FaultKind::StopPlant { periods } => match find("hil-plant") {
                Some(pid) => {
                    f.start_ns = now_ns();
                    signal(pid, libc::SIGSTOP);
                    std::thread::sleep(period * periods);
                    signal(pid, libc::SIGCONT);
                    f.end_ns = now_ns();
                    f.pid = Some(pid);
                }
                None => f.skipped = Some("no plant running".into()),
            },
            FaultKind::MalformedSetpoints => {
                f.start_ns = now_ns();
                if let Err(e) = send_malformed(names) {
                    f.skipped = Some(format!("setpoints not sent: {e}"));
                }
                f.end_ns = f.start_ns;
            }
        }
    }
    faults
}

fn send_malformed(names: &StackNames) -> Result<(), hil_common::transport::TransportError> {
    let t = Transport::open(names, "chaos")?;
    let mut tx = t.setpoint_sender()?;
    for value in MALFORMED {
        tx.send(Setpoint {
            seq: 0,
            t_ns: now_ns(),
            value,
            hold: hil_common::samples::setpoint_hold::UNTIL_NEXT_STEP,
        })?;
    }
    // Subscribers attach to a new publisher lazily (at their next receive): keep it until
    // the controller and the monitor, which receive every tick, have taken the burst.
    std::thread::sleep(SETPOINT_HOLD);
    Ok(())
}

/// How long the setpoint publisher of a burst stays after it (see `hil setpoint`).
const SETPOINT_HOLD: Duration = Duration::from_millis(300);

impl Fault {
    /// Fill in `tick` and `recovery_s` of every injected fault from `samples.bin`.
    pub fn measure(faults: &mut [Fault], samples_bin: &Path) {
        let Ok(reader) = RecordReader::open(samples_bin) else {
            return;
        };
        let mut sensors: Vec<(u64, u64)> = Vec::new(); // (t_pub_ns, k)
        let mut commands: Vec<u64> = Vec::new(); // t_send_ns
        for r in reader.map_while(Result::ok) {
            match r.sample {
                Sample::Sensor(s) => sensors.push((s.t_pub_ns, s.k)),
                Sample::Command(c) => commands.push(c.t_send_ns),
                _ => {}
            }
        }
        sensors.sort_unstable();
        commands.sort_unstable();
        for f in faults.iter_mut().filter(|f| f.start_ns != 0) {
            let i = sensors.partition_point(|&(t, _)| t <= f.start_ns);
            f.tick = i.checked_sub(1).map(|i| sensors[i].1);
            let j = commands.partition_point(|&t| t <= f.end_ns);
            f.recovery_s = commands.get(j).map(|&t| (t - f.end_ns) as f64 / 1e9);
        }
    }

    /// `kill-controller`, `stop-plant (5 periods)`, `malformed-setpoints`.
    pub fn label(&self) -> String {
        match self.kind {
            FaultKind::KillController => "kill-controller".into(),
            FaultKind::StopPlant { periods } => format!("stop-plant ({periods} periods)"),
            FaultKind::MalformedSetpoints => "malformed-setpoints".into(),
        }
    }
}

/// The `## Chaos` section of soak.md.
pub fn markdown(seed: u64, faults: &[Fault]) -> String {
    let mut s = format!(
        "## Chaos (seed {seed})\n\n| fault | at (s) | tick | pid | recovery (ms) | note |\n|---|---:|---:|---:|---:|---|\n"
    );
    for f in faults {
        s.push_str(&format!(
            "| {} | {:.3} | {} | {} | {} | {} |\n",
            f.label(),
            f.at_s,
            f.tick.map_or("-".into(), |k| k.to_string()),
            f.pid.map_or("-".into(), |p| p.to_string()),
            f.recovery_s
                .map_or("never".into(), |r| format!("{:.1}", r * 1e3)),
            f.skipped.as_deref().unwrap_or("")
        ));
    }
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_plan_follows_the_seed_and_spreads_every_kind() {
        let a = plan(7, Duration::from_secs(20));
        let b = plan(7, Duration::from_secs(20));
        let c = plan(8, Duration::from_secs(20));
        let key = |p: &[Fault]| {
            p.iter()
                .map(|f| (f.label(), f.at_s.to_bits()))
                .collect::<Vec<_>>()
        };
        assert_eq!(key(&a), key(&b));
        assert_ne!(key(&a), key(&c));
        assert_eq!(a.len(), CONTROLLER_KILLS + 4);
        assert!(a.windows(2).all(|w| w[1].at_s - w[0].at_s > 0.0));
        assert!(a.iter().all(|f| f.at_s >= 3.0 && f.at_s <= 17.0));
        for kind in ["kill-controller", "stop-plant", "malformed-setpoints"] {
            assert!(a.iter().any(|f| f.label().starts_with(kind)), "{kind}");
        }
    }
}
