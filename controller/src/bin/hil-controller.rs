//! `hil-controller`: the controller process. Parses its arguments and wires the scenario's
//! law into the loop of `hil_controller::process` over the stack's iceoryx2 services: every
//! sensor sample k is answered with the command u(k); `docs/timing.md` says what one
//! iteration does.
//!
//! ```text
//! hil-controller --scenario FILE --stack NAME [--wake event|busy|predictive] [--margin-us M]
//! ```
//!
//! Exits 0 after answering the `END_OF_RUN` sample, or on SIGINT/SIGTERM after the sample
//! in hand; 2 on bad arguments, scenario or transport.

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use hil_common::Scenario;
use hil_common::clock::MonotonicClock;
use hil_common::services::StackNames;
use hil_common::transport::{ShutdownFlag, Transport};
use hil_controller::Controller;
use hil_controller::process::stack::{StackInputs, StackOutputs};
use hil_controller::process::{ControlLoop, ControllerArgs, Outcome};

/// Command-line arguments (`hil run` checks a launch's with the same parser).
type Args = ControllerArgs;

fn run(args: Args) -> anyhow::Result<ExitCode> {
    args.rt.apply("hil-controller", true)?;
    let shutdown = ShutdownFlag::install()?;
    let sc = Scenario::from_file(&args.scenario)?;
    let names = StackNames::new(&args.stack)?;
    let margin_ns = args.margin_ns()?;
    let controller = Controller::from_scenario(&sc)
        .with_context(|| format!("{}: design", args.scenario.display()))?;
    let transport = Transport::open(&names, "controller")?;
    let inputs = StackInputs::new(transport.sensor_receiver()?, transport.setpoint_receiver()?);
    let outputs = StackOutputs::new(transport.command_sender()?, transport.stats_sender()?);
    let ready = transport.announce_ready()?;
    println!(
        "hil-controller: stack `{}`, law {}, wake {:?}",
        names.stack(),
        sc.controller.law.as_str(),
        args.wake
    );
    let stop = shutdown.clone();
    let mut lp = ControlLoop::new(
        controller,
        args.wake,
        margin_ns,
        inputs,
        outputs,
        MonotonicClock,
        Box::new(move || stop.is_raised()),
    );
    let started = std::time::Instant::now();
    let outcome = lp.run();
    let c = lp.counters();
    // A run that ended in its first ticks must not take its commands with it.
    hil_common::transport::linger_since(started);
    // Release every port before the node (a clean drop leaves no dead node behind).
    drop(lp.into_parts());
    drop(ready);
    drop(transport);
    // A signal names the end even when the END_OF_RUN sample came first: hil run forwards
    // its SIGINT to the plant as well, whose last sample can overtake this process's signal.
    let end = match (outcome?, shutdown.signal()) {
        (Outcome::EndOfRun, 0) => "end of run".to_string(),
        (_, signal) => format!("stopped by signal {signal}"),
    };
    println!(
        "hil-controller: {} iterations, {} rejected, {} lost, max law cost {} ns ({end})",
        c.iterations, c.rejected_inputs, c.lost_inputs, c.compute_ns_max
    );
    Ok(ExitCode::SUCCESS)
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(args).context("hil-controller") {
        Ok(code) => code,
        Err(e) => {
            eprintln!("{e:#}");
            ExitCode::from(2)
        }
    }
}
