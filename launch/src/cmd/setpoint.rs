//! `hil setpoint`: change the reference of a running stack.
//!
//! ```text
//! hil setpoint VALUE [--stack NAME] [--hold] [--timeout-s S] [--wait-s S]
//! ```
//!
//! The new reference holds from the controller's next iteration until the scenario's next
//! reference step, which then applies as scheduled; with `--hold` it holds for the rest of
//! the run (the later steps are overridden).
//!
//! Waits up to `--wait-s` for the stack's controller to be running (so that `hil run … &`
//! followed at once by `hil setpoint` works), checks VALUE against the plant's setpoint
//! range of the scenario the controller runs (refused at once, exit 2, with the range;
//! a warning near its edges), publishes one Setpoint sample on the stack, then waits until
//! the controller's commands track it (their `y_r` equals VALUE) and prints the tick from
//! which it applies. A controller that refuses it says so on its next command
//! (`command_flags::SETPOINT_REFUSED`), which ends the wait at once (exit 2). The process
//! stays alive until then on purpose: a subscriber attaches to a new publisher lazily, and
//! a sample whose publisher is gone before the attach is lost.

use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use hil_common::Scenario;
use hil_common::clock::{NS_PER_S, now_ns};
use hil_common::samples::{Setpoint, command_flags, setpoint_hold};
use hil_common::scenario::near_edge;
use hil_common::services::{ServiceId, StackNames};
use hil_common::transport::{Transport, alive_nodes, missing_services};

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
    /// How long to wait for the stack's controller to be running first, seconds (0: not at
    /// all).
    #[arg(long, default_value_t = 30.0)]
    pub wait_s: f64,
}

/// The scenario the stack's controller runs, read from its command line (`--scenario
/// FILE`, as `hil run` starts every controller, the Rust one or a `command`): `None` when
/// it cannot be read (another host's controller, a file gone).
fn controller_scenario(names: &StackNames) -> Option<(std::path::PathBuf, Scenario)> {
    let node = alive_nodes(names)
        .ok()?
        .into_iter()
        .find(|n| n.name == "controller")?;
    let cmd = std::fs::read(format!("/proc/{}/cmdline", node.pid)).ok()?;
    let args: Vec<String> = cmd
        .split(|&b| b == 0)
        .map(|a| String::from_utf8_lossy(a).into_owned())
        .collect();
    let file = args
        .windows(2)
        .find(|w| w[0] == "--scenario")
        .map(|w| w[1].clone())?;
    let cwd = std::fs::read_link(format!("/proc/{}/cwd", node.pid)).ok()?;
    let path = cwd.join(file);
    let sc = Scenario::from_file(&path).ok()?;
    Some((path, sc))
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
    if !(args.wait_s.is_finite() && (0.0..=MAX_TIMEOUT_S).contains(&args.wait_s)) {
        bail!(
            "--wait-s {}: must be a number of seconds in [0, {MAX_TIMEOUT_S}]",
            args.wait_s
        );
    }
    let names = StackNames::new(&args.stack).context("--stack")?;
    let ready = [ServiceId::Ready("controller".into())];
    let wait_until = now_ns() + (args.wait_s * NS_PER_S as f64) as u64;
    let mut said = false;
    while !missing_services(&names, &ready)?.is_empty() {
        if now_ns() >= wait_until {
            bail!(
                "stack `{}` has no running controller (service {} does not exist{})",
                names.stack(),
                names.service(&ready[0]),
                if args.wait_s > 0.0 {
                    format!(
                        " after waiting {} s: is the stack's name right? `hil ls` lists the running stacks",
                        args.wait_s
                    )
                } else {
                    String::new()
                }
            );
        }
        if !said {
            eprintln!(
                "hil setpoint: waiting up to {} s for stack `{}`'s controller",
                args.wait_s,
                names.stack()
            );
            said = true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    let range = controller_scenario(&names).map(|(path, sc)| (path, sc.plant.setpoint_range()));
    if let Some((path, [lo, hi])) = &range {
        if !(args.value >= *lo && args.value <= *hi) {
            bail!(
                "setpoint {}: outside the plant's setpoint range [{lo}, {hi}] (plant.setpoint_range of {}); the controller would refuse it",
                args.value,
                path.display()
            );
        }
        if let Some(edge) = near_edge(args.value, [*lo, *hi]) {
            eprintln!(
                "hil setpoint: warning: {} is near the {edge} edge of the setpoint range [{lo}, {hi}]: a load step or an overshoot may leave the region the plant can hold",
                args.value
            );
        }
    }
    let transport = Transport::open(&names, &format!("setpoint-{}", std::process::id()))?;
    let commands = transport.command_receiver()?;
    let mut sender = transport.setpoint_sender()?;
    let waiter = transport.waiter()?;
    let armed = waiter.arm(&[commands.listener().expect("commands have a listener")])?;
    let sent_ns = now_ns();
    sender.send(Setpoint {
        t_ns: sent_ns,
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
        if let Some(c) = inbox
            .iter()
            .find(|c| c.flags & command_flags::SETPOINT_REFUSED != 0 && c.t_recv_ns >= sent_ns)
        {
            bail!(
                "stack `{}`: the controller refused y_r = {} at tick {} (not finite, or outside the setpoint range it accepts{}); it still tracks y_r = {}",
                names.stack(),
                args.value,
                c.k,
                range
                    .as_ref()
                    .map(|(_, [lo, hi])| format!(": [{lo}, {hi}]"))
                    .unwrap_or_default(),
                c.y_r
            );
        }
        // Only a command for a sample the controller took after the send: older ones (the
        // command service's history, which the monitor sizes for its restart) may carry the
        // same y_r from before.
        if let Some(c) = inbox
            .iter()
            .find(|c| c.y_r == args.value && c.t_recv_ns >= sent_ns)
        {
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
