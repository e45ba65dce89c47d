//! `hil bench`: the loop (`loop`), stacks-per-host (`scale`) and timer-floor (`jitter`)
//! benchmarks, implemented by the `hil-bench` crate.

use std::process::ExitCode;

/// Arguments of `hil bench`.
pub use hil_bench::Args;

/// Entry point of `hil bench`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    hil_bench::main(args)
}
