//! `hil fmu`: look at an FMU before it runs as a plant.
//!
//! ```text
//! hil fmu inspect FILE [--json]                 # what modelDescription.xml says
//! hil fmu check FILE [--scenario S] [--periods N] [--u U]   # load, initialise, step, time it
//! hil fmu pack-cstr --out FILE [--fmi 2|3]      # the paper's CSTR as an FMU (hil-fmu-cstr)
//! ```
//!
//! One file per verb: [`inspect`], [`check`], [`pack`]. A refused FMU exits 2 with the
//! reason (archive, description, platform, mapping), as `hil run` would refuse it.

pub mod check;
pub mod inspect;
pub mod pack;

use std::process::ExitCode;

/// Arguments of `hil fmu`.
#[derive(Debug, clap::Args)]
pub struct Args {
    #[command(subcommand)]
    verb: Verb,
}

#[derive(Debug, clap::Subcommand)]
enum Verb {
    /// Print an FMU's identity, capabilities, platforms, variables and default experiment.
    Inspect(inspect::Args),
    /// Load, instantiate, initialise and step an FMU; report the step cost against the period.
    Check(check::Args),
    /// Pack the paper's CSTR (the hil-fmu-cstr library) as an FMI 2.0 or 3.0 FMU.
    PackCstr(pack::Args),
}

/// Entry point of `hil fmu`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    match args.verb {
        Verb::Inspect(a) => inspect::main(a),
        Verb::Check(a) => check::main(a),
        Verb::PackCstr(a) => pack::main(a),
    }
}
