//! `hil replay`: publish a recorded run onto a stack's services at the recorded pace, or
//! regression-test a controller against it ([`under_test`]).
//!
//! ```text
//! hil replay RUN_DIR|samples.bin|FILE.mcap [--stack S] [--speed N] [--wait-monitor SECONDS]
//! hil replay RUN_DIR|samples.bin|FILE.mcap --controller-under-test SCENARIO --out DIR
//!            [--stack S] [--speed N] [--tolerance DU] [--answer-timeout SECONDS]
//!            [-- PROGRAM ARGS...]
//! ```
//!
//! A `.mcap` file (from `hil export` or the monitor's live `samples.mcap`) is read back with
//! `hil_monitor::mcap_import` (`hil_monitor::record_file` opens either container): each
//! message is the record it was written from, a `null` float is NaN.
//!
//! Every sample of the record goes out on `S`'s services (sensor, command, setpoint, and the
//! stats of plant and controller on a publisher each) as recorded, with its own sequence
//! number and time stamps, record i at `(t_recv_i − t_recv_0) / N` after the start
//! (`hil_monitor::replay`). A monitor on `S` (`hil-monitor --stack S ...`) records it
//! again; `hil top --stack S` shows it live. The stack must have no plant or controller of
//! its own: the sensor and command services take one publisher each, and a second one is
//! refused. With `--wait-monitor`, the replay first waits that long for the monitor's
//! readiness mark, so that nothing is published before anyone listens.
//!
//! A replay nobody listened to (no other node on `S` at its start, about once a second
//! while it publishes, nor at its end: no monitor, no `hil top`, no subscriber of its own)
//! went nowhere: `hil replay` says so on stderr, naming the stack and how to start a
//! monitor on it, and exits 1, so that a script does not take it for a replay that was
//! recorded. Exit codes: 0 the record went out and something listened; 1 nothing
//! listened; 2 bad input (the flag, its value and its limit named), an unreadable record,
//! or a stack that refuses the replay's publishers.
//!
//! With `--controller-under-test`, only the sensor samples (and the live setpoints) go out,
//! to a `hil-controller` of that scenario that `hil replay` starts on `S`, and its answers
//! are compared with the recorded commands ([`under_test`]).

pub mod under_test;

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use hil_common::clock::MonotonicClock;
use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats, stats_source};
use hil_common::services::{ServiceId, StackNames};
use hil_common::transport::{Sender, Transport, TransportError, alive_nodes, missing_services};
use hil_monitor::record::Sample;
use hil_monitor::record_file::RecordFile;
use hil_monitor::replay::{ReplaySink, replay};

/// How often a replay looks for listeners on its stack while it publishes, ns.
const LISTENER_LOOK_NS: u64 = 1_000_000_000;

/// Fastest replay, × the recorded pace.
pub const MAX_SPEED: f64 = 10_000.0;
/// Longest wait for a monitor, and for each answer of a controller under test, s.
pub const MAX_WAIT_S: f64 = 3_600.0;

/// Arguments of `hil replay`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A run directory (its samples.bin), a samples.bin file or an MCAP file (`.mcap`).
    pub record: PathBuf,
    /// Stack to publish on.
    #[arg(long, default_value = "replay")]
    pub stack: String,
    /// Times the recorded pace ((0, 10000]). Default 1 (as recorded); with
    /// --controller-under-test, default lockstep: each sample once the answer to the one
    /// before came, as fast as the controller answers.
    #[arg(long, allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// Wait up to this long for the stack's monitor to be ready before the first sample, s.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    pub wait_monitor: Option<f64>,
    /// Regression-test the controller of this scenario against the record, open loop: start
    /// a hil-controller with it on --stack, send it the recorded sensor samples and
    /// setpoints, compare its commands with the recorded ones (exit 1 when one differs by
    /// more than --tolerance).
    #[arg(long, value_name = "SCENARIO", requires = "out")]
    pub controller_under_test: Option<PathBuf>,
    /// With --controller-under-test: the directory for commands.csv, comparison.json,
    /// controller.toml and controller.log.
    #[arg(long, value_name = "DIR", requires = "controller_under_test")]
    pub out: Option<PathBuf>,
    /// With --controller-under-test: |u_new − u_recorded| above this is a difference, units
    /// of u (default 0: any difference).
    #[arg(
        long,
        value_name = "DU",
        requires = "controller_under_test",
        allow_negative_numbers = true
    )]
    pub tolerance: Option<f64>,
    /// With --controller-under-test: how long each answer may take, s (default 10).
    #[arg(
        long,
        value_name = "SECONDS",
        requires = "controller_under_test",
        allow_negative_numbers = true
    )]
    pub answer_timeout: Option<f64>,
    /// With --controller-under-test: the controller is this program instead of
    /// hil-controller (e.g. `-- python3 examples/python/pid.py`), given `--scenario SCENARIO
    /// --stack S` after its own arguments, as `hil run` gives a launch file's `command`.
    #[arg(
        last = true,
        value_name = "PROGRAM",
        requires = "controller_under_test"
    )]
    pub command: Vec<String>,
}

/// The stack's publishers, one per service (two for stats), and what listened.
struct StackSink {
    sensor: Sender<SensorSample>,
    command: Sender<ActuatorCommand>,
    setpoint: Sender<Setpoint>,
    plant_stats: Sender<Stats>,
    controller_stats: Sender<Stats>,
    listeners: Listeners,
}

/// The other nodes seen on the replay's stack (a monitor, `hil top`, any subscriber), looked
/// for at the start, about once a second while the replay publishes, and at the end.
struct Listeners {
    names: StackNames,
    /// The nodes seen, `name (pid N)`, in the order they were first seen.
    seen: Vec<String>,
    /// When the nodes were last listed, ns.
    looked_ns: Option<u64>,
}

impl Listeners {
    fn new(names: &StackNames) -> Self {
        Self {
            names: names.clone(),
            seen: Vec::new(),
            looked_ns: None,
        }
    }

    /// List the stack's live nodes other than this process's own, at most once per
    /// [`LISTENER_LOOK_NS`] unless `now_ns` is `None` (look now).
    fn look(&mut self, now_ns: Option<u64>) -> Result<(), TransportError> {
        if let (Some(now), Some(last)) = (now_ns, self.looked_ns)
            && now.saturating_sub(last) < LISTENER_LOOK_NS
        {
            return Ok(());
        }
        self.looked_ns = now_ns.or(self.looked_ns);
        let me = std::process::id() as i32;
        for n in alive_nodes(&self.names)?
            .into_iter()
            .filter(|n| n.pid != me)
        {
            let who = format!("{} (pid {})", n.name, n.pid);
            if !self.seen.contains(&who) {
                self.seen.push(who);
            }
        }
        Ok(())
    }
}

/// The warning of a replay that nobody listened to.
fn nobody_listened(stack: &str, samples: u64, record: &std::path::Path) -> String {
    let run = if record.is_dir() {
        record.to_path_buf()
    } else {
        record
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .map_or_else(|| PathBuf::from("."), std::path::Path::to_path_buf)
    };
    let scenario = run.join("scenario.toml");
    let scenario = if scenario.is_file() {
        scenario.display().to_string()
    } else {
        "SCENARIO.toml".to_string()
    };
    // The recorded run's time mode, from its report.
    let report: Option<serde_json::Value> = std::fs::read_to_string(run.join("report.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok());
    let time = match report
        .as_ref()
        .map(|r| (r["time_mode"].as_str(), r["time_scale"].as_f64()))
    {
        Some((Some("lockstep"), _)) => " --lockstep".to_string(),
        Some((Some("scaled"), Some(n))) => format!(" --time-scale {n}"),
        Some((Some("real-time"), _)) => String::new(),
        _ => " --time-scale N".to_string(),
    };
    format!(
        "hil replay: warning: nobody listened on stack `{stack}`: no monitor, controller or other subscriber was attached while the {samples} samples went out, so no one recorded them; start a monitor on the stack first and let the replay wait for it: hil-monitor --scenario {scenario} --stack {stack} --out DIR{time} & hil replay {} --stack {stack} --wait-monitor 10",
        record.display()
    )
}

impl ReplaySink for StackSink {
    type Error = TransportError;
    fn publish(&mut self, sample: &Sample, now_ns: u64) -> Result<(), TransportError> {
        self.listeners.look(Some(now_ns))?;
        match *sample {
            Sample::Sensor(s) => self.sensor.forward(s),
            Sample::Command(c) => self.command.forward(c),
            Sample::Setpoint(s) => self.setpoint.forward(s),
            Sample::Stats(s) if s.source == stats_source::CONTROLLER => {
                self.controller_stats.forward(s)
            }
            Sample::Stats(s) => self.plant_stats.forward(s),
        }
    }
}

/// `flag v`, refused unless `v` is finite and `ok`; `limit` says what it must be.
fn check(flag: &str, v: f64, ok: bool, limit: &str) -> anyhow::Result<()> {
    if !(v.is_finite() && ok) {
        bail!("{flag} {v}: must be {limit}");
    }
    Ok(())
}

/// Wait up to `w` s for the monitor of `stack` to be ready.
pub fn wait_for_monitor(names: &StackNames, stack: &str, w: f64) -> anyhow::Result<()> {
    let until = Instant::now() + Duration::from_secs_f64(w);
    let mark = [ServiceId::Ready("monitor".into())];
    while !missing_services(names, &mark)?.is_empty() {
        if Instant::now() >= until {
            bail!(
                "no monitor is ready on stack `{stack}` after {w} s (start `hil-monitor --stack {stack}` first)"
            );
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    Ok(())
}

/// Entry point of `hil replay`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    if let Some(n) = args.speed {
        check(
            "--speed",
            n,
            n > 0.0 && n <= MAX_SPEED,
            &format!("a number in (0, {MAX_SPEED}] (times the recorded pace)"),
        )?;
    }
    if let Some(w) = args.wait_monitor {
        check(
            "--wait-monitor",
            w,
            (0.0..=MAX_WAIT_S).contains(&w),
            &format!("a number of seconds in [0, {MAX_WAIT_S}]"),
        )?;
    }
    if let Some(t) = args.tolerance {
        check("--tolerance", t, t >= 0.0, "a number ≥ 0 (units of u)")?;
    }
    if let Some(t) = args.answer_timeout {
        check(
            "--answer-timeout",
            t,
            t > 0.0 && t <= MAX_WAIT_S,
            &format!("a number of seconds in (0, {MAX_WAIT_S}]"),
        )?;
    }
    let file =
        RecordFile::open(&args.record).with_context(|| format!("{}", args.record.display()))?;
    if let Some(scenario) = &args.controller_under_test {
        return under_test::run(&under_test::UnderTest {
            file: &file,
            scenario,
            out: args
                .out
                .as_deref()
                .expect("clap: --out is required with it"),
            stack: &args.stack,
            speed: args.speed,
            tolerance: args.tolerance.unwrap_or(0.0),
            answer_timeout: Duration::from_secs_f64(args.answer_timeout.unwrap_or(10.0)),
            wait_monitor: args.wait_monitor,
            command: &args.command,
        });
    }
    let speed = args.speed.unwrap_or(1.0);
    let names = StackNames::new(&args.stack)?;
    if let Some(w) = args.wait_monitor {
        wait_for_monitor(&names, &args.stack, w)?;
    }
    let t = Transport::open(&names, "replay")?;
    let mut sink = StackSink {
        sensor: t.sensor_sender()?,
        command: t.command_sender()?,
        setpoint: t.setpoint_sender()?,
        plant_stats: t.stats_sender()?,
        controller_stats: t.stats_sender()?,
        listeners: Listeners::new(&names),
    };
    sink.listeners.look(None)?;
    let t0 = Instant::now();
    let n = replay(file.records()?, &mut sink, &MonotonicClock, speed)
        .with_context(|| format!("{}", file.path().display()))?;
    sink.listeners.look(None)?;
    println!(
        "hil replay: {n} samples of {} on stack `{}` in {:.1} s (×{speed}){}",
        file.path().display(),
        args.stack,
        t0.elapsed().as_secs_f64(),
        if sink.listeners.seen.is_empty() {
            String::new()
        } else {
            format!(", heard by {}", sink.listeners.seen.join(", "))
        }
    );
    if sink.listeners.seen.is_empty() {
        eprintln!("{}", nobody_listened(&args.stack, n, &args.record));
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
