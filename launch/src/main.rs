//! `hil`: the one command of the HIL stack.
//!
//! Each subcommand lives in its own module with its own `Args`; this file only dispatches.

use clap::{Parser, Subcommand};

mod design;
mod identify_cmd;
mod run;
mod setpoint;
mod simulate;

/// Hardware-in-the-loop control stack: UHPC, GPC, GMV/MV and PID on a CSTR.
#[derive(Debug, Parser)]
#[command(name = "hil", version, about)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Debug, Subcommand)]
enum Cmd {
    /// Design a control law and print R, S, T with its robustness analysis.
    Design(design::Args),
    /// Run a scenario offline, deterministically, in one process.
    Simulate(simulate::Args),
    /// Start, supervise and stop a whole stack (controller, plant, monitor) from one file.
    Run(run::Args),
    /// Change the setpoint of a running stack.
    Setpoint(setpoint::Args),
    /// Identify a CARMA model (ELS) from an excitation experiment or recorded data.
    Identify(identify_cmd::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.cmd {
        Cmd::Design(a) => design::main(a),
        Cmd::Simulate(a) => simulate::main(a),
        Cmd::Run(a) => run::main(a),
        Cmd::Setpoint(a) => setpoint::main(a),
        Cmd::Identify(a) => identify_cmd::main(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("hil: error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}
