//! `hil`: the one command of the HIL stack.
//!
//! Each verb lives in its own module of [`cmd`] with its own `Args`; this file only parses
//! and dispatches.

use clap::{Parser, Subcommand};

mod chaos;
mod cmd;
mod controller_bench;
mod cross_host;
mod floor;
mod plant_bench;
mod plant_report;
mod preflight;
mod supervise;

use cmd::{
    bench, bridge, design, export, fmu, identify, ls, paper, probe, replay, run, setpoint,
    simulate, soak, top,
};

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
    /// Link this host's part of a stack to the other hosts' over Zenoh (runs hil-bridge).
    Bridge(bridge::Args),
    /// Change the setpoint of a running stack.
    Setpoint(setpoint::Args),
    /// List the stacks running on this host (processes, time mode, ticks, misses).
    Ls(ls::Args),
    /// Watch one running stack live: processes, misses, latency percentiles, y/y_r/u.
    Top(top::Args),
    /// Run a stack for a long time and sample every process's memory and file descriptors.
    Soak(soak::Args),
    /// Identify a CARMA model (ELS) from an excitation experiment or recorded data.
    Identify(identify::Args),
    /// Look at an FMU before it runs as a plant: inspect it, check it, pack the CSTR as one.
    Fmu(fmu::Args),
    /// Read the mapped signals of a Modbus device once (raw registers, engineering values).
    Probe(probe::Args),
    /// Export a run's record (samples.bin) as an MCAP file for Foxglove and other viewers.
    Export(export::Args),
    /// Publish a recorded run onto a stack's services at the recorded pace.
    Replay(replay::Args),
    /// Regenerate the paper's tables and figures (paper.md, SVGs, paper.html).
    Paper(paper::Args),
    /// Benchmark the loop: round trip per transport (`loop`), stacks per host (`scale`), the
    /// host's timer floor (`jitter`), the cost of watching a stack (`watch`).
    Bench(bench::Args),
}

fn main() -> std::process::ExitCode {
    let cli = Cli::parse();
    let result = match cli.cmd {
        Cmd::Design(a) => design::main(a),
        Cmd::Simulate(a) => simulate::main(a),
        Cmd::Run(a) => run::main(a),
        Cmd::Bridge(a) => bridge::main(a),
        Cmd::Setpoint(a) => setpoint::main(a),
        Cmd::Ls(a) => ls::main(a),
        Cmd::Top(a) => top::main(a),
        Cmd::Soak(a) => soak::main(a),
        Cmd::Identify(a) => identify::main(a),
        Cmd::Fmu(a) => fmu::main(a),
        Cmd::Probe(a) => probe::main(a),
        Cmd::Export(a) => export::main(a),
        Cmd::Replay(a) => replay::main(a),
        Cmd::Paper(a) => paper::main(a),
        Cmd::Bench(a) => bench::main(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            eprintln!("hil: error: {e:#}");
            std::process::ExitCode::from(2)
        }
    }
}
