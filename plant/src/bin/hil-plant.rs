//! `hil-plant`: the plant process. Parses its arguments and wires the scenario's backend (the
//! CSTR emulator, the field bridge for `[plant] kind = "modbus"` or `"opcua"`, a co-simulation FMU
//! for `kind = "fmu"`, or an identified CARMA model for `kind = "carma"`) into the tick loop
//! of `hil_plant::process` over the stack's iceoryx2 services; `docs/timing.md` says what one
//! tick does.
//!
//! ```text
//! hil-plant --scenario FILE --stack NAME [--time-scale N | --lockstep] [--guard-us G] [--spin-us S] [--out DIR]
//! ```
//!
//! Exit codes: 0 the run ended (all ticks, or SIGINT/SIGTERM after a final `END_OF_RUN`
//! tick); 1 the plant diverged; 2 bad arguments, scenario or transport.

use std::process::ExitCode;

use anyhow::Context;
use clap::Parser;
use hil_common::Scenario;
use hil_common::clock::MonotonicClock;
use hil_common::scenario::PlantKind;
use hil_common::services::StackNames;
use hil_common::transport::{ShutdownFlag, Transport};
use hil_plant::Emulator;
use hil_plant::process::stack::{StackCommands, StackSink};
use hil_plant::process::{
    FieldTiming, PlantArgs, PlantLoop, PlantLoopConfig, ProcessBackend, Timing, exit, open, wiring,
};

/// Command-line arguments (`hil run` checks a launch's with the same parser).
type Args = PlantArgs;

fn run(args: Args) -> anyhow::Result<ExitCode> {
    args.rt.apply("hil-plant", true)?;
    let sc = Scenario::from_file(&args.scenario)?;
    let overrun = sc.plant.overrun_policy();
    let timing = args.timing_flags()?.resolve(sc.ts, overrun)?;
    let scenario = args.scenario.display().to_string();
    match sc.plant.kind {
        PlantKind::Modbus | PlantKind::Opcua => {
            FieldTiming::of(&sc.plant)
                .context("validated: a field plant has its table")?
                .check(&timing)
                .context(scenario.clone())?;
            if sc.plant.kind == PlantKind::Modbus {
                let plant = open::modbus(&sc).context(scenario)?;
                return run_with(&args, &sc, timing, plant);
            }
            let plant = open::opcua(&sc).context(scenario)?;
            run_with(&args, &sc, timing, plant)
        }
        PlantKind::Cstr | PlantKind::CstrRk4 => {
            run_with(&args, &sc, timing, Emulator::from_scenario(&sc))
        }
        PlantKind::Carma => {
            let plant = open::carma(&sc).context(scenario)?;
            run_with(&args, &sc, timing, plant)
        }
        PlantKind::Fmu => {
            let plant = open::fmu(&sc, args.out.as_deref(), &timing)?;
            run_with(&args, &sc, timing, plant)
        }
    }
}

fn run_with<P: ProcessBackend>(
    args: &Args,
    sc: &Scenario,
    timing: Timing,
    plant: P,
) -> anyhow::Result<ExitCode> {
    let shutdown = ShutdownFlag::install()?;
    let names = StackNames::new(&args.stack)?;
    let transport = Transport::open(&names, "plant")?;
    let sensor = transport.sensor_sender()?;
    let commands = transport.command_receiver()?;
    let stats = transport.stats_sender()?;
    let waiter = transport.waiter()?;
    let ready = transport.announce_ready()?;
    // Wake the subscribers so that they attach to the new publisher, and attach to the
    // controller's command publisher, before the clock starts.
    sensor.notify()?;
    commands.drain_into(&mut Vec::new())?;
    println!("{}", wiring::start_line(names.stack(), sc.samples, &timing));
    let listener = commands
        .listener()
        .context("the command receiver has a listener")?;
    let source = StackCommands::new(&commands, waiter.arm(&[listener])?);
    let sink = StackSink::new(sensor, stats);
    let stop = shutdown.clone();
    let mut lp = PlantLoop::new(
        plant,
        source,
        sink,
        MonotonicClock,
        Box::new(move || stop.is_raised()),
        PlantLoopConfig::from_scenario(sc, timing),
    );
    let started = std::time::Instant::now();
    let outcome = lp.run();
    let summary = lp.summary();
    // A run that ended in its first ticks must not take its samples with it.
    hil_common::transport::linger_since(started);
    // Release every port before the node (a clean drop leaves no dead node behind).
    let (plant, source, sink) = lp.into_parts();
    drop(source);
    drop(sink);
    drop((commands, waiter, ready, transport));
    let finished = plant.finish(args.out.as_deref());
    drop(plant);
    let outcome = outcome?;
    finished?;
    let signal = shutdown.is_raised().then(|| shutdown.signal());
    Ok(exit::report(&summary, signal, outcome))
}

fn main() -> ExitCode {
    let args = Args::parse();
    match run(args).context("hil-plant") {
        Ok(code) => code,
        Err(e) => {
            eprintln!("{e:#}");
            ExitCode::from(2)
        }
    }
}
