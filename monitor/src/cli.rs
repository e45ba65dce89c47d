//! Command line of `hil-monitor`.

use crate::report::TimeMode;
use clap::Parser;
use hil_common::time_mode::{TimeModeArgs, TimeScaleError};
use std::path::PathBuf;

/// Records every sample of a running stack and writes trajectory.csv, samples.bin,
/// report.json, report.md, trajectory.svg and latency.svg into the output directory.
#[derive(Debug, Clone, PartialEq, Parser)]
#[command(name = "hil-monitor", version, about)]
pub struct Args {
    /// Scenario file (TOML) the stack runs.
    #[arg(long, value_name = "FILE")]
    pub scenario: PathBuf,
    /// Stack name: services hil/NAME/*, in the stack's own iceoryx2 domain.
    #[arg(long, value_name = "NAME")]
    pub stack: String,
    /// Output directory (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// The stack's time mode: `--time-scale N` (Ts / N per tick) or `--lockstep`; real
    /// time without either.
    #[command(flatten)]
    pub time: TimeModeArgs,
    /// Serve live metrics (OpenMetrics text, `GET /metrics`) on ADDR, e.g. 127.0.0.1:9464;
    /// overrides the scenario's `[monitor] metrics`. Loopback only unless the scenario sets
    /// `metrics_remote = true`.
    #[arg(long, value_name = "ADDR")]
    pub metrics: Option<String>,
    /// Continue the run directory's `samples.bin` instead of starting it anew: a monitor
    /// restarted after it died (`hil run` passes it). The record must be of this stack and
    /// scenario (`samples.json`); a partial last record is cut off, and the report covers
    /// the whole run.
    #[arg(long)]
    pub resume: bool,
    /// The monitor's own real-time settings (normal priority by default).
    #[command(flatten)]
    pub rt: hil_common::rt::RtArgs,
}

impl Args {
    /// The time mode these flags select.
    pub fn time_mode(&self) -> Result<TimeMode, TimeScaleError> {
        self.time.time_mode()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(args: &[&str]) -> Result<Args, clap::Error> {
        Args::try_parse_from(
            [
                "hil-monitor",
                "--scenario",
                "s.toml",
                "--stack",
                "demo",
                "--out",
                "runs/x",
            ]
            .iter()
            .chain(args),
        )
    }

    #[test]
    fn time_flags() {
        assert_eq!(parse(&[]).unwrap().time_mode(), Ok(TimeMode::Realtime));
        assert_eq!(
            parse(&["--time-scale", "300"]).unwrap().time_mode(),
            Ok(TimeMode::Scaled(300.0))
        );
        assert_eq!(
            parse(&["--lockstep"]).unwrap().time_mode(),
            Ok(TimeMode::Lockstep)
        );
        assert!(parse(&["--lockstep", "--time-scale", "2"]).is_err());
        assert!(parse(&["--time-scale", "0"]).is_err());
        assert!(parse(&["--time-scale", "inf"]).is_err());
        assert!(Args::try_parse_from(["hil-monitor", "--stack", "x", "--out", "y"]).is_err());
    }

    #[test]
    fn real_time_flags() {
        let a = parse(&["--rt", "rr:5", "--cpus", "0"]).unwrap();
        let s = a.rt.settings().unwrap();
        assert_eq!(s.to_args(), ["--rt", "rr:5", "--cpus", "0"]);
        assert!(parse(&[]).unwrap().rt.settings().unwrap().is_default());
        assert!(parse(&["--resume"]).unwrap().resume && !parse(&[]).unwrap().resume);
        assert!(parse(&["--rt", "fifo:0"]).is_err());
    }
}
