//! `hil-monitor --scenario FILE --stack NAME --out DIR [--time-scale N | --lockstep] [--metrics ADDR] [--resume] [--rt ...]`
//!
//! Subscribes to the stack, records until the run ends (END_OF_RUN and its command, a grace
//! time after END_OF_RUN, both peers' final stats, the loop's processes gone, or
//! SIGINT/SIGTERM), writes the run's
//! files and prints a one-line summary. Exit codes (`hil_common::exit_code`): 0 the run was
//! recorded (also when it fails the scenario's `[monitor] min_good_fraction`: the report's
//! `failed_check` says why, and `hil run` exits 1 on it); 1 the transport failed (the report is still written); 2 bad arguments or
//! scenario, or a real-time setting could not be obtained with `--rt-required`; 3 out of
//! space: an output file (or the run directory) could not be written because its file
//! system is full; 4 an output file could not be written for another reason (read-only or
//! removed run directory). With 3 or 4 the monitor recorded to the end in memory and wrote
//! what it could, the report first; stderr and `report.json` `output_errors` name each file
//! and its OS error.
//! A failure to serve the metrics address is exit 2.
//!
//! With `--resume` (a monitor restarted by `hil run`) it continues the run directory's
//! `samples.bin` (`hil_monitor::resume`): it subscribes first, so that nothing published
//! while it reads the record back is lost, then rebuilds its state from the record and
//! appends after it. Another run's record or a corrupt one is exit 2, files untouched.
//!
//! With `--metrics ADDR` (or the scenario's `[monitor] metrics`) it serves live metrics
//! (`hil_monitor::metrics`) while it records; the endpoint closes when the recording ends.

use clap::Parser;
use hil_common::Scenario;
use hil_common::clock::MonotonicClock;
use hil_common::exit_code;
use hil_common::services::{Depth, StackNames};
use hil_common::transport::{ShutdownFlag, TransportError};
use hil_monitor::cli::Args;
use hil_monitor::metrics::{Metered, Metrics, MetricsServer};
use hil_monitor::output::exit_code_of;
use hil_monitor::pump::{PumpConfig, PumpEnd, pump};
use hil_monitor::resume::RecordOrigin;
use hil_monitor::say;
use hil_monitor::source::StackSource;
use hil_monitor::{EndReason, MonitorError, RecorderConfig, RunMeta, Session};
use std::process::ExitCode;
use std::sync::{Arc, Mutex};
use std::time::Duration;

fn main() -> ExitCode {
    let args = Args::parse();
    match run(&args) {
        Ok(code) => code,
        Err(e) => {
            say::err(&format!("hil-monitor: error: {e}"));
            ExitCode::from(match &e {
                MonitorError::Create { source, .. } => exit_code::for_write_error(source),
                _ => 2,
            })
        }
    }
}

fn run(args: &Args) -> Result<ExitCode, MonitorError> {
    // First: a signal during start-up must not kill the process before it wrote its files.
    let shutdown = ShutdownFlag::install()?;
    let rt = args.rt.apply("hil-monitor", false)?;
    let scenario = Scenario::from_file(&args.scenario)?;
    let names = StackNames::new(&args.stack).map_err(TransportError::from)?;
    let phi = hil_controller::phi_params(&scenario);
    let mode = args.time_mode()?;
    let mut meta = RunMeta::from_scenario(&scenario, names.stack(), mode, phi);
    meta.monitor_rt = Some(rt);
    let queue = hil_common::services::monitor_queue(&scenario.monitor, mode.period_s(scenario.ts))
        .map_err(|e| {
            MonitorError::Scenario(hil_common::ConfigError::Parse {
                file: args.scenario.display().to_string(),
                reason: e.to_string(),
            })
        })?;
    let depth = Depth {
        queue,
        history: hil_common::services::monitor_history(queue, mode.period_s(scenario.ts)),
    };
    let period_ns = mode.period_ns(scenario.ts);
    let period = period_ns.map(Duration::from_nanos);
    let cfg = RecorderConfig::new(scenario.ts, phi)
        .with_queue(queue)
        .with_period_ns(period_ns);
    let text = std::fs::read_to_string(&args.scenario).map_err(|e| {
        MonitorError::Scenario(hil_common::ConfigError::Parse {
            file: args.scenario.display().to_string(),
            reason: e.to_string(),
        })
    })?;
    let origin = RecordOrigin::new(names.stack(), &text);
    // A restarted monitor subscribes before it reads the record back: what the plant
    // publishes meanwhile waits in its queue.
    let early = args
        .resume
        .then(|| StackSource::open(&names, depth, period));
    let mut session = if args.resume {
        Session::resume(&args.out, meta, cfg, origin)?
    } else {
        Session::start(&args.out, meta, cfg, origin)?
    };
    if scenario.monitor.records_mcap() {
        session = session.with_mcap();
    }

    let metrics = match args
        .metrics
        .as_deref()
        .or(scenario.monitor.metrics.as_deref())
    {
        Some(addr) => {
            if let Some(why) =
                hil_common::scenario::metrics_addr_problem(addr, scenario.monitor.metrics_remote)
            {
                return Err(MonitorError::Metrics(format!("--metrics {addr}: {why}")));
            }
            let m = Arc::new(Mutex::new(Metrics::new(names.stack())));
            let addr = addr.parse().expect("checked above");
            let srv = MetricsServer::start(addr, m.clone(), names.clone())
                .map_err(MonitorError::Metrics)?;
            say::out(&format!(
                "hil-monitor: metrics on http://{}/metrics",
                srv.addr()
            ));
            Some((m, srv))
        }
        None => None,
    };
    let end = match early.unwrap_or_else(|| StackSource::open(&names, depth, period)) {
        Ok(source) => {
            let mut source = Metered::new(source, metrics.as_ref().map(|(m, _)| m.clone()));
            let end = pump(
                &mut source,
                &mut session,
                &|| shutdown.is_raised(),
                &PumpConfig::for_period(period).resumed(args.resume),
                &MonotonicClock,
            );
            drop(source); // release the iceoryx2 node before the (slower) plotting
            drop(metrics); // the recording is over: the endpoint closes
            end
        }
        Err(e) => PumpEnd {
            reason: EndReason::TransportError,
            error: Some(e.to_string()),
        },
    };
    if let Some(e) = &end.error {
        say::err(&format!("hil-monitor: {}: {e}", end.reason.as_str()));
    }
    let transport_failed = end.reason == EndReason::TransportError;
    let report = session.finish(end.reason, end.error);
    say::out(&report.one_line());
    Ok(match exit_code_of(&report.output_errors) {
        Some(code) => ExitCode::from(code),
        None if transport_failed => ExitCode::from(1),
        None => ExitCode::SUCCESS,
    })
}
