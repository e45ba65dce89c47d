//! `hil fmu pack-cstr --out FILE [--fmi 2|3]`: the paper's CSTR (the `hil-fmu-cstr`
//! library, built next to `hil` by `cargo build --release -p hil-fmu-cstr`) packed as an
//! FMI 2.0 or 3.0 co-simulation FMU. Its physics is the emulator's own code, so a lockstep
//! run on it equals one on the built-in CSTR.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;

/// Arguments of `hil fmu pack-cstr`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The `.fmu` file to write.
    #[arg(long)]
    pub out: PathBuf,
    /// FMI version: 2 or 3.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u8).range(2..=3))]
    pub fmi: u8,
    /// The library (default: libhil_fmu_cstr.so next to hil, or in its deps/).
    #[arg(long)]
    pub library: Option<PathBuf>,
}

/// Entry point of `hil fmu pack-cstr`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    let library = match args.library {
        Some(l) => l,
        None => {
            let exe = std::env::current_exe().context("cannot locate the running hil")?;
            let dir = exe.parent().context("hil has no directory")?;
            hil_fmu_cstr::shared_library_next_to(dir).with_context(|| {
                format!(
                    "no libhil_fmu_cstr.so in {} or its deps/: build it with `cargo build --release -p hil-fmu-cstr`, or pass --library",
                    dir.display()
                )
            })?
        }
    };
    let version = if args.fmi == 3 {
        hil_fmu_cstr::FmiVersion::Fmi3
    } else {
        hil_fmu_cstr::FmiVersion::Fmi2
    };
    hil_fmu_cstr::pack(version, &library, &args.out)
        .with_context(|| format!("cannot write {}", args.out.display()))?;
    println!(
        "hil fmu pack-cstr: {} (FMI {}.0, from {})",
        args.out.display(),
        args.fmi,
        library.display()
    );
    Ok(ExitCode::SUCCESS)
}
