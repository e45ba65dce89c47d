//! `hil bridge`: run `hil-bridge` (next to `hil`) with the given arguments.
//!
//! ```text
//! hil bridge --stack NAME --host HOST --here ROLES [--listen tcp/HOST:PORT]... [--connect tcp/HOST:PORT]...
//!            [--zenoh-config FILE] [--tls-root-ca F --tls-cert F --tls-key F] [--out DIR]
//! ```
//!
//! The bridge is a binary of its own (crate `hil-bridge`) so that `hil` and the processes
//! that do not bridge never link Zenoh; `hil run FILE --host NAME` starts it itself. See
//! `hil-bridge --help` and the README, "Across machines".

use std::os::unix::process::CommandExt;
use std::process::ExitCode;

use anyhow::Context;

/// Arguments of `hil bridge`: everything goes to `hil-bridge`.
#[derive(Debug, clap::Args)]
#[command(disable_help_flag = true)]
pub struct Args {
    /// The arguments of `hil-bridge` (`hil bridge --help` shows them).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub args: Vec<String>,
}

/// The `hil-bridge` next to the running `hil`.
pub fn bridge_binary() -> anyhow::Result<std::path::PathBuf> {
    let exe = std::env::current_exe().context("cannot locate the running hil executable")?;
    let p = exe
        .parent()
        .context("the hil executable has no directory")?
        .join("hil-bridge");
    anyhow::ensure!(
        p.is_file(),
        "the bridge binary {} does not exist (it is looked up next to hil; build it: `cargo build --release -p hil-bridge`, or `cargo install --locked --path bridge`)",
        p.display()
    );
    Ok(p)
}

/// Entry point of `hil bridge`: replaces this process with `hil-bridge`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    let bin = bridge_binary()?;
    let err = std::process::Command::new(&bin).args(&args.args).exec();
    Err(anyhow::anyhow!("cannot run {}: {err}", bin.display()))
}
