//! `hil simulate`.

use std::process::ExitCode;

/// Arguments of `hil simulate`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Entry point of `hil simulate`.
pub fn main(_args: Args) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`hil simulate` is being built")
}
