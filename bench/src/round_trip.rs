//! `hil bench loop`: the plant → controller → plant round trip between two processes, per
//! transport (see `mode.rs`), back to back and at a fixed period.
//!
//! ```text
//! hil bench loop [--mode M]... [--warmup N] [--iterations N] [--periodic N] [--period-us T]
//!                [--rounds R] [--placement free|same|split] [--scenario FILE] [--out DIR]
//! ```
//!
//! Prints the tables (µs, ratios to `iox-stack`), writes `DIR/loop.json` and `DIR/loop.csv`
//! (default `target/bench/`). Each mode runs on its own iceoryx2 domain (stack
//! `b<pid>_<mode>`) and temp directory, removed afterwards.

use std::path::PathBuf;
use std::process::ExitCode;

use hil_common::clock::NS_PER_S;
use hil_common::histogram::Unit;

use crate::machine::{Machine, loadavg};
use crate::mode::Mode;
use std::sync::atomic::Ordering;
use std::sync::{Arc, Mutex};

use hil_common::progress::{Line, Status, say};

use crate::ping::{Measured, Placement, Plan, ROUND_TRIPS, measure, pin_to, start_watchdog};
use crate::report::LoopReport;

/// Arguments of `hil bench loop`.
#[derive(Debug, clap::Args)]
pub struct LoopArgs {
    /// Transports to measure (repeat; default: all, `iox-stack` first).
    #[arg(long, value_enum)]
    pub mode: Vec<Mode>,
    /// Unrecorded round trips before measuring.
    #[arg(long, default_value_t = 2_000)]
    pub warmup: u64,
    /// Measured back-to-back round trips.
    #[arg(long, default_value_t = 100_000)]
    pub iterations: u64,
    /// Measured periodic round trips (10 s per mode at the default period).
    #[arg(long, default_value_t = 10_000)]
    pub periodic: u64,
    /// Period of the periodic phase, µs.
    #[arg(long, default_value_t = 1_000)]
    pub period_us: u64,
    /// Scenario of the plant and the controller.
    #[arg(long, default_value = "scenarios/fig4.toml")]
    pub scenario: PathBuf,
    /// Rounds: every mode runs this many times in turn, each with 1/rounds of the
    /// iterations (histograms merged), so that a change of background load over the run
    /// falls on every mode alike.
    #[arg(long, default_value_t = 5)]
    pub rounds: u64,
    /// Where ping and pong run: `free` (the scheduler's choice), `same` (both on CPU 0) or
    /// `split` (CPU 0 and CPU 1).
    #[arg(long, value_enum, default_value_t = Placement::Free)]
    pub placement: Placement,
    /// Output directory of loop.json and loop.csv.
    #[arg(long, default_value = "target/bench")]
    pub out: PathBuf,
}

/// Entry point of `hil bench loop`.
pub fn main(args: LoopArgs) -> anyhow::Result<ExitCode> {
    let modes = if args.mode.is_empty() {
        Mode::ALL.to_vec()
    } else {
        args.mode.clone()
    };
    // Two spinners on one CPU hand over only when the scheduler preempts one of them
    // (milliseconds per hop): not a transport figure, and 100,000 of them take minutes.
    let (modes, skipped): (Vec<Mode>, Vec<Mode>) = modes
        .into_iter()
        .partition(|m| !(args.placement == Placement::Same && m.spins()));
    for m in &skipped {
        println!(
            "skipping {}: both sides spin, which one CPU cannot run at once",
            m.name()
        );
    }
    anyhow::ensure!(!modes.is_empty(), "no mode left to measure");
    anyhow::ensure!(args.period_us > 0, "--period-us must be > 0");
    anyhow::ensure!(args.rounds > 0, "--rounds must be > 0");
    let plan = Plan {
        warmup: args.warmup,
        back_to_back: args.iterations,
        periodic: args.periodic,
        period_ns: args.period_us * 1_000,
        timeout_ns: 5 * NS_PER_S,
    };
    let mut machine = Machine::probe();
    println!(
        "hil bench loop: {} CPUs ({}), load {}; {} warm-up, {} back-to-back, {} at {} µs",
        machine.nproc,
        machine.cpu_model(),
        machine.load_before,
        plan.warmup,
        plan.back_to_back,
        plan.periodic,
        args.period_us
    );
    let (ping_cpu, pong_cpu) = args.placement.cpus();
    if let Some(cpu) = ping_cpu {
        pin_to(cpu)?;
    }
    start_watchdog(30 * NS_PER_S);
    let run_id = format!("b{}", std::process::id());
    // Round r measures its share of the iterations (the first rounds take the remainder).
    let share = |n: u64, r: u64| n / args.rounds + u64::from(r < n % args.rounds);
    let mut results: Vec<(Mode, Measured)> = Vec::new();
    // On a terminal: one line of round trips done against all of them, with the mode in
    // hand; the loop itself only bumps a relaxed counter.
    let expected =
        modes.len() as u64 * (args.rounds * plan.warmup + plan.back_to_back + plan.periodic);
    let now = Arc::new(Mutex::new(String::new()));
    let shown = now.clone();
    let line = Line::start("", expected, "round trips", move || {
        let base = ROUND_TRIPS.load(Ordering::Relaxed);
        move || {
            Some(Status {
                done: ROUND_TRIPS.load(Ordering::Relaxed) - base,
                message: shown.lock().map(|s| s.clone()).unwrap_or_default(),
            })
        }
    });
    for r in 0..args.rounds {
        say(
            line.as_ref(),
            &format!("round {} of {}, load {}", r + 1, args.rounds, loadavg()),
        );
        for &mode in &modes {
            if let Ok(mut s) = now.lock() {
                *s = format!("round {}/{} · {}", r + 1, args.rounds, mode.name());
            }
            let chunk = Plan {
                back_to_back: share(plan.back_to_back, r),
                periodic: share(plan.periodic, r),
                ..plan
            };
            let m = measure(mode, &chunk, &args.scenario, &run_id, pong_cpu)?;
            let b = m.back_to_back.rtt.summary(Unit::Us);
            let p = m.periodic.rtt.summary(Unit::Us);
            say(
                line.as_ref(),
                &format!(
                    "  {:<18} back-to-back p50 {:>7.1} p99 {:>7.1} µs | periodic p50 {:>7.1} p99 {:>7.1} µs",
                    mode.name(),
                    b.p50,
                    b.p99,
                    p.p50,
                    p.p99
                ),
            );
            match results.iter_mut().find(|(x, _)| *x == mode) {
                Some((_, acc)) => acc.merge(&m),
                None => results.push((mode, m)),
            }
        }
    }
    if let Some(l) = line {
        l.finish();
    }
    machine.load_after = loadavg();
    let command = std::env::args().collect::<Vec<_>>().join(" ");
    let mut report = LoopReport::new(machine, command, run_id, &plan, &results);
    report.rounds = args.rounds;
    report.placement = args.placement;
    print!("{}", report.table());
    report.write(&args.out)?;
    println!(
        "load after: {}; wrote {}/loop.json and loop.csv",
        report.machine.load_after,
        args.out.display()
    );
    Ok(ExitCode::SUCCESS)
}
