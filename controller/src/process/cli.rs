//! The command line of `hil-controller`, in the library so that `hil run` parses a launch's
//! controller arguments with the controller's own parser, and checks them, before any
//! process starts.
//!
//! ```text
//! hil-controller --scenario FILE --stack NAME [--wake event|busy|predictive] [--margin-us M]
//! ```

use std::path::PathBuf;

use clap::Parser;

use super::wake::Wake;

/// Command-line arguments of `hil-controller`.
#[derive(Debug, Clone, Parser)]
#[command(
    name = "hil-controller",
    version,
    about = "The controller process of a HIL stack"
)]
pub struct ControllerArgs {
    /// Scenario file (TOML).
    #[arg(long)]
    pub scenario: PathBuf,
    /// Stack name (services hil/NAME/*).
    #[arg(long)]
    pub stack: String,
    /// How to wait for sensor samples: sleep on the event, poll (one core busy), or sleep
    /// until `--margin-us` before the next sample is due and poll (event fallback).
    #[arg(long, value_enum, default_value_t = Wake::Event)]
    pub wake: Wake,
    /// Predictive wake-up: how long before the next sample is due to start polling, µs.
    #[arg(long, default_value_t = 100)]
    pub margin_us: u64,
    /// Real-time settings of this process (policy, CPUs, memory lock, timer slack).
    #[command(flatten)]
    pub rt: hil_common::rt::RtArgs,
}

/// An argument of `hil-controller` that parses but cannot work.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ArgsError {
    /// `--margin-us` does not fit in nanoseconds.
    #[error("--margin-us {0}: too large (at most {max} µs)", max = u64::MAX / 1_000)]
    MarginTooLarge(u64),
}

impl ControllerArgs {
    /// The predictive wake-up's margin, ns.
    pub fn margin_ns(&self) -> Result<u64, ArgsError> {
        self.margin_us
            .checked_mul(1_000)
            .ok_or(ArgsError::MarginTooLarge(self.margin_us))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(extra: &[&str]) -> Result<ControllerArgs, clap::Error> {
        ControllerArgs::try_parse_from(
            ["hil-controller", "--scenario", "s.toml", "--stack", "demo"]
                .iter()
                .chain(extra),
        )
    }

    #[test]
    fn the_margin_is_checked_and_a_bad_wake_refused() {
        assert_eq!(parse(&[]).unwrap().margin_ns(), Ok(100_000));
        let huge = u64::MAX.to_string();
        let e = parse(&["--margin-us", &huge])
            .unwrap()
            .margin_ns()
            .unwrap_err();
        assert!(
            e.to_string()
                .starts_with(&format!("--margin-us {huge}: too large")),
            "{e}"
        );
        assert!(parse(&["--wake", "sometimes"]).is_err());
        assert_eq!(parse(&["--wake", "busy"]).unwrap().wake, Wake::Busy);
    }
}
