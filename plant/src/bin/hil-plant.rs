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
use hil_plant::fmu::FmuPlant;
use hil_plant::modbus::ModbusPlant;
use hil_plant::opcua::OpcuaPlant;
use hil_plant::opcua::link::FirstConnect;
use hil_plant::process::stack::{StackCommands, StackSink};
use hil_plant::process::{
    FieldTiming, Outcome, PlantArgs, PlantLoop, PlantLoopConfig, ProcessBackend, Timing,
};
use hil_plant::{CarmaPlant, Emulator};

/// Command-line arguments (`hil run` checks a launch's with the same parser).
type Args = PlantArgs;

fn run(args: Args) -> anyhow::Result<ExitCode> {
    args.rt.apply("hil-plant", true)?;
    let sc = Scenario::from_file(&args.scenario)?;
    let overrun = sc.plant.overrun_policy();
    let timing = args.timing_flags()?.resolve(sc.ts, overrun)?;
    match sc.plant.kind {
        PlantKind::Modbus | PlantKind::Opcua => {
            let scenario = args.scenario.display().to_string();
            FieldTiming::of(&sc.plant)
                .context("validated: a field plant has its table")?
                .check(&timing)
                .context(scenario.clone())?;
            if sc.plant.kind == PlantKind::Modbus {
                let mut plant = ModbusPlant::from_scenario(&sc).context(scenario)?;
                let first = plant.connect();
                announce("modbus", plant.device(), first, "");
                return run_with(&args, &sc, timing, plant);
            }
            let mut plant = OpcuaPlant::from_scenario(&sc).context(scenario.clone())?;
            let first = match plant.link_mut().connect_checked() {
                // A node that is not what the map says, a refused certificate or identity:
                // refused before the run.
                Err(FirstConnect::Refused(why)) => {
                    return Err(anyhow::anyhow!("{scenario}: {}: {why}", plant.device()));
                }
                Err(FirstConnect::Down(why)) => Err(why),
                Ok(()) => Ok(()),
            };
            let security = format!(" ({})", plant.link().security().label());
            announce("opcua", plant.device(), first, &security);
            run_with(&args, &sc, timing, plant)
        }
        PlantKind::Cstr | PlantKind::CstrRk4 => {
            run_with(&args, &sc, timing, Emulator::from_scenario(&sc))
        }
        PlantKind::Carma => {
            let plant = CarmaPlant::from_scenario(&sc)
                .with_context(|| args.scenario.display().to_string())?;
            let m = plant.model();
            let (na, nb, nc) = m.orders();
            println!(
                "hil-plant: carma {} (na = {na}, nb = {nb}, nc = {nc}, d = {}), e(k) of variance {} seeded {}",
                plant.file().display(),
                m.d,
                plant.noise_variance(),
                plant.seed()
            );
            run_with(&args, &sc, timing, plant)
        }
        PlantKind::Fmu => {
            let wall_period_ns = match timing {
                Timing::Clocked(c) => c.period_ns,
                Timing::Lockstep { .. } => 0,
            };
            let plant = FmuPlant::from_scenario(
                &sc,
                args.out.as_deref(),
                wall_period_ns,
                Box::new(MonotonicClock),
            )?;
            let i = plant.info();
            println!(
                "hil-plant: fmu {} (FMI {}, {}, {} steps of {} s per period), u -> `{}`, y <- `{}`",
                i.model_name,
                i.fmi_version,
                i.file,
                i.steps_per_period,
                i.step_size_s,
                i.input,
                i.output
            );
            run_with(&args, &sc, timing, plant)
        }
    }
}

/// The first connect of a field plant, said before the run (a failure is retried with
/// backoff while the loop runs).
fn announce(protocol: &str, device: &str, first: Result<(), String>, detail: &str) {
    match first {
        Ok(()) => println!("hil-plant: {protocol} {device}: connected{detail}"),
        Err(why) => eprintln!(
            "hil-plant: {protocol} {device}: {why}; retrying with backoff while the loop runs"
        ),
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
    match timing {
        Timing::Clocked(c) => println!(
            "hil-plant: stack `{}`, {} ticks, period {} µs, guard {} µs, overrun {}",
            names.stack(),
            sc.samples,
            c.period_ns / 1_000,
            c.guard_ns / 1_000,
            c.overrun.as_str()
        ),
        Timing::Lockstep { .. } => {
            println!(
                "hil-plant: stack `{}`, {} ticks, lockstep",
                names.stack(),
                sc.samples
            )
        }
    }
    let listener = commands
        .listener()
        .context("the command receiver has a listener")?;
    let source = StackCommands::new(&commands, waiter.arm(&[listener])?);
    let sink = StackSink::new(sensor, stats);
    let cfg = PlantLoopConfig {
        samples: sc.samples,
        u0: sc.plant.u0,
        timing,
        watchdog: sc.plant.watchdog,
        u_range: sc
            .plant
            .u_range
            .unwrap_or([f64::NEG_INFINITY, f64::INFINITY]),
    };
    let stop = shutdown.clone();
    let mut lp = PlantLoop::new(
        plant,
        source,
        sink,
        MonotonicClock,
        Box::new(move || stop.is_raised()),
        cfg,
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
    let signal = if shutdown.is_raised() {
        format!(" (stopped by signal {})", shutdown.signal())
    } else {
        String::new()
    };
    println!("hil-plant: {summary}{signal}");
    match outcome {
        Outcome::Done => Ok(ExitCode::SUCCESS),
        Outcome::Diverged(e) => {
            eprintln!("hil-plant: {e}");
            Ok(ExitCode::from(1))
        }
    }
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
