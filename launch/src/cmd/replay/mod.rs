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
use hil_common::transport::{Sender, Transport, TransportError, missing_services};
use hil_monitor::record::Sample;
use hil_monitor::record_file::RecordFile;
use hil_monitor::replay::{ReplaySink, replay};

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

/// The stack's publishers, one per service (two for stats).
struct StackSink {
    sensor: Sender<SensorSample>,
    command: Sender<ActuatorCommand>,
    setpoint: Sender<Setpoint>,
    plant_stats: Sender<Stats>,
    controller_stats: Sender<Stats>,
}

impl ReplaySink for StackSink {
    type Error = TransportError;
    fn publish(&mut self, sample: &Sample, _now_ns: u64) -> Result<(), TransportError> {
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
    };
    let t0 = Instant::now();
    let n = replay(file.records()?, &mut sink, &MonotonicClock, speed)
        .with_context(|| format!("{}", file.path().display()))?;
    println!(
        "hil replay: {n} samples of {} on stack `{}` in {:.1} s (×{speed})",
        file.path().display(),
        args.stack,
        t0.elapsed().as_secs_f64(),
    );
    Ok(ExitCode::SUCCESS)
}
