//! The command line of `hil-plant`, in the library so that `hil run` parses a launch's
//! plant arguments with the plant's own parser, and checks them with the plant's own
//! [`TimingFlags::resolve`], before any process starts.
//!
//! ```text
//! hil-plant --scenario FILE --stack NAME [--time-scale N | --lockstep] [--guard-us G] [--spin-us S] [--out DIR]
//! ```

use std::path::PathBuf;

use clap::Parser;
use hil_common::time_mode::{TimeModeArgs, TimeScaleError};

use super::config::TimingFlags;

/// Command-line arguments of `hil-plant`.
#[derive(Debug, Clone, Parser)]
#[command(
    name = "hil-plant",
    version,
    about = "The plant process of a HIL stack"
)]
pub struct PlantArgs {
    /// Scenario file (TOML).
    #[arg(long)]
    pub scenario: PathBuf,
    /// Stack name (services hil/NAME/*).
    #[arg(long)]
    pub stack: String,
    /// `--time-scale N` (the period is ts / N) or `--lockstep`; real time without either.
    #[command(flatten)]
    pub time: TimeModeArgs,
    /// Guard before each tick, µs: a command must arrive by t_{k+1} − guard to be applied
    /// at t_{k+1}. Default: a tenth of the period.
    #[arg(long)]
    pub guard_us: Option<u64>,
    /// Lockstep only: give up when no command arrives for this long, seconds.
    #[arg(long, default_value_t = 10.0)]
    pub lockstep_timeout_s: f64,
    /// Sleep until this long before each tick, then spin to the exact instant, µs (0: sleep
    /// to the tick; the wake-up latency of an idle CPU then adds to the tick lateness).
    #[arg(long, default_value_t = 0)]
    pub spin_us: u64,
    /// Directory for the backend's exit report (`modbus.json` for a Modbus plant).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Real-time settings of this process (policy, CPUs, memory lock, timer slack).
    #[command(flatten)]
    pub rt: hil_common::rt::RtArgs,
}

impl PlantArgs {
    /// The timing flags, unchecked: [`TimingFlags::resolve`] checks them against the
    /// scenario's period.
    pub fn timing_flags(&self) -> Result<TimingFlags, TimeScaleError> {
        Ok(TimingFlags {
            time: self.time.time_mode()?,
            lockstep_timeout_s: self.lockstep_timeout_s,
            guard_us: self.guard_us,
            spin_us: self.spin_us,
        })
    }
}
