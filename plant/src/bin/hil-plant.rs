//! `hil-plant`: the plant process. Emulates the scenario's CSTR tick by tick on the clock
//! (or in lockstep with the controller), or bridges to the real plant over Modbus TCP
//! (`[plant] kind = "modbus"`), and publishes one sensor sample per tick.
//!
//! ```text
//! hil-plant --scenario FILE --stack NAME [--time-scale N | --lockstep] [--guard-us G] [--spin-us S] [--out DIR]
//! ```
//!
//! Modbus: the bridge (`hil_plant::modbus`) writes each command as soon as it is accepted
//! and again at the tick, reads y and writes the heartbeat; a failed read is published with
//! its quality bits (`BAD_READ`, `OUT_OF_RANGE`) and the last good y. Connection events go
//! to stderr as they happen; at exit the counters and round-trip percentiles go to stdout
//! and, with `--out DIR`, to `DIR/modbus.json`. A device runs on its own clock, so lockstep
//! is refused, and so is a timeout that cannot fit twice in a period.
//!
//! Per tick k (timing contract):
//! 1. realtime/scaled: sleep until t_k = t_0 + k·T (absolute). Apply the command that
//!    answered tick k−1 if it arrived by t_k − guard, else hold the last applied value
//!    (the miss was counted when its window closed, and the sample is flagged
//!    `DEADLINE_MISSED`);
//! 2. `tick(k, u_prev)`, publish the sensor sample, notify;
//! 3. wait for the command of tick k until t_{k+1} − guard, recording its arrival. A
//!    command that arrives later is stale: counted, never applied.
//!
//! Lockstep: no clock (t_sched_ns = 0); tick k+1 runs as soon as the command of tick k
//! arrived, and its u is applied exactly as received, so the trajectory equals the
//! offline simulation bit for bit.
//!
//! The actuator's guard (`hil_plant::watchdog`, `[plant.watchdog]` and `plant.u_range` of
//! the scenario): every command is checked (finite) and clamped to the actuator range; after
//! `periods` missed commands in a row the actuator goes to its safe state (`safe_value`, or
//! hold), the samples carry `SAFE_STATE`, the stats count the trips; the next valid command
//! leaves it.
//!
//! The last tick carries `END_OF_RUN`. SIGINT/SIGTERM: the tick in hand completes
//! (realtime: its command window too), then one final tick flagged `END_OF_RUN` is
//! published, then the final stats; the process exits 0. Divergence: a sample with quality
//! `DIVERGED` and `END_OF_RUN`, final stats, exit 1 with `diverged at t = ...`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use clap::Parser;
use hil_common::Scenario;
use hil_common::clock::{NS_PER_S, Ticker, now_ns, scaled_period_ns, sleep_until_ns};
use hil_common::samples::{
    ActuatorCommand, SensorSample, Stats, quality, sensor_flags, stats_source,
};
use hil_common::scenario::PlantKind;
use hil_common::services::StackNames;
use hil_common::transport::{Armed, Receiver, Sender, ShutdownFlag, Transport};
use hil_plant::modbus::ModbusPlant;
use hil_plant::watchdog::{ActuatorState, Watchdog};
use hil_plant::{Emulator, PlantBackend, PlantError};

/// Command-line arguments.
#[derive(Debug, Parser)]
#[command(
    name = "hil-plant",
    version,
    about = "The plant process of a HIL stack"
)]
struct Args {
    /// Scenario file (TOML).
    #[arg(long)]
    scenario: PathBuf,
    /// Stack name (services hil/NAME/*).
    #[arg(long)]
    stack: String,
    /// Run N times faster than real time (the period is ts / N; 300 gives 1 ms at 0.3 s).
    #[arg(long, conflicts_with = "lockstep")]
    time_scale: Option<f64>,
    /// No clock: tick k+1 as soon as the command of tick k arrived.
    #[arg(long)]
    lockstep: bool,
    /// Guard before each tick, µs: a command must arrive by t_{k+1} − guard to be applied
    /// at t_{k+1}. Default: a tenth of the period.
    #[arg(long)]
    guard_us: Option<u64>,
    /// Lockstep only: give up when no command arrives for this long, seconds.
    #[arg(long, default_value_t = 10.0)]
    lockstep_timeout_s: f64,
    /// Sleep until this long before each tick, then spin to the exact instant, µs (0: sleep
    /// to the tick; the wake-up latency of an idle CPU then adds to the tick lateness).
    #[arg(long, default_value_t = 0)]
    spin_us: u64,
    /// Directory for the backend's exit report (`modbus.json` for a Modbus plant).
    #[arg(long)]
    out: Option<PathBuf>,
    #[command(flatten)]
    rt: hil_common::rt::RtArgs,
}

/// What the process needs of a backend beyond [`PlantBackend`].
trait ProcessBackend: PlantBackend {
    /// Lines for the process log (connection events) since the last call.
    fn log(&mut self) -> Vec<String> {
        Vec::new()
    }
    /// Print the exit summary to stdout and write its files into `out`.
    fn finish(&self, out: Option<&Path>) -> anyhow::Result<()> {
        let _ = out;
        Ok(())
    }
}

impl ProcessBackend for Emulator {}

impl ProcessBackend for ModbusPlant {
    fn log(&mut self) -> Vec<String> {
        self.take_log()
    }

    fn finish(&self, out: Option<&Path>) -> anyhow::Result<()> {
        let report = self.report();
        for line in report.to_text().lines() {
            println!("hil-plant: {line}");
        }
        if let Some(dir) = out {
            std::fs::create_dir_all(dir)
                .with_context(|| format!("{}: cannot create", dir.display()))?;
            let path = dir.join("modbus.json");
            std::fs::write(&path, serde_json::to_string_pretty(&report)? + "\n")
                .with_context(|| format!("cannot write {}", path.display()))?;
        }
        Ok(())
    }
}

/// How the plant keeps time.
#[derive(Debug, Clone, Copy)]
enum Timing {
    /// Absolute deadlines with a guard before each tick, ns.
    Clocked { ticker: Ticker, guard_ns: u64 },
    /// No clock; give up after `timeout_ns` without a command.
    Lockstep { timeout_ns: u64 },
}

/// After SIGINT in lockstep, how long the plant still waits for the command in hand, ns.
const LOCKSTEP_SHUTDOWN_GRACE_NS: u64 = 200_000_000;
/// Longest single sleep in a command window, so that the shutdown flag is seen, ns.
const MAX_WAIT_SLICE_NS: u64 = 100_000_000;

/// A command accepted for the next tick.
#[derive(Debug, Clone, Copy)]
struct Accepted {
    u: f64,
    arrival_ns: u64,
}

/// Counters published in [`Stats`].
#[derive(Debug, Default, Clone, Copy)]
struct Counters {
    k: u64,
    iterations: u64,
    deadline_misses: u64,
    stale_commands: u64,
    rejected_inputs: u64,
    lost_inputs: u64,
    last_miss_ns: u64,
}

struct PlantLoop<P> {
    plant: P,
    samples: u64,
    u0: f64,
    timing: Timing,
    shutdown: ShutdownFlag,
    sensor: Sender<SensorSample>,
    stats: Sender<Stats>,
    counters: Counters,
    next_cmd_seq: Option<u64>,
    last_stats_ns: u64,
    inbox: Vec<ActuatorCommand>,
    watchdog: Watchdog,
    watchdog_periods: u32,
    /// Spin this long before each tick instead of sleeping to it, ns (0: sleep).
    spin_ns: u64,
    /// The safe value while in the safe state, NaN otherwise (for the log lines).
    last_safe_u: f64,
}

/// The command input: the receiver and its listener, attached to a WaitSet once.
struct Inputs<'a> {
    commands: &'a Receiver<ActuatorCommand>,
    armed: Armed<'a, 'a>,
}

/// How the run ended.
enum Outcome {
    /// All ticks, or a clean stop on a signal.
    Done,
    /// The plant diverged.
    Diverged(PlantError),
}

impl<P: ProcessBackend> PlantLoop<P> {
    fn run(&mut self, io: &Inputs) -> anyhow::Result<Outcome> {
        let n = self.samples;
        let mut final_tick = n - 1;
        let mut u_applied = self.u0;
        let mut accepted: Option<Accepted> = None;
        let mut last_y = 0.0;
        for k in 0..n {
            if self.shutdown.is_raised() && final_tick > k {
                final_tick = k;
            }
            let t_sched_ns = match self.timing {
                Timing::Clocked { ticker, .. } => {
                    let t_k = ticker.deadline_ns(k);
                    if self.spin_ns > 0 {
                        // Sleep until just before the tick, then spin to the exact instant.
                        sleep_until_ns(t_k.saturating_sub(self.spin_ns));
                        while now_ns() < t_k {
                            std::hint::spin_loop();
                        }
                    } else {
                        ticker.wait_for(k);
                    }
                    t_k
                }
                Timing::Lockstep { .. } => 0,
            };
            let mut flags = 0;
            let mut cmd_arrival_ns = 0;
            if k > 0 {
                // The guard decides: a valid command (clamped to the actuator range), or
                // hold, or — after `watchdog.periods` misses in a row — the safe state.
                let offered = accepted.take();
                let d = self.watchdog.decide(k, offered.map(|c| c.u), u_applied);
                u_applied = d.u;
                match offered {
                    Some(c) if d.state == ActuatorState::Normal => cmd_arrival_ns = c.arrival_ns,
                    _ => flags |= sensor_flags::DEADLINE_MISSED,
                }
                if d.state == ActuatorState::Safe {
                    flags |= sensor_flags::SAFE_STATE;
                    if !self.last_safe_u.is_finite() {
                        eprintln!(
                            "hil-plant: watchdog: no valid command for {} periods at tick {k}; actuator in its safe state u = {}",
                            self.watchdog_periods, d.u
                        );
                    }
                    self.last_safe_u = d.u;
                } else if self.last_safe_u.is_finite() {
                    eprintln!(
                        "hil-plant: watchdog: valid commands again at tick {k}; safe state left"
                    );
                    self.last_safe_u = f64::NAN;
                }
            }
            if k == final_tick {
                flags |= sensor_flags::END_OF_RUN;
            }
            let mut sample = SensorSample {
                k,
                t_sched_ns,
                cmd_arrival_ns,
                u_applied,
                flags,
                ..Default::default()
            };
            let measured = self.plant.tick(k, u_applied);
            for line in self.plant.log() {
                eprintln!("hil-plant: {line}");
            }
            match measured {
                Ok(m) => {
                    sample.y = m.y;
                    sample.u_applied = m.u_applied;
                    sample.quality = if m.y.is_finite() {
                        m.quality
                    } else {
                        m.quality | quality::OUT_OF_RANGE
                    };
                    last_y = m.y;
                }
                Err(e) => {
                    sample.y = last_y;
                    sample.quality = quality::DIVERGED;
                    sample.flags |= sensor_flags::END_OF_RUN;
                    sample.t_pub_ns = now_ns();
                    self.sensor.send(sample)?;
                    self.counters.k = k;
                    return Ok(Outcome::Diverged(e));
                }
            }
            sample.t_pub_ns = now_ns();
            self.sensor.send(sample)?;
            self.counters.k = k;
            self.counters.iterations = k + 1;
            if k == final_tick && k + 1 < n {
                // Stopped by a signal: the final sample is out, no window for its answer.
                break;
            }
            accepted = self.command_window(io, k)?;
            if let Some(a) = accepted {
                self.plant.command_ready(k, a.u);
            }
            if accepted.is_none() && matches!(self.timing, Timing::Clocked { .. }) {
                self.counters.deadline_misses += 1;
                self.counters.last_miss_ns = now_ns();
            }
            self.maybe_publish_stats(false)?;
        }
        Ok(Outcome::Done)
    }

    /// Wait for the command answering tick `k`: until t_{k+1} − guard (clocked) or until it
    /// arrives (lockstep). Older commands drained meanwhile are stale.
    fn command_window(&mut self, io: &Inputs, k: u64) -> anyhow::Result<Option<Accepted>> {
        let started = now_ns();
        let mut cut_ns: Option<u64> = None;
        loop {
            let now = now_ns();
            let deadline = match self.timing {
                Timing::Clocked { ticker, guard_ns } => ticker.deadline_ns(k + 1) - guard_ns,
                Timing::Lockstep { timeout_ns } => {
                    if self.shutdown.is_raised() && cut_ns.is_none() {
                        cut_ns = Some(now + LOCKSTEP_SHUTDOWN_GRACE_NS);
                    }
                    cut_ns.unwrap_or(started + timeout_ns)
                }
            };
            if let Some(a) = self.take_commands(io, k, deadline)? {
                return Ok(Some(a));
            }
            let now = now_ns();
            if now >= deadline {
                if let (Timing::Lockstep { timeout_ns }, None) = (self.timing, cut_ns) {
                    bail!(
                        "lockstep: no command for tick {k} within {:.1} s; is the controller running?",
                        timeout_ns as f64 / NS_PER_S as f64
                    );
                }
                return Ok(None);
            }
            let slice = (deadline - now).min(MAX_WAIT_SLICE_NS);
            io.armed.wait(Duration::from_nanos(slice))?;
        }
    }

    /// Drain the command queue; accept the first valid command for tick `k` that arrived by
    /// `deadline_ns`, count older (or late) ones as stale.
    fn take_commands(
        &mut self,
        io: &Inputs,
        k: u64,
        deadline_ns: u64,
    ) -> anyhow::Result<Option<Accepted>> {
        self.inbox.clear();
        io.commands.drain_into(&mut self.inbox)?;
        let arrival_ns = now_ns();
        let mut got = None;
        for c in &self.inbox {
            match self.next_cmd_seq {
                Some(next) if c.seq > next => self.counters.lost_inputs += c.seq - next,
                _ => {}
            }
            self.next_cmd_seq = Some(c.seq + 1);
            if c.k == k && got.is_none() && arrival_ns <= deadline_ns {
                if c.u.is_finite() {
                    got = Some(Accepted { u: c.u, arrival_ns });
                } else {
                    self.counters.rejected_inputs += 1;
                }
            } else {
                self.counters.stale_commands += 1;
            }
        }
        Ok(got)
    }

    fn maybe_publish_stats(&mut self, final_sample: bool) -> anyhow::Result<()> {
        let now = now_ns();
        if !final_sample && now - self.last_stats_ns < NS_PER_S {
            return Ok(());
        }
        self.last_stats_ns = now;
        let c = self.counters;
        self.stats.send(Stats {
            t_ns: now,
            k: c.k,
            iterations: c.iterations,
            deadline_misses: c.deadline_misses,
            stale_commands: c.stale_commands,
            rejected_inputs: c.rejected_inputs,
            lost_inputs: c.lost_inputs,
            last_miss_ns: c.last_miss_ns,
            watchdog_trips: self.watchdog.counters().trips,
            safe_periods: self.watchdog.counters().safe_periods,
            clamped_commands: self.watchdog.counters().clamped,
            source: stats_source::PLANT,
            final_sample: u32::from(final_sample),
            ..hil_common::rt::stats_base()
        })?;
        Ok(())
    }
}

fn timing(args: &Args, period_s: f64) -> anyhow::Result<Timing> {
    if args.lockstep {
        if !(args.lockstep_timeout_s.is_finite() && args.lockstep_timeout_s > 0.0) {
            bail!(
                "--lockstep-timeout-s {}: must be a positive number of seconds",
                args.lockstep_timeout_s
            );
        }
        return Ok(Timing::Lockstep {
            timeout_ns: (args.lockstep_timeout_s * NS_PER_S as f64) as u64,
        });
    }
    let scale = args.time_scale.unwrap_or(1.0);
    if !(scale.is_finite() && scale > 0.0) {
        bail!("--time-scale {scale}: must be a finite number > 0");
    }
    let period_ns = scaled_period_ns(period_s, scale);
    if period_ns < 10_000 {
        bail!(
            "--time-scale {scale}: the period would be {period_ns} ns; at least 10 µs are needed"
        );
    }
    let guard_ns = match args.guard_us {
        Some(g) => g
            .checked_mul(1_000)
            .with_context(|| format!("--guard-us {g}: too large"))?,
        None => period_ns / 10,
    };
    if guard_ns >= period_ns {
        bail!(
            "--guard-us {}: the guard must be shorter than the period ({} µs)",
            guard_ns / 1_000,
            period_ns / 1_000
        );
    }
    Ok(Timing::Clocked {
        ticker: Ticker::new(0, period_ns),
        guard_ns,
    })
}

/// Time between the start of the clock and tick 0, ns: one period, at least 50 ms (the
/// subscribers' first attach to the sensor publisher) and at most 1 s.
fn start_lead_ns(period_ns: u64) -> u64 {
    period_ns.clamp(50_000_000, NS_PER_S)
}

fn run(args: Args) -> anyhow::Result<ExitCode> {
    args.rt.apply("hil-plant", true)?;
    let sc = Scenario::from_file(&args.scenario)?;
    match sc.plant.kind {
        PlantKind::Modbus => {
            let mut plant = ModbusPlant::from_scenario(&sc)
                .with_context(|| args.scenario.display().to_string())?;
            check_modbus_timing(&args, &sc, &timing(&args, plant.period_s())?)?;
            match plant.connect() {
                Ok(()) => println!("hil-plant: modbus {}: connected", plant.device()),
                Err(why) => eprintln!(
                    "hil-plant: modbus {}: {why}; retrying with backoff while the loop runs",
                    plant.device()
                ),
            }
            run_with(args, sc, plant)
        }
        PlantKind::Cstr | PlantKind::CstrRk4 => {
            let plant = Emulator::from_scenario(&sc);
            run_with(args, sc, plant)
        }
    }
}

/// A device keeps its own time: no lockstep, and the two exchanges of a tick (the command
/// write on arrival, the tick's write-read-heartbeat), each bounded by the timeout, plus the
/// guard must fit in one period.
fn check_modbus_timing(args: &Args, sc: &Scenario, timing: &Timing) -> anyhow::Result<()> {
    let m = sc
        .plant
        .modbus
        .as_ref()
        .context("validated: kind = modbus has its table")?;
    match *timing {
        Timing::Lockstep { .. } => bail!(
            "{}: a Modbus plant runs on the device's own clock: run it in real time or with \
             --time-scale (matching the device's period), not --lockstep",
            args.scenario.display()
        ),
        Timing::Clocked { ticker, guard_ns } => {
            let need_ns = 2.0 * m.timeout_ms * 1e6 + guard_ns as f64;
            if need_ns >= ticker.period_ns() as f64 {
                bail!(
                    "{}: field `plant.modbus.timeout_ms` = {}: two exchanges of up to the \
                     timeout plus the guard ({} µs) must fit in the period ({} µs)",
                    args.scenario.display(),
                    m.timeout_ms,
                    guard_ns / 1_000,
                    ticker.period_ns() / 1_000
                );
            }
            Ok(())
        }
    }
}

fn run_with<P: ProcessBackend>(args: Args, sc: Scenario, plant: P) -> anyhow::Result<ExitCode> {
    let shutdown = ShutdownFlag::install()?;
    let names = StackNames::new(&args.stack)?;
    let timing = timing(&args, plant.period_s())?;
    let transport = Transport::open(&names, "plant")?;
    let sensor = transport.sensor_sender()?;
    let commands = transport.command_receiver()?;
    let stats = transport.stats_sender()?;
    let waiter = transport.waiter()?;
    let ready = transport.announce_ready()?;
    // Wake the subscribers so that they attach to the new publisher, and attach to the
    // controller's command publisher, before the clock starts; then start the clock.
    sensor.notify()?;
    commands.drain_into(&mut Vec::new())?;
    let timing = match timing {
        Timing::Clocked { ticker, guard_ns } => Timing::Clocked {
            ticker: Ticker::starting_in(start_lead_ns(ticker.period_ns()), ticker.period_ns()),
            guard_ns,
        },
        lockstep => lockstep,
    };
    match timing {
        Timing::Clocked { ticker, guard_ns } => println!(
            "hil-plant: stack `{}`, {} ticks, period {} µs, guard {} µs",
            names.stack(),
            sc.samples,
            ticker.period_ns() / 1_000,
            guard_ns / 1_000
        ),
        Timing::Lockstep { .. } => println!(
            "hil-plant: stack `{}`, {} ticks, lockstep",
            names.stack(),
            sc.samples
        ),
    }
    let mut lp = PlantLoop {
        plant,
        samples: sc.samples,
        u0: sc.plant.u0,
        timing,
        shutdown: shutdown.clone(),
        sensor,
        stats,
        counters: Counters::default(),
        next_cmd_seq: None,
        last_stats_ns: now_ns(),
        inbox: Vec::with_capacity(64),
        watchdog: {
            let [lo, hi] = sc
                .plant
                .u_range
                .unwrap_or([f64::NEG_INFINITY, f64::INFINITY]);
            Watchdog::new(sc.plant.watchdog, lo, hi)
        },
        watchdog_periods: sc.plant.watchdog.periods,
        spin_ns: args
            .spin_us
            .checked_mul(1_000)
            .with_context(|| format!("--spin-us {}: too large", args.spin_us))?,
        last_safe_u: f64::NAN,
    };
    let listener = commands
        .listener()
        .expect("the command receiver has a listener");
    let io = Inputs {
        commands: &commands,
        armed: waiter.arm(&[listener])?,
    };
    let outcome = lp.run(&io);
    // Final stats whatever happened, then release every port before the node.
    let stats_result = lp.maybe_publish_stats(true);
    let c = lp.counters;
    let wd = lp.watchdog.counters();
    drop(io);
    let PlantLoop {
        plant,
        sensor,
        stats,
        ..
    } = lp;
    drop(sensor);
    drop(stats);
    drop(commands);
    drop(waiter);
    drop(ready);
    drop(transport);
    let finished = plant.finish(args.out.as_deref());
    drop(plant);
    let outcome = outcome?;
    stats_result?;
    finished?;
    println!(
        "hil-plant: {} ticks, {} deadline misses, {} stale commands, {} rejected, {} lost, {} watchdog trips ({} periods in the safe state), {} commands clamped{}",
        c.iterations,
        c.deadline_misses,
        c.stale_commands,
        c.rejected_inputs,
        c.lost_inputs,
        wd.trips,
        wd.safe_periods,
        wd.clamped,
        if shutdown.is_raised() {
            format!(" (stopped by signal {})", shutdown.signal())
        } else {
            String::new()
        }
    );
    match outcome {
        Outcome::Done => Ok(ExitCode::SUCCESS),
        Outcome::Diverged(e) => {
            eprintln!("hil-plant: {e}");
            Ok(ExitCode::from(1))
        }
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(args).context("hil-plant") {
        Ok(code) => code,
        Err(e) => {
            eprintln!("{e:#}");
            ExitCode::from(2)
        }
    }
}
