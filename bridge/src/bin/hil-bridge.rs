//! `hil-bridge --stack NAME --host HOST --here ROLES [--listen EP]... [--connect EP]... [--zenoh-config FILE] [--out DIR]`
//!
//! Runs until SIGINT/SIGTERM, then writes `<out>/bridge.json`. Exit codes
//! (`hil_common::exit_code`): 0 stopped on request; 1 the link or the local services failed
//! (a peer that never appeared, a second bridge for the same services); 2 bad arguments.

use std::process::ExitCode;

use clap::Parser;
use hil_bridge::cli::Args;
use hil_bridge::run::{BridgeError, run};
use hil_common::transport::ShutdownFlag;

fn main() -> ExitCode {
    let args = Args::parse();
    let shutdown = match ShutdownFlag::install() {
        Ok(s) => s,
        Err(e) => {
            eprintln!("hil-bridge: error: {e}");
            return ExitCode::from(1);
        }
    };
    let options = match args.options() {
        Ok(o) => o,
        Err(e) => {
            eprintln!("hil-bridge: error: {e}");
            return ExitCode::from(2);
        }
    };
    match run(&options, &shutdown) {
        Ok(_) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("hil-bridge: error: {e}");
            ExitCode::from(match e {
                BridgeError::Link(hil_bridge::link::LinkError::ConfigFile { .. })
                | BridgeError::Link(hil_bridge::link::LinkError::TlsFile { .. }) => 2,
                _ => 1,
            })
        }
    }
}
