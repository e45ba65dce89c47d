//! `hil soak`: run a stack for a long time and watch every process's resources.
//!
//! ```text
//! hil soak SCENARIO.toml --duration 2h --time-scale 300 [--stack NAME] [--out DIR] [--every 1]
//!          [--chaos SEED [--chaos-device CMD]] [--rt fifo:50] [--cpus 1] [--lock-memory] [...]
//! ```
//!
//! With `--chaos SEED` faults are injected at seeded random times while it runs (see
//! `crate::chaos`); soak.json `chaos` and soak.md list each one: kind, time, tick, recovery.
//! The monitor is then restarted when it dies (with `--resume`), since chaos kills it. On a
//! `kind = "modbus"` plant the bridge talks to the device through chaos's link relay (the
//! soak's scenario copy names the relay's loopback port), and `--chaos-device CMD` is the
//! shell command that runs the device on the scenario's port: the soak starts it before
//! the stack, restarts it as a fault, and stops it at the end.
//!
//! The scenario runs for `--duration` of wall-clock time: its sample count becomes
//! duration × time-scale / Ts (the reference holds its last value beyond the schedule).
//! While it runs, every `--every` seconds the resident memory (VmRSS) and the open file
//! descriptors of each process of the stack are sampled from /proc. The run directory gets,
//! next to the monitor's report (latency histograms, lost samples, deadline misses):
//! `soak.csv` (t, process, pid, rss_kib, fds), `soak.json` (per process: RSS after warm-up
//! and at the end, its growth, FD range), `soak.md` and `soak.svg`.
//!
//! A soak stopped before its end (Ctrl-C: SIGINT, or SIGTERM) still writes them, for the
//! part that ran: `soak.json` `ran_s` and `stopped_by`, and the first line of `soak.md`, say
//! how long it ran of the `duration_s` planned and what stopped it; the warm-up is a fifth
//! of what ran (at most 10 s), a process sampled only during it is summed up over all its
//! samples, and sampling ends at the signal (what follows is the processes' teardown). The
//! deadline misses the plant's stats do not attribute to a cause (flagged in the record
//! after the last stats the monitor received) are counted as such (`timing.unattributed`),
//! so that the causes add up to the total.

use anyhow::{Context, Result, bail};
use hil_common::Scenario;
use hil_common::duration::parse_duration;
use hil_common::time_mode::{TimeMode, TimeModeArgs, check_time_scale, parse_time_scale};
use hil_common::transport::ShutdownFlag;
use hil_common::utc::UtcDateTime;
use hil_monitor::chart::{self, Axis, Curve, Figure, Frame, Panel, PlotError, Split, Style};
use serde::Serialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Longest `--every`, seconds (an hour; it becomes a Duration and a deadline). The sampler
/// looks every 20 ms at most, so a shorter `--every` takes at most 50 samples per second.
pub const MAX_EVERY_S: f64 = 3600.0;

/// Arguments of `hil soak`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario file (TOML).
    pub scenario: PathBuf,
    /// Wall-clock duration: a number with unit s, m or h (e.g. 90s, 30m, 2h).
    #[arg(long, value_parser = parse_duration)]
    pub duration: Duration,
    /// Run N times faster than real time (300 gives 1 ms at Ts = 0.3 s).
    #[arg(long, value_name = "N", default_value_t = 300.0, value_parser = parse_time_scale)]
    pub time_scale: f64,
    /// Stack name.
    #[arg(long, default_value = "soak")]
    pub stack: String,
    /// Run directory (default: runs/soak-<date-time>-<pid>/).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Resource sampling interval, seconds.
    #[arg(long, default_value_t = 1.0)]
    pub every: f64,
    /// Real-time settings of plant and controller, as for `hil run`.
    #[command(flatten)]
    pub rt: hil_common::rt::RtArgs,
    /// Measure the host's timer floor for this long before the soak (see `hil run --floor`).
    #[arg(long, value_parser = parse_duration)]
    pub floor: Option<Duration>,
    /// Inject faults at random times drawn from this seed: controller kills, plant stops,
    /// malformed setpoints.
    #[arg(long, value_name = "SEED")]
    pub chaos: Option<u64>,
    /// With --chaos on a Modbus plant: the shell command that runs the device on the
    /// scenario's `[plant.modbus]` port; the soak starts it, restarts it as a fault
    /// (SIGKILL of its process group, then started again) and stops it at the end.
    #[arg(long, value_name = "CMD", requires = "chaos")]
    pub chaos_device: Option<String>,
}

/// One resource sample of one process.
#[derive(Debug, Clone, Serialize)]
pub struct ResourceSample {
    /// Seconds since the soak started.
    pub t_s: f64,
    /// `hil-monitor`, `hil-controller` or `hil-plant`.
    pub process: String,
    /// Its pid (changes when the controller is restarted).
    pub pid: u32,
    /// Resident set size, KiB.
    pub rss_kib: u64,
    /// Open file descriptors.
    pub fds: u64,
}

/// Per-process summary in `soak.json`.
#[derive(Debug, Clone, Serialize)]
pub struct ProcessResources {
    /// Process name.
    pub process: String,
    /// Samples taken.
    pub samples: usize,
    /// RSS at the end of the warm-up, KiB.
    pub rss_after_warmup_kib: u64,
    /// Largest RSS after the warm-up, KiB.
    pub rss_max_kib: u64,
    /// RSS at the last sample, KiB.
    pub rss_last_kib: u64,
    /// rss_max − rss_after_warmup, KiB.
    pub rss_growth_kib: i64,
    /// Fewest and most open file descriptors after the warm-up (over every sample when none
    /// came after it).
    pub fds_range: [u64; 2],
    /// Distinct pids seen (more than one: restarted).
    pub pids: Vec<u32>,
}

/// Every process of `stack`: (name, pid), from /proc/*/cmdline (`... --stack NAME ...`).
fn stack_processes(stack: &str) -> Vec<(String, u32)> {
    let mut out = Vec::new();
    let Ok(dir) = std::fs::read_dir("/proc") else {
        return out;
    };
    for e in dir.flatten() {
        let Ok(pid) = e.file_name().to_string_lossy().parse::<u32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else {
            continue;
        };
        let parts: Vec<&[u8]> = cmd.split(|&b| b == 0).collect();
        let Some(exe) = parts.first().and_then(|p| std::str::from_utf8(p).ok()) else {
            continue;
        };
        let name = Path::new(exe)
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if !matches!(
            name.as_str(),
            "hil-monitor" | "hil-controller" | "hil-plant"
        ) {
            continue;
        }
        if parts
            .windows(2)
            .any(|w| w[0] == b"--stack" && w[1] == stack.as_bytes())
        {
            out.push((name, pid));
        }
    }
    out
}

fn rss_kib(pid: u32) -> Option<u64> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = s.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn fds(pid: u32) -> Option<u64> {
    Some(std::fs::read_dir(format!("/proc/{pid}/fd")).ok()?.count() as u64)
}

/// Sample the stack's processes every `every` until `stop`, or until a stop signal came
/// (`shutdown`): after it the processes wind down, and their teardown is not the soak's.
fn sampler(
    stack: String,
    every: Duration,
    stop: Arc<AtomicBool>,
    shutdown: ShutdownFlag,
) -> Vec<ResourceSample> {
    let t0 = Instant::now();
    let mut out = Vec::new();
    let mut next = t0;
    while !stop.load(Ordering::Relaxed) && !shutdown.is_raised() {
        if Instant::now() >= next {
            let t_s = t0.elapsed().as_secs_f64();
            for (process, pid) in stack_processes(&stack) {
                if let (Some(rss), Some(fd)) = (rss_kib(pid), fds(pid)) {
                    out.push(ResourceSample {
                        t_s,
                        process,
                        pid,
                        rss_kib: rss,
                        fds: fd,
                    });
                }
            }
            next += every;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    out
}

/// Summaries per process; the warm-up is the first `warmup_s` seconds. A process with no
/// sample after the warm-up (a soak stopped early, a process started late) is summed up
/// over all its samples, so that its figures are its own, never zeros or a maximum below
/// its last value.
pub fn summarize(samples: &[ResourceSample], warmup_s: f64) -> Vec<ProcessResources> {
    let mut by: BTreeMap<&str, Vec<&ResourceSample>> = BTreeMap::new();
    for s in samples {
        by.entry(&s.process).or_default().push(s);
    }
    by.into_iter()
        .map(|(name, v)| {
            let after: Vec<&ResourceSample> = match v.iter().position(|s| s.t_s >= warmup_s) {
                Some(i) => v[i..].to_vec(),
                None => v.clone(),
            };
            let base = after[0].rss_kib;
            let max = after.iter().map(|s| s.rss_kib).max().unwrap_or(base);
            let last = v.last().map_or(0, |s| s.rss_kib);
            let fmin = after.iter().map(|s| s.fds).min().unwrap_or(0);
            let fmax = after.iter().map(|s| s.fds).max().unwrap_or(0);
            let mut pids: Vec<u32> = v.iter().map(|s| s.pid).collect();
            pids.dedup();
            ProcessResources {
                process: name.into(),
                samples: v.len(),
                rss_after_warmup_kib: base,
                rss_max_kib: max,
                rss_last_kib: last,
                rss_growth_kib: max as i64 - base as i64,
                fds_range: [fmin, fmax],
                pids,
            }
        })
        .collect()
}

/// Entry point of `hil soak`.
pub fn main(args: Args) -> Result<ExitCode> {
    check_time_scale("--time-scale", args.time_scale)?;
    if !(args.every.is_finite() && args.every > 0.0 && args.every <= MAX_EVERY_S) {
        bail!(
            "command line: field `--every` = {}: must be a number of seconds in (0, {MAX_EVERY_S}]",
            args.every
        );
    }
    // Refuse a bad real-time setting before the long run is set up.
    args.rt.settings()?;
    let mut sc = Scenario::from_file(&args.scenario)?;
    sc.resolve_paths(&std::env::current_dir()?); // absolute: OUT's copies name the same files
    // A stack name in use is refused before the soak's directory is made (`hil run` checks
    // it again; its processes would be sampled as this soak's).
    let names = hil_common::services::StackNames::new(&args.stack).context("--stack")?;
    hil_common::transport::refuse_running(&names)?;
    let modbus = sc.plant.kind == hil_common::scenario::PlantKind::Modbus;
    if let (Some(cmd), false) = (&args.chaos_device, modbus) {
        bail!(
            "command line: field `--chaos-device` = {cmd:?}: needs a scenario whose plant is kind = \"modbus\" ({} has kind = {:?})",
            args.scenario.display(),
            sc.plant.kind
        );
    }
    let dur = args.duration.as_secs_f64();
    sc.samples = (dur * args.time_scale / sc.ts).ceil().max(1.0) as u64;
    let dir = match &args.out {
        Some(d) => d.clone(),
        None => PathBuf::from("runs").join(format!(
            "soak-{}-{}",
            UtcDateTime::now().compact(),
            std::process::id()
        )),
    };
    std::fs::create_dir_all(&dir).with_context(|| format!("{}: cannot create", dir.display()))?;
    // A Modbus plant under chaos: its device started by the soak, its link through a relay.
    let mut modbus_chaos = match (args.chaos, sc.plant.modbus.as_mut()) {
        (Some(_), Some(m)) if modbus => {
            let device = match &args.chaos_device {
                Some(cmd) => Some(crate::chaos::device::DeviceProcess::start(
                    cmd,
                    &m.host,
                    m.port,
                    &dir.join("device.log"),
                )?),
                None => None,
            };
            let relay = crate::chaos::link::LinkRelay::start(&m.host, m.port)?;
            println!(
                "hil soak: chaos: the bridge talks to {} through the link relay on {}",
                relay.device(),
                relay.addr()
            );
            m.host = relay.addr().ip().to_string();
            m.port = relay.addr().port();
            Some(crate::chaos::ModbusChaos { relay, device })
        }
        _ => None,
    };
    let soak_scenario = dir.join("soak-scenario.toml");
    std::fs::write(&soak_scenario, toml::to_string(&sc)?)?;
    println!(
        "hil soak: {} samples of {} at 1/{} of real time ({} s of wall clock) → {}",
        sc.samples,
        args.scenario.display(),
        args.time_scale,
        dur,
        dir.display()
    );
    // A Ctrl-C stops the run (`hil run` forwards it); the soak then writes its files for
    // the part that ran, and says so.
    let shutdown = ShutdownFlag::install()?;
    let stop = Arc::new(AtomicBool::new(false));
    let th = {
        let (stack, stop, shutdown) = (args.stack.clone(), stop.clone(), shutdown.clone());
        let every = Duration::from_secs_f64(args.every);
        std::thread::spawn(move || sampler(stack, every, stop, shutdown))
    };
    let chaos = args.chaos.map(|seed| {
        let faults = crate::chaos::plan(seed, args.duration, modbus);
        let names = hil_common::services::StackNames::new(&args.stack);
        let (stack, stop) = (args.stack.clone(), stop.clone());
        let period = TimeMode::Scaled(args.time_scale).period_ns(sc.ts);
        let period = Duration::from_nanos(period.expect("a scaled mode has a period"));
        let mut modbus = modbus_chaos.take();
        let th = std::thread::spawn(move || match names {
            Ok(names) => {
                let find = |name: &str| {
                    stack_processes(&stack)
                        .into_iter()
                        .find(|(n, _)| n == name)
                        .map(|(_, p)| p as i32)
                };
                let mut target = crate::chaos::Target {
                    names: &names,
                    period,
                    find: &find,
                    modbus: modbus.as_mut(),
                };
                let faults = crate::chaos::inject(faults, &mut target, &stop);
                // The device and the relay live until the run is over (joined after it).
                (faults, modbus)
            }
            Err(_) => (faults, modbus), // the run refuses the name itself
        });
        (seed, th)
    });
    let started = Instant::now();
    let code = super::run::main(super::run::Args {
        file: soak_scenario,
        time: TimeModeArgs {
            time_scale: Some(args.time_scale),
            lockstep: false,
        },
        out: Some(dir.clone()),
        stack: Some(args.stack.clone()),
        rt: args.rt.clone(),
        floor: args.floor,
        host: None,
        monitor_restart: args.chaos.map(|_| crate::chaos::MONITOR_RESTART),
        label: String::new(),
    });
    let span = Span {
        planned_s: dur,
        ran_s: started.elapsed().as_secs_f64(),
        stopped_by: shutdown.is_raised().then(|| signal_name(shutdown.signal())),
    };
    stop.store(true, Ordering::Relaxed);
    let samples = th.join().unwrap_or_default();
    let chaos = chaos.map(|(seed, th)| {
        let (mut faults, modbus) = th.join().unwrap_or_default();
        crate::chaos::Fault::measure(&mut faults, &dir.join("samples.bin"));
        let link = modbus.map(|m| {
            serde_json::json!({
                "device": m.relay.device().to_string(),
                "relay": m.relay.addr().to_string(),
                "connections": m.relay.counts(),
                "device_starts": m.device.as_ref().map(|d| d.starts()),
            })
        }); // the device is stopped here
        (seed, faults, link)
    });
    // A run refused before it started (bad input, the stack already in use) has no
    // processes of its own: whatever the sampler saw is another stack's, so no soak files.
    let code = code?;
    let warmup = span.warmup_s();
    let summary = summarize(&samples, warmup);
    let mut csv = String::from("t_s,process,pid,rss_kib,fds\n");
    for s in &samples {
        csv.push_str(&format!(
            "{:.3},{},{},{},{}\n",
            s.t_s, s.process, s.pid, s.rss_kib, s.fds
        ));
    }
    std::fs::write(dir.join("soak.csv"), csv)?;
    let timing = Timing::of(&dir);
    std::fs::write(
        dir.join("soak.json"),
        serde_json::to_string_pretty(
            &serde_json::json!({ "duration_s": dur, "ran_s": span.ran_s, "stopped_by": span.stopped_by, "time_scale": args.time_scale, "samples": sc.samples, "warmup_s": warmup, "processes": summary, "timing": timing,
                "chaos": chaos.as_ref().map(|(seed, faults, link)| serde_json::json!({ "seed": seed, "faults": faults, "link": link })) }),
        )? + "\n",
    )?;
    let mut md = markdown(&summary, &dir, &span, timing.as_ref());
    if let Some((seed, faults, _)) = &chaos {
        md = md.replacen(
            "\n![resources]",
            &format!("\n{}![resources]", crate::chaos::markdown(*seed, faults)),
            1,
        );
        for f in faults {
            println!(
                "hil soak: chaos: {} at {:.3} s (tick {}): {}",
                f.label(),
                f.at_s,
                f.tick.map_or("-".into(), |k| k.to_string()),
                match (&f.skipped, f.recovery_s) {
                    (Some(why), _) => format!("skipped: {why}"),
                    (None, Some(r)) => format!("recovered in {:.1} ms", r * 1e3),
                    (None, None) => "the loop never resumed".into(),
                }
            );
        }
    }
    std::fs::write(dir.join("soak.md"), md)?;
    if let Some(t) = &timing {
        println!("hil soak: {}", t.line());
    }
    let title = format!(
        "soak of {}: stack {}, {} s at ×{}",
        args.scenario.display(),
        args.stack,
        dur,
        args.time_scale
    );
    if let Err(e) = plot(&samples, &dir.join("soak.svg"), &title) {
        eprintln!("hil soak: cannot draw soak.svg: {}", e.message);
    }
    for p in &summary {
        println!(
            "hil soak: {:<15} RSS {} KiB after warm-up, max {} KiB (+{} KiB), fds {}..{}{}",
            p.process,
            p.rss_after_warmup_kib,
            p.rss_max_kib,
            p.rss_growth_kib,
            p.fds_range[0],
            p.fds_range[1],
            if p.pids.len() > 1 {
                format!(", {} pids (restarted)", p.pids.len())
            } else {
                String::new()
            }
        );
    }
    // The last line, as every `hil run` ends: the outcome from report.json.
    println!(
        "{}",
        crate::supervise::outcome::summary_line("hil soak", &dir)
    );
    Ok(code)
}

/// How long a soak ran against what was planned (`soak.json` `duration_s`, `ran_s`,
/// `stopped_by`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Span {
    /// `--duration`, s of wall clock.
    pub planned_s: f64,
    /// From the start of `hil run` (the stack's start) to its end, s of wall clock.
    pub ran_s: f64,
    /// The signal that stopped the soak (`SIGINT`, `SIGTERM`); none when it ran to its end.
    pub stopped_by: Option<&'static str>,
}

impl Span {
    /// The warm-up, s: the first fifth of what ran (of the planned duration at most), at
    /// most 10 s.
    pub fn warmup_s(&self) -> f64 {
        (0.2 * self.ran_s.min(self.planned_s)).min(10.0)
    }

    /// The first line of `soak.md`.
    pub fn sentence(&self) -> String {
        let warmup = self.warmup_s();
        match self.stopped_by {
            Some(signal) => format!(
                "Stopped by {signal} after {:.1} s of wall clock, of the {} s planned: the figures cover the {:.1} s that ran; warm-up {warmup:.1} s.",
                self.ran_s, self.planned_s, self.ran_s
            ),
            None => format!(
                "{} s of wall clock planned, {:.1} s run (the stack's start and end included); warm-up {warmup} s.",
                self.planned_s, self.ran_s
            ),
        }
    }
}

/// The name of a stop signal.
fn signal_name(signal: i32) -> &'static str {
    match signal {
        libc::SIGINT => "SIGINT",
        libc::SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// The timing of a soak, from the run's report and the plant's log: what a reader needs to
/// tell a host that stalled from a loop that failed, and why a diverged run diverged.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Timing {
    /// Samples recorded / expected.
    pub samples: u64,
    /// Samples expected.
    pub expected_samples: u64,
    /// Samples lost in sequence gaps.
    pub lost_samples: u64,
    /// Deadline misses.
    pub deadline_misses: u64,
    /// The misses whose cause was the plant.
    pub plant_late: u64,
    /// The misses whose cause was the command.
    pub command_late: u64,
    /// The misses without a cause: flagged in the record after the plant's last stats that
    /// the monitor received (`deadline_misses − plant_late − command_late`; 0 when the
    /// plant's final stats were recorded).
    pub unattributed: u64,
    /// Host stalls seen by the plant.
    pub host_stalls: u64,
    /// Longest host stall, µs.
    pub longest_stall_us: f64,
    /// Watchdog trips to the safe state.
    pub watchdog_trips: u64,
    /// The trips seen in the record by the stall they coincide with (`report.json`
    /// `watchdog_trips_by_cause`).
    pub trips_by_cause: serde_json::Value,
    /// Wake-up gaps of the plant and the controller (`report.json` `wake_gaps`).
    pub wake_gaps: serde_json::Value,
    /// Plant time of the divergence, s (none: the plant did not diverge).
    pub diverged_at_s: Option<f64>,
    /// The plant's own words on the divergence (from plant.log).
    pub divergence: Option<String>,
}

impl Timing {
    /// From `dir/report.json` and `dir/plant.log`; none without a report.
    pub fn of(dir: &Path) -> Option<Self> {
        let r: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).ok()?).ok()?;
        let n = |v: &serde_json::Value| v.as_u64().unwrap_or(0);
        let plant = &r["processes"]["plant"];
        let divergence = std::fs::read_to_string(dir.join("plant.log"))
            .ok()
            .and_then(|log| {
                log.lines()
                    .rev()
                    .find(|l| l.contains("diverged at"))
                    .map(|l| l.trim_start_matches("hil-plant: ").to_string())
            });
        let deadline_misses = n(&r["deadline_misses"]);
        let plant_late = n(&r["deadline_misses_by_cause"]["plant_late"]);
        let command_late = n(&r["deadline_misses_by_cause"]["command_late"]);
        Some(Self {
            samples: n(&r["samples"]),
            expected_samples: n(&r["expected_samples"]),
            lost_samples: n(&r["lost_samples"]),
            deadline_misses,
            plant_late,
            command_late,
            unattributed: deadline_misses.saturating_sub(plant_late + command_late),
            host_stalls: n(&r["host_stalls"]["count"]),
            longest_stall_us: r["host_stalls"]["longest_us"].as_f64().unwrap_or(0.0),
            watchdog_trips: n(&plant["totals"]["watchdog_trips"]),
            trips_by_cause: r["watchdog_trips_by_cause"].clone(),
            wake_gaps: r["wake_gaps"].clone(),
            diverged_at_s: r["diverged_at_s"].as_f64(),
            divergence,
        })
    }

    /// One line for stdout.
    pub fn line(&self) -> String {
        let end = match (&self.diverged_at_s, &self.divergence) {
            (Some(_), Some(why)) => format!("; DIVERGED: {why}"),
            (Some(t), None) => format!("; DIVERGED at t = {t} s"),
            _ => "; no divergence".to_string(),
        };
        let c = &self.trips_by_cause;
        let n = |v: &serde_json::Value| v.as_u64().unwrap_or(0);
        let trips = if self.watchdog_trips > 0 {
            format!(
                " ({} during a plant stall, {} during a controller stall, {} unexplained)",
                n(&c["plant_stall"]),
                n(&c["controller_stall"]),
                n(&c["unexplained"])
            )
        } else {
            String::new()
        };
        let unattributed = if self.unattributed > 0 {
            format!(
                ", {} without a cause: flagged after the plant's last stats the monitor received",
                self.unattributed
            )
        } else {
            String::new()
        };
        format!(
            "timing: {}/{} samples, {} lost, {} deadline misses ({} plant late, {} command late{unattributed}), \
             {} host stalls (longest {:.0} µs), {} watchdog trips{trips}{end}",
            self.samples,
            self.expected_samples,
            self.lost_samples,
            self.deadline_misses,
            self.plant_late,
            self.command_late,
            self.host_stalls,
            self.longest_stall_us,
            self.watchdog_trips
        )
    }
}

fn markdown(
    summary: &[ProcessResources],
    dir: &Path,
    span: &Span,
    timing: Option<&Timing>,
) -> String {
    let timing = timing.map_or_else(String::new, |t| format!("{}.\n\n", t.line()));
    let mut s = format!(
        "# Soak\n\n{}\n\n{timing}| process | RSS after warm-up (KiB) | max (KiB) | growth (KiB) | last (KiB) | fds | pids |\n|---|---:|---:|---:|---:|---|---|\n",
        span.sentence()
    );
    for p in summary {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {}..{} | {:?} |\n",
            p.process,
            p.rss_after_warmup_kib,
            p.rss_max_kib,
            p.rss_growth_kib,
            p.rss_last_kib,
            p.fds_range[0],
            p.fds_range[1],
            p.pids
        ));
    }
    s.push_str("\n![resources](soak.svg)\n\n");
    if let Ok(r) = std::fs::read_to_string(dir.join("report.md")) {
        s.push_str(&r.replacen("# Run report", "## Run report", 1));
    }
    s
}

/// Draw `soak.svg`: resident memory (top, with the legend under its axes) and open file
/// descriptors (bottom, same colours) of each process against t.
fn plot(samples: &[ResourceSample], path: &Path, title: &str) -> Result<(), PlotError> {
    // Blue, red, green: the palette's first three.
    let names = ["hil-controller", "hil-monitor", "hil-plant"];
    let curves = |value: fn(&ResourceSample) -> u64| -> Vec<Curve> {
        names
            .iter()
            .enumerate()
            .map(|(color, n)| {
                let of = samples.iter().filter(|s| s.process == *n);
                let points = of.map(|s| (s.t_s, value(s) as f64)).collect();
                Curve::new(*n, points, Style::Line, color)
            })
            .collect()
    };
    let t_max = samples.iter().map(|s| s.t_s).fold(1.0, f64::max);
    let y_axis = |value: fn(&ResourceSample) -> u64, headroom| {
        let r = chart::from_zero(samples.iter().map(|s| value(s) as f64), headroom);
        Axis::Linear(r.start, r.end)
    };
    let panels = [
        Panel {
            caption: "resident memory".into(),
            x_desc: "t (s)".into(),
            y_desc: "RSS (KiB)".into(),
            curves: curves(|s| s.rss_kib),
            x_axis: Axis::Linear(0.0, t_max),
            y_axis: y_axis(|s| s.rss_kib, 1.1),
            ..Panel::default()
        },
        Panel {
            caption: "open file descriptors".into(),
            x_desc: "t (s)".into(),
            y_desc: "fds".into(),
            curves: curves(|s| s.fds),
            x_axis: Axis::Linear(0.0, t_max),
            y_axis: y_axis(|s| s.fds, 1.2),
            legend: false,
            ..Panel::default()
        },
    ];
    Figure {
        title: Some((title, 20)),
        size: (1000, 640),
        frame: Frame {
            margin_px: 10,
            margin_right_px: None,
            x_label_px: 30,
            y_label_px: 70,
            caption_font: 16,
            grid: true,
        },
        split: Split::First(300),
        panels: &panels,
    }
    .write(path)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample(t_s: f64, process: &str, rss_kib: u64, fds: u64) -> ResourceSample {
        ResourceSample {
            t_s,
            process: process.into(),
            pid: 7,
            rss_kib,
            fds,
        }
    }

    #[test]
    fn a_soak_stopped_in_its_warm_up_sums_up_every_sample() {
        // Stopped after 6 s of a planned 60 s: with the planned warm-up (10 s) no sample
        // came after it; the monitor's RSS fell at its end.
        let samples: Vec<ResourceSample> = (1..=6)
            .map(|t| {
                sample(
                    t as f64,
                    "hil-monitor",
                    [10_972, 11_000, 11_010, 11_010, 11_020, 9_036][t - 1],
                    14 + t as u64 % 2,
                )
            })
            .collect();
        for warmup in [
            10.0,
            Span {
                planned_s: 60.0,
                ran_s: 6.2,
                stopped_by: Some("SIGINT"),
            }
            .warmup_s(),
        ] {
            let p = &summarize(&samples, warmup)[0];
            assert_eq!(p.samples, 6);
            assert!(p.fds_range[0] >= 14 && p.fds_range[1] <= 15, "{p:?}");
            assert!(
                p.rss_max_kib >= p.rss_last_kib && p.rss_max_kib >= p.rss_after_warmup_kib,
                "{p:?}"
            );
            assert_eq!(
                p.rss_growth_kib,
                p.rss_max_kib as i64 - p.rss_after_warmup_kib as i64
            );
        }
        // The warm-up of what ran: the samples after 1.24 s.
        let p = &summarize(&samples, 0.2 * 6.2)[0];
        assert_eq!(
            (p.rss_after_warmup_kib, p.rss_max_kib, p.rss_last_kib),
            (11_000, 11_020, 9_036)
        );
    }

    #[test]
    fn the_first_line_says_how_long_the_soak_ran_and_what_stopped_it() {
        let stopped = Span {
            planned_s: 60.0,
            ran_s: 6.24,
            stopped_by: Some("SIGINT"),
        };
        assert_eq!(
            stopped.sentence(),
            "Stopped by SIGINT after 6.2 s of wall clock, of the 60 s planned: the figures cover the 6.2 s that ran; warm-up 1.2 s."
        );
        let whole = Span {
            planned_s: 60.0,
            ran_s: 61.3,
            stopped_by: None,
        };
        assert_eq!(whole.warmup_s(), 10.0);
        assert!(
            whole
                .sentence()
                .starts_with("60 s of wall clock planned, 61.3 s run"),
            "{}",
            whole.sentence()
        );
        assert_eq!(signal_name(libc::SIGTERM), "SIGTERM");
    }

    #[test]
    fn the_misses_add_up_to_their_total() {
        let dir = std::env::temp_dir().join(format!("hil-soak-timing-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let report = |misses: u64| {
            serde_json::json!({
                "samples": 5867, "expected_samples": 60000, "lost_samples": 0,
                "deadline_misses": misses,
                "deadline_misses_by_cause": { "plant_late": 31, "command_late": 50 },
                "host_stalls": { "count": 91, "longest_us": 6173.9 },
                "processes": { "plant": { "totals": { "watchdog_trips": 0 } } },
            })
            .to_string()
        };
        std::fs::write(dir.join("report.json"), report(92)).unwrap();
        let t = Timing::of(&dir).unwrap();
        assert_eq!(t.unattributed, 11);
        assert_eq!(
            t.plant_late + t.command_late + t.unattributed,
            t.deadline_misses
        );
        assert!(
            t.line().contains("92 deadline misses (31 plant late, 50 command late, 11 without a cause: flagged after the plant's last stats the monitor received)"),
            "{}",
            t.line()
        );
        std::fs::write(dir.join("report.json"), report(81)).unwrap();
        let t = Timing::of(&dir).unwrap();
        assert_eq!(t.unattributed, 0);
        assert!(
            t.line()
                .contains("81 deadline misses (31 plant late, 50 command late),"),
            "{}",
            t.line()
        );
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
