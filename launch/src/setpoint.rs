//! `hil setpoint`.

use std::process::ExitCode;

/// Arguments of `hil setpoint`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Entry point of `hil setpoint`.
pub fn main(_args: Args) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`hil setpoint` is being built")
}
