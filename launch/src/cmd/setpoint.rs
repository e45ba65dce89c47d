//! `hil setpoint`: change the reference of a running stack.
//!
//! ```text
//! hil setpoint VALUE [--stack NAME] [--hold] [--timeout-s S]
//! ```
//!
//! The new reference holds from the controller's next iteration until the scenario's next
//! reference step, which then applies as scheduled; with `--hold` it holds for the rest of
//! the run (the later steps are overridden).
//!
//! Publishes one Setpoint sample on the stack, then waits until the controller's commands
//! track it (their `y_r` equals VALUE) and prints the tick from which it applies. The
//! process stays alive until then on purpose: a subscriber attaches to a new publisher
//! lazily, and a sample whose publisher is gone before the attach is lost.

use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use hil_common::clock::{NS_PER_S, now_ns};
use hil_common::samples::{Setpoint, setpoint_hold};
use hil_common::services::{ServiceId, StackNames};
use hil_common::transport::{Transport, missing_services};

/// Longest `--timeout-s`, seconds (an hour; it becomes a deadline in ns).
pub const MAX_TIMEOUT_S: f64 = 3600.0;

/// Arguments of `hil setpoint`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// New reference y_r, units of y.
    #[arg(allow_negative_numbers = true)]
    pub value: f64,
    /// Stack name (`hil run` of a bare scenario runs as `hil`; a launch file names its own).
    #[arg(long, default_value = super::run::DEFAULT_STACK)]
    pub stack: String,
    /// Hold the value for the rest of the run, over the scenario's later reference steps
    /// (default: until the next scheduled step).
    #[arg(long)]
    pub hold: bool,
    /// How long to wait for the controller to apply it, seconds.
    #[arg(long, default_value_t = 10.0)]
    pub timeout_s: f64,
}

/// How long the setpoint's publisher stays after the controller applied it.
pub const LINGER: Duration = Duration::from_secs(1);

/// Entry point of `hil setpoint`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    if !args.value.is_finite() {
        bail!("setpoint {}: must be a finite number", args.value);
    }
    if !(args.timeout_s.is_finite() && args.timeout_s > 0.0 && args.timeout_s <= MAX_TIMEOUT_S) {
        bail!(
            "--timeout-s {}: must be a number of seconds in (0, {MAX_TIMEOUT_S}]",
            args.timeout_s
        );
    }
    let names = StackNames::new(&args.stack).context("--stack")?;
    let ready = [ServiceId::Ready("controller".into())];
    if !missing_services(&names, &ready)?.is_empty() {
        bail!(
            "stack `{}` has no running controller (service {} does not exist)",
            names.stack(),
            names.service(&ready[0])
        );
    }
    let transport = Transport::open(&names, &format!("setpoint-{}", std::process::id()))?;
    let commands = transport.command_receiver()?;
    let mut sender = transport.setpoint_sender()?;
    let waiter = transport.waiter()?;
    let armed = waiter.arm(&[commands.listener().expect("commands have a listener")])?;
    sender.send(Setpoint {
        t_ns: now_ns(),
        value: args.value,
        hold: if args.hold {
            setpoint_hold::FOR_GOOD
        } else {
            setpoint_hold::UNTIL_NEXT_STEP
        },
        ..Default::default()
    })?;
    let deadline = now_ns() + (args.timeout_s * NS_PER_S as f64) as u64;
    let mut inbox = Vec::new();
    while now_ns() < deadline {
        armed.wait(Duration::from_millis(100))?;
        inbox.clear();
        commands.drain_into(&mut inbox)?;
        if let Some(c) = inbox.iter().find(|c| c.y_r == args.value) {
            println!(
                "hil setpoint: stack `{}` tracks y_r = {} from tick {} on, {}",
                names.stack(),
                args.value,
                c.k,
                if args.hold {
                    "for the rest of the run"
                } else {
                    "until the scenario's next reference step"
                }
            );
            // The monitor takes a new publisher's samples at its next receive, which maps
            // the publisher's segment: keep it until a monitor slowed by a busy host has
            // recorded the change too.
            std::thread::sleep(LINGER);
            return Ok(ExitCode::SUCCESS);
        }
    }
    bail!(
        "stack `{}`: the controller did not apply y_r = {} within {} s",
        names.stack(),
        args.value,
        args.timeout_s
    )
}
