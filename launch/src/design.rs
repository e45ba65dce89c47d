//! `hil design`.

use std::process::ExitCode;

/// Arguments of `hil design`.
#[derive(Debug, clap::Args)]
pub struct Args {}

/// Entry point of `hil design`.
pub fn main(_args: Args) -> anyhow::Result<ExitCode> {
    anyhow::bail!("`hil design` is being built")
}
