//! `hil soak --chaos SEED`: faults injected at seeded random times into a running stack,
//! and what each one cost.
//!
//! The faults: SIGKILL of the controller (the supervisor restarts it), SIGKILL of the
//! monitor (the supervisor restarts it with `--resume`: it continues the same
//! `samples.bin`), SIGSTOP of the plant for a few periods then SIGCONT, and a burst of
//! malformed setpoints (NaN, ±inf, ±1e300: outside `plant.setpoint_range`) published on the
//! stack's setpoint service, each of which the controller refuses and counts. When the
//! plant is a Modbus bridge, also: the device restarted (killed and started again on its
//! port, with `--chaos-device CMD`: [`device`]), the link dropped (every connection reset
//! under the bridge) and the link stalled for a few periods ([`link`]). The plan is drawn
//! from the seed alone (same seed and plant kind, same kinds at the same offsets); the
//! injector logs the CLOCK_MONOTONIC time of each fault's start and end. After the run,
//! [`Fault::measure`] finds in `samples.bin` the tick at which each fault happened and its
//! recovery, from the fault's end: to the first command the controller sent after it (the
//! loop ran again); for a monitor kill, to the first sample the restarted monitor recorded;
//! for a Modbus fault, to the first good exchange with the device (a sensor sample read
//! with quality GOOD).

pub mod device;
pub mod link;

use std::path::Path;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use hil_common::clock::now_ns;
use hil_common::samples::Setpoint;
use hil_common::services::{ServiceId, StackNames};
use hil_common::transport::{Transport, missing_services};
use hil_monitor::record::{RecordReader, Sample};
use rand_chacha::ChaCha8Rng;
use rand_chacha::rand_core::{Rng, SeedableRng};
use serde::Serialize;

/// Values of a malformed-setpoint burst, in order.
pub const MALFORMED: [f64; 5] = [f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 1e300, -1e300];

/// Controller kills per soak: fewer than the default restart policy's 3 restarts.
pub const CONTROLLER_KILLS: usize = 2;

/// Monitor kills per soak: fewer than [`MONITOR_RESTART`]'s restarts.
pub const MONITOR_KILLS: usize = 2;

/// The monitor's restart policy during a chaos soak (a monitor is not restarted otherwise):
/// 3 restarts, 0.1 s backoff doubled after each.
pub const MONITOR_RESTART: hil_common::launchfile::RestartPolicy =
    hil_common::launchfile::RestartPolicy {
        on_failure: true,
        max_restarts: 3,
        backoff_s: 0.1,
    };

/// What a fault does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FaultKind {
    /// SIGKILL of `hil-controller`.
    KillController,
    /// SIGKILL of `hil-monitor`.
    KillMonitor,
    /// SIGSTOP of `hil-plant` for `periods` periods, then SIGCONT.
    StopPlant {
        /// Periods stopped.
        periods: u32,
    },
    /// One setpoint of each of [`MALFORMED`].
    MalformedSetpoints,
    /// The Modbus device killed (SIGKILL of its process group) and started again on its
    /// port; the fault ends when it accepts connections again.
    RestartDevice,
    /// Every connection between the bridge and the device reset at once.
    DropLink,
    /// The link between the bridge and the device holds every byte for `periods` periods.
    StallLink {
        /// Periods stalled.
        periods: u32,
    },
}

impl FaultKind {
    /// A fault of the Modbus link or device: recovered at the first good exchange.
    pub fn is_modbus(self) -> bool {
        matches!(
            self,
            FaultKind::RestartDevice | FaultKind::DropLink | FaultKind::StallLink { .. }
        )
    }
}

/// One fault: planned, injected, measured.
#[derive(Debug, Clone, Serialize)]
pub struct Fault {
    /// What it does.
    pub kind: FaultKind,
    /// Planned offset from the start of the loop (the plant ready), s.
    pub at_s: f64,
    /// Start and end of the injection, CLOCK_MONOTONIC ns (0: not injected).
    pub start_ns: u64,
    /// End of the injection (SIGCONT, last setpoint, the kill, the restarted device
    /// accepting connections, the end of a stall), CLOCK_MONOTONIC ns.
    pub end_ns: u64,
    /// The pid it hit, if it signalled one.
    pub pid: Option<i32>,
    /// Why it could not be injected, if it was not.
    pub skipped: Option<String>,
    /// The plant's tick when it started (the last sensor sample published before it).
    pub tick: Option<u64>,
    /// From its end to the first command sent after it (monitor kill: the first sample
    /// recorded; Modbus fault: the first good exchange), s (null: never).
    pub recovery_s: Option<f64>,
}

/// The seeded plan for a soak of `duration`: the faults in order of time, between 15 %
/// and 85 % of the run, at least 1 s apart where the duration allows; with `modbus` (the
/// plant is a bridge) the device and link faults too.
pub fn plan(seed: u64, duration: Duration, modbus: bool) -> Vec<Fault> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut kinds = vec![FaultKind::KillController; CONTROLLER_KILLS];
    kinds.extend([FaultKind::KillMonitor; MONITOR_KILLS]);
    for _ in 0..2 {
        let periods = 3 + (rng.next_u64() % 8) as u32;
        kinds.push(FaultKind::StopPlant { periods });
        kinds.push(FaultKind::MalformedSetpoints);
    }
    if modbus {
        let periods = 3 + (rng.next_u64() % 8) as u32;
        kinds.extend([
            FaultKind::RestartDevice,
            FaultKind::DropLink,
            FaultKind::StallLink { periods },
        ]);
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
            Fault::planned(kind, lo + slot * (i as f64 + 0.2 + 0.6 * jitter))
        })
        .collect()
}

/// How long `drop-link` waits for the bridge to be connected before it gives up.
const DROP_WAIT: Duration = Duration::from_secs(2);

/// What chaos can do to a Modbus plant: its link (always, through the relay) and its
/// device (with `--chaos-device`).
#[derive(Debug)]
pub struct ModbusChaos {
    /// The relay the bridge talks through.
    pub relay: link::LinkRelay,
    /// The device's process, if the soak started it.
    pub device: Option<device::DeviceProcess>,
}

/// Where the faults go: the stack, its period, its processes, the Modbus link if any.
pub struct Target<'a> {
    /// The stack's names.
    pub names: &'a StackNames,
    /// The wall-clock period of one tick.
    pub period: Duration,
    /// The live process of a role (`hil-controller`, ...), by its binary's name.
    pub find: &'a dyn Fn(&str) -> Option<i32>,
    /// The Modbus link and device (the plant is a bridge).
    pub modbus: Option<&'a mut ModbusChaos>,
}

fn signal(pid: i32, sig: i32) {
    // SAFETY: kill(2) on a process of the soak's own stack, found by its command line.
    unsafe { libc::kill(pid, sig) };
}

/// Inject `faults` into `target`, timed from the moment its loop runs (the plant's
/// readiness mark); stops early when `stop` is set. Returns the faults with their times.
pub fn inject(mut faults: Vec<Fault>, target: &mut Target, stop: &Arc<AtomicBool>) -> Vec<Fault> {
    let period = target.period;
    let mut plant_seen = false;
    // The plan's clock starts with the loop: a start-up slowed by a loaded host would
    // otherwise eat into the first slot, and a monitor killed before it was ready fails
    // the run instead of testing its restart.
    let ready = [ServiceId::Ready("plant".into())];
    while !missing_services(target.names, &ready).is_ok_and(|m| m.is_empty()) {
        if stop.load(Ordering::Relaxed) {
            for f in &mut faults {
                f.skipped = Some("the run ended before its loop started".into());
            }
            return faults;
        }
        std::thread::sleep(Duration::from_millis(5));
    }
    let t0 = Instant::now();
    for f in &mut faults {
        let at = t0 + Duration::from_secs_f64(f.at_s);
        while Instant::now() < at {
            if stop.load(Ordering::Relaxed) {
                f.skipped = Some("the run ended first".into());
                break;
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        // A fault can come late (a slow one before it, a loaded host): once the plant has
        // ended, the run is over, and a monitor killed while it writes the report would
        // cost the run its report rather than test its recovery.
        if f.skipped.is_none() {
            match (target.find)("hil-plant") {
                Some(_) => plant_seen = true,
                None if plant_seen => f.skipped = Some("the run ended first".into()),
                None => {}
            }
        }
        if f.skipped.is_some() {
            continue;
        }
        let kill = |f: &mut Fault, name: &str| match (target.find)(name) {
            Some(pid) => {
                f.start_ns = now_ns();
                signal(pid, libc::SIGKILL);
                f.end_ns = now_ns();
                f.pid = Some(pid);
            }
            None => f.skipped = Some(format!("no {name} running")),
        };
        match f.kind {
            FaultKind::KillController => kill(f, "hil-controller"),
            FaultKind::KillMonitor => kill(f, "hil-monitor"),
            FaultKind::StopPlant { periods } => match (target.find)("hil-plant") {
                Some(pid) => {
                    f.start_ns = now_ns();
                    signal(pid, libc::SIGSTOP);
                    std::thread::sleep(period * periods);
                    signal(pid, libc::SIGCONT);
                    f.end_ns = now_ns();
                    f.pid = Some(pid);
                }
                None => f.skipped = Some("no hil-plant running".into()),
            },
            FaultKind::MalformedSetpoints => {
                f.start_ns = now_ns();
                if let Err(e) = send_malformed(target.names) {
                    f.skipped = Some(format!("setpoints not sent: {e}"));
                }
                f.end_ns = f.start_ns;
            }
            FaultKind::RestartDevice | FaultKind::DropLink | FaultKind::StallLink { .. } => {
                match target.modbus.as_deref_mut() {
                    Some(m) => modbus_fault(f, m, period),
                    None => f.skipped = Some("the plant is not a Modbus bridge".into()),
                }
            }
        }
    }
    faults
}

fn modbus_fault(f: &mut Fault, m: &mut ModbusChaos, period: Duration) {
    match f.kind {
        FaultKind::RestartDevice => match &mut m.device {
            Some(d) => {
                f.pid = d.pid();
                f.start_ns = now_ns();
                if let Err(e) = d.restart() {
                    f.skipped = Some(format!("the device did not come back: {e}"));
                }
                f.end_ns = now_ns();
            }
            None => {
                f.skipped =
                    Some("no --chaos-device: hil soak has no device process to restart".into())
            }
        },
        FaultKind::DropLink => {
            // A bridge between two connections (its reconnect backoff after a timeout on a
            // busy host) has nothing to drop: wait a little for it to be connected.
            let t0 = Instant::now();
            while m.relay.open() == 0 && t0.elapsed() < DROP_WAIT {
                std::thread::sleep(Duration::from_millis(5));
            }
            f.start_ns = now_ns();
            if m.relay.drop_all() == 0 {
                f.skipped = Some("no connection to drop (the bridge was not connected)".into());
            }
            f.end_ns = now_ns();
        }
        FaultKind::StallLink { periods } => {
            f.start_ns = now_ns();
            m.relay.stall(period * periods);
            std::thread::sleep(period * periods);
            f.end_ns = now_ns();
        }
        _ => {}
    }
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
    /// `kind` planned at `at_s` s after the loop starts, not injected yet.
    pub fn planned(kind: FaultKind, at_s: f64) -> Self {
        Self {
            kind,
            at_s,
            start_ns: 0,
            end_ns: 0,
            pid: None,
            skipped: None,
            tick: None,
            recovery_s: None,
        }
    }

    /// Fill in `tick` and `recovery_s` of every injected fault from `samples.bin`.
    pub fn measure(faults: &mut [Fault], samples_bin: &Path) {
        let Ok(reader) = RecordReader::open(samples_bin) else {
            return;
        };
        let mut sensors: Vec<(u64, u64)> = Vec::new(); // (t_pub_ns, k)
        let mut good: Vec<u64> = Vec::new(); // t_pub_ns of sensor samples read GOOD
        let mut commands: Vec<u64> = Vec::new(); // t_send_ns
        let mut received: Vec<u64> = Vec::new(); // t_recv_ns of every record
        for r in reader.map_while(Result::ok) {
            received.push(r.t_recv_ns);
            match r.sample {
                Sample::Sensor(s) => {
                    sensors.push((s.t_pub_ns, s.k));
                    if s.quality == hil_common::samples::quality::GOOD {
                        good.push(s.t_pub_ns);
                    }
                }
                Sample::Command(c) => commands.push(c.t_send_ns),
                _ => {}
            }
        }
        sensors.sort_unstable();
        for v in [&mut good, &mut commands, &mut received] {
            v.sort_unstable();
        }
        let first_after = |v: &[u64], t: u64| {
            let j = v.partition_point(|&x| x <= t);
            v.get(j).map(|&x| (x - t) as f64 / 1e9)
        };
        for f in faults.iter_mut().filter(|f| f.start_ns != 0) {
            let i = sensors.partition_point(|&(t, _)| t <= f.start_ns);
            f.tick = i.checked_sub(1).map(|i| sensors[i].1);
            f.recovery_s = match f.kind {
                FaultKind::KillMonitor => first_after(&received, f.end_ns),
                k if k.is_modbus() => first_after(&good, f.end_ns),
                _ => first_after(&commands, f.end_ns),
            };
        }
    }

    /// `kill-controller`, `kill-monitor`, `stop-plant (5 periods)`, `malformed-setpoints`,
    /// `restart-device`, `drop-link`, `stall-link (4 periods)`.
    pub fn label(&self) -> String {
        match self.kind {
            FaultKind::KillController => "kill-controller".into(),
            FaultKind::KillMonitor => "kill-monitor".into(),
            FaultKind::StopPlant { periods } => format!("stop-plant ({periods} periods)"),
            FaultKind::MalformedSetpoints => "malformed-setpoints".into(),
            FaultKind::RestartDevice => "restart-device".into(),
            FaultKind::DropLink => "drop-link".into(),
            FaultKind::StallLink { periods } => format!("stall-link ({periods} periods)"),
        }
    }
}

/// The `## Chaos` section of soak.md.
pub fn markdown(seed: u64, faults: &[Fault]) -> String {
    let mut s = format!(
        "## Chaos (seed {seed})\n\n| fault | at (s) | lasted (ms) | tick | pid | recovery (ms) | note |\n|---|---:|---:|---:|---:|---:|---|\n"
    );
    for f in faults {
        s.push_str(&format!(
            "| {} | {:.3} | {:.1} | {} | {} | {} | {} |\n",
            f.label(),
            f.at_s,
            f.end_ns.saturating_sub(f.start_ns) as f64 / 1e6,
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
        let a = plan(7, Duration::from_secs(20), false);
        let b = plan(7, Duration::from_secs(20), false);
        let c = plan(8, Duration::from_secs(20), false);
        let key = |p: &[Fault]| {
            p.iter()
                .map(|f| (f.label(), f.at_s.to_bits()))
                .collect::<Vec<_>>()
        };
        assert_eq!(key(&a), key(&b));
        assert_ne!(key(&a), key(&c));
        assert_eq!(a.len(), CONTROLLER_KILLS + MONITOR_KILLS + 4);
        assert!(a.windows(2).all(|w| w[1].at_s - w[0].at_s > 0.0));
        assert!(a.iter().all(|f| f.at_s >= 3.0 && f.at_s <= 17.0));
        for kind in [
            "kill-controller",
            "kill-monitor",
            "stop-plant",
            "malformed-setpoints",
        ] {
            assert!(a.iter().any(|f| f.label().starts_with(kind)), "{kind}");
        }
        assert!(!a.iter().any(|f| f.kind.is_modbus()));
        // A bridge adds the device and link faults.
        let m = plan(7, Duration::from_secs(20), true);
        assert_eq!(m.len(), a.len() + 3);
        for kind in ["restart-device", "drop-link", "stall-link"] {
            assert!(m.iter().any(|f| f.label().starts_with(kind)), "{kind}");
        }
    }

    fn kill_at(at_s: f64) -> Fault {
        Fault::planned(FaultKind::KillController, at_s)
    }

    /// The stack's domain, removed also when the test fails.
    struct Domain(StackNames);
    impl Drop for Domain {
        fn drop(&mut self) {
            hil_common::transport::remove_domain(&self.0);
        }
    }

    #[test]
    fn faults_are_timed_from_the_loop_not_from_the_soak() {
        use std::sync::Mutex;
        let names = StackNames::new(&format!("chaos{}_clock", std::process::id())).unwrap();
        let _domain = Domain(names.clone());
        let stop = Arc::new(AtomicBool::new(false));
        // The plant marks itself ready 300 ms after the injector starts waiting.
        let (tx, rx) = std::sync::mpsc::channel::<()>();
        let (marked_tx, marked_rx) = std::sync::mpsc::channel::<Instant>();
        let plant = {
            let names = names.clone();
            std::thread::spawn(move || {
                std::thread::sleep(Duration::from_millis(300));
                let t = Transport::open(&names, "plant").unwrap();
                let mark = t.announce_ready().unwrap();
                marked_tx.send(Instant::now()).unwrap();
                let _ = rx.recv();
                drop((mark, t));
            })
        };
        let looked: Mutex<Vec<(String, Instant)>> = Mutex::new(Vec::new());
        let find = |name: &str| {
            looked
                .lock()
                .unwrap()
                .push((name.to_string(), Instant::now()));
            None
        };
        let mut target = Target {
            names: &names,
            period: Duration::from_millis(3),
            find: &find,
            modbus: None,
        };
        let started = Instant::now();
        let faults = inject(vec![kill_at(0.05)], &mut target, &stop);
        let marked = marked_rx.recv().unwrap();
        tx.send(()).unwrap();
        plant.join().unwrap();
        // Nothing was looked for before the loop ran, and the fault came 50 ms after it.
        let looked = looked.into_inner().unwrap();
        assert!(!looked.is_empty());
        assert!(
            looked
                .iter()
                .all(|(_, t)| *t >= marked + Duration::from_millis(50))
        );
        assert!(marked >= started + Duration::from_millis(300));
        assert_eq!(
            faults[0].skipped.as_deref(),
            Some("no hil-controller running")
        );
    }

    #[test]
    fn a_run_that_ends_before_its_loop_runs_skips_every_fault() {
        let names = StackNames::new(&format!("chaos{}_never", std::process::id())).unwrap();
        let _domain = Domain(names.clone());
        let stop = Arc::new(AtomicBool::new(true));
        let find = |name: &str| -> Option<i32> { panic!("looked for {name}") };
        let mut target = Target {
            names: &names,
            period: Duration::from_millis(3),
            find: &find,
            modbus: None,
        };
        let faults = inject(vec![kill_at(0.0), kill_at(1.0)], &mut target, &stop);
        assert!(faults.iter().all(|f| f.skipped.as_deref()
            == Some("the run ended before its loop started")
            && f.pid.is_none()));
    }
}
