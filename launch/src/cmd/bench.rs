//! `hil bench`: the loop (`loop`), stacks-per-host (`scale`) and timer-floor (`jitter`)
//! benchmarks of the `hil-bench` crate, and what watching costs the loop (`watch`,
//! `hil_launch::watch::overhead`, next to the watchers it measures).

use std::process::ExitCode;

use clap::Subcommand;

/// Arguments of `hil bench`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// What watching costs the loop: sensor→command and tick lateness with a `hil top`
    /// attached and the metrics scraped at 1 Hz, against runs without, alternated.
    Watch(hil_launch::watch::overhead::WatchArgs),
    /// The plant's tick cost: the built-in CSTR against the CSTR packed as an FMU.
    PlantStep(crate::plant_bench::Args),
    /// What a controller costs the loop: hil-controller against a program of yours (a
    /// Python controller), sensor→command and CPU per tick, alternated; then a soak.
    Controller(crate::controller_bench::Args),
    #[command(flatten)]
    Crate(hil_bench::BenchCmd),
}

/// Entry point of `hil bench`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    match args.cmd {
        Cmd::Watch(a) => hil_launch::watch::overhead::main(a),
        Cmd::PlantStep(a) => crate::plant_bench::main(a),
        Cmd::Controller(a) => crate::controller_bench::main(a),
        Cmd::Crate(c) => hil_bench::main(c),
    }
}
