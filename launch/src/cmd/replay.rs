//! `hil replay`: publish a recorded run onto a stack's services at the recorded pace.
//!
//! ```text
//! hil replay RUN_DIR|samples.bin|FILE.mcap [--stack S] [--speed N] [--wait-monitor SECONDS]
//! ```
//!
//! A `.mcap` file (from `hil export` or the monitor's live `samples.mcap`) is read back with
//! `hil_monitor::mcap_import`: each message is the record it was written from, a `null`
//! float is NaN.
//!
//! Every sample of the record goes out on `S`'s services (sensor, command, setpoint, and the
//! stats of plant and controller on a publisher each) as recorded, with its own sequence
//! number and time stamps, record i at `(t_recv_i − t_recv_0) / N` after the start
//! (`hil_monitor::replay`). A monitor on `S` (`hil-monitor --stack S ...`) records it
//! again; `hil top --stack S` shows it live. The stack must have no plant or controller of
//! its own: the sensor and command services take one publisher each, and a second one is
//! refused. With `--wait-monitor`, the replay first waits that long for the monitor's
//! readiness mark, so that nothing is published before anyone listens.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use hil_common::clock::MonotonicClock;
use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats, stats_source};
use hil_common::services::{ServiceId, StackNames};
use hil_common::transport::{Sender, Transport, TransportError, missing_services};
use hil_monitor::mcap_import::{ImportError, records};
use hil_monitor::record::{Record, RecordReader, Sample};
use hil_monitor::replay::{ReplaySink, replay};

/// Fastest replay, × the recorded pace.
pub const MAX_SPEED: f64 = 10_000.0;

/// Arguments of `hil replay`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// A run directory (its samples.bin), a samples.bin file or an MCAP file (`.mcap`).
    pub record: PathBuf,
    /// Stack to publish on.
    #[arg(long, default_value = "replay")]
    pub stack: String,
    /// Times the recorded pace (1 = as recorded; (0, 10000]).
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Wait up to this long for the stack's monitor to be ready before the first sample, s.
    #[arg(long, value_name = "SECONDS")]
    pub wait_monitor: Option<f64>,
}

/// The records to replay: `samples.bin` or an MCAP file's messages.
enum Records<'a> {
    Bin(RecordReader<std::io::BufReader<std::fs::File>>),
    Mcap(Box<dyn Iterator<Item = Result<Record, ImportError>> + 'a>),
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

/// Entry point of `hil replay`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    if !(args.speed.is_finite() && args.speed > 0.0 && args.speed <= MAX_SPEED) {
        bail!(
            "--speed {}: must be a number in (0, {MAX_SPEED}] (times the recorded pace)",
            args.speed
        );
    }
    if let Some(w) = args.wait_monitor
        && !(w.is_finite() && (0.0..=3_600.0).contains(&w))
    {
        bail!("--wait-monitor {w}: must be a number of seconds in [0, 3600]");
    }
    let path = if args.record.is_dir() {
        args.record.join("samples.bin")
    } else {
        args.record.clone()
    };
    let is_mcap = path.extension().is_some_and(|e| e == "mcap");
    // An MCAP file is read whole (compressed; its chunks are decoded one at a time).
    let mcap_bytes = if is_mcap {
        std::fs::read(&path).with_context(|| format!("{}: cannot read", path.display()))?
    } else {
        Vec::new()
    };
    let reader = if is_mcap {
        Records::Mcap(Box::new(
            records(&mcap_bytes).with_context(|| format!("{}", path.display()))?,
        ))
    } else {
        Records::Bin(RecordReader::open(&path).with_context(|| format!("{}", path.display()))?)
    };
    let names = StackNames::new(&args.stack)?;
    if let Some(w) = args.wait_monitor {
        let until = Instant::now() + Duration::from_secs_f64(w);
        let mark = [ServiceId::Ready("monitor".into())];
        while !missing_services(&names, &mark)?.is_empty() {
            if Instant::now() >= until {
                bail!(
                    "no monitor is ready on stack `{}` after {w} s (start `hil-monitor --stack {}` first)",
                    args.stack,
                    args.stack
                );
            }
            std::thread::sleep(Duration::from_millis(10));
        }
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
    let n = match reader {
        Records::Bin(r) => replay(r, &mut sink, &MonotonicClock, args.speed)?,
        Records::Mcap(r) => replay(r, &mut sink, &MonotonicClock, args.speed)
            .with_context(|| format!("{}", path.display()))?,
    };
    println!(
        "hil replay: {n} samples of {} on stack `{}` in {:.1} s (×{})",
        path.display(),
        args.stack,
        t0.elapsed().as_secs_f64(),
        args.speed
    );
    Ok(ExitCode::SUCCESS)
}
