//! `hil run`.

use std::process::ExitCode;

/// Arguments of `hil run`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Entry point of `hil run`.
pub fn main(_args: Args) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`hil run` is being built")
}
