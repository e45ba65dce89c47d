//! `hil-controller`: the controller process. Answers every sensor sample k of its stack with
//! the actuator command u(k) of the scenario's law.
//!
//! ```text
//! hil-controller --scenario FILE --stack NAME [--wake event|busy|predictive] [--margin-us M]
//! ```
//!
//! `--wake predictive` sleeps until M µs before the next sample is due (the plant's period and
//! phase come from the samples' scheduled times) and then polls, falling back to the event
//! when a sample is late or in lockstep.
//! `--wake event` (default) sleeps in a WaitSet on the sensor event; `--wake busy` polls the
//! sensor service (lowest latency, takes one core). On each sample: t_recv = now,
//! `controller.step(k, y)` timed with `now_ns()` around it, publish the command, notify.
//! A sample with a bad quality or a non-finite y is not fed to the law: the last command is
//! held (`Controller::hold`, flag `HELD`) and the input counted as rejected. Setpoints from
//! the setpoint service apply from the next iteration on.
//!
//! A restarted controller receives the sensor service's history (up to 16 samples) first.
//! When the newest is past tick 0 it re-enters bumplessly: `Controller::resume` rebuilds
//! the law's memory from those samples (y and the u the plant really applied), and only the
//! newest sample is answered (the older ticks are past their deadline).
//!
//! Exits 0 after answering the `END_OF_RUN` sample, or on SIGINT/SIGTERM after the sample
//! in hand; publishes stats about once a second and a final one at exit.

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::Context;
use clap::{Parser, ValueEnum};
use hil_common::Scenario;
use hil_common::clock::{NS_PER_S, now_ns, sleep_until_ns};
use hil_common::samples::{
    ActuatorCommand, SensorSample, Setpoint, Stats, command_flags, quality, sensor_flags,
    stats_source,
};
use hil_common::services::StackNames;
use hil_common::transport::{Armed, Receiver, Sender, ShutdownFlag, Transport};
use hil_controller::{ControlOutput, Controller};

/// How the controller waits for sensor samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Wake {
    /// Sleep on the sensor event (no CPU while idle).
    Event,
    /// Poll the sensor service in a loop (one core busy).
    Busy,
    /// Sleep until `--margin-us` before the next sample is due (the plant's clock is known
    /// from the samples' scheduled times), then poll for it; fall back to the event when it
    /// is late, and in lockstep.
    Predictive,
}

/// Command-line arguments.
#[derive(Debug, Parser)]
#[command(
    name = "hil-controller",
    version,
    about = "The controller process of a HIL stack"
)]
struct Args {
    /// Scenario file (TOML).
    #[arg(long)]
    scenario: PathBuf,
    /// Stack name (services hil/NAME/*).
    #[arg(long)]
    stack: String,
    /// How to wait for sensor samples.
    #[arg(long, value_enum, default_value_t = Wake::Event)]
    wake: Wake,
    /// Predictive wake-up: how long before the next sample is due to start polling, µs.
    #[arg(long, default_value_t = 100)]
    margin_us: u64,
    #[command(flatten)]
    rt: hil_common::rt::RtArgs,
}

/// Longest sleep on the sensor event, so that the shutdown flag and setpoints are seen.
const WAIT_SLICE: Duration = Duration::from_millis(100);

#[derive(Debug, Default, Clone, Copy)]
struct Counters {
    k: u64,
    iterations: u64,
    rejected_inputs: u64,
    lost_inputs: u64,
    compute_ns_max: u64,
}

struct ControlLoop {
    controller: Controller,
    wake: Wake,
    shutdown: ShutdownFlag,
    commands: Sender<ActuatorCommand>,
    stats: Sender<Stats>,
    counters: Counters,
    next_seq: Option<u64>,
    last_stats_ns: u64,
    inbox: Vec<SensorSample>,
    setpoint_inbox: Vec<Setpoint>,
    /// Predictive wake-up: polling margin, the plant's period and the next due time, ns.
    margin_ns: u64,
    period_ns: Option<u64>,
    last_sched: Option<(u64, u64)>,
    next_due_ns: Option<u64>,
}

/// The inputs: sensor samples (their listener attached to a WaitSet once) and setpoints.
struct Inputs<'a> {
    sensor: &'a Receiver<SensorSample>,
    setpoints: &'a Receiver<Setpoint>,
    armed: Armed<'a, 'a>,
}

impl ControlLoop {
    /// Until END_OF_RUN or a signal. Returns whether END_OF_RUN was seen.
    fn run(&mut self, io: &Inputs) -> anyhow::Result<bool> {
        loop {
            if self.shutdown.is_raised() {
                return Ok(false);
            }
            match self.wake {
                Wake::Event => {
                    io.armed.wait(WAIT_SLICE)?;
                }
                Wake::Busy => std::hint::spin_loop(),
                Wake::Predictive => self.predictive_wait(io)?,
            }
            self.apply_setpoints(io)?;
            self.inbox.clear();
            if self.wake == Wake::Predictive
                && let Some(l) = io.sensor.listener()
            {
                // Consume the plant's notifications before taking the samples: one that
                // arrives in between stays pending (a spurious wake-up at worst), never lost.
                l.drain()?;
            }
            io.sensor.drain_into(&mut self.inbox)?;
            let mut end = false;
            let first = if self.counters.iterations == 0 {
                self.re_enter()
            } else {
                0
            };
            for i in first..self.inbox.len() {
                let s = self.inbox[i];
                self.answer(&s)?;
                end |= s.flags & sensor_flags::END_OF_RUN != 0;
            }
            if self.wake == Wake::Predictive
                && let Some(s) = self.inbox.last().copied()
            {
                self.learn_schedule(&s);
            }
            self.maybe_publish_stats(false)?;
            if end {
                return Ok(true);
            }
        }
    }

    /// A controller that starts while the plant is already past tick 0 was restarted: rebuild
    /// the law's memory from the sensor history in the inbox (the consecutive tail, ending
    /// with the newest sample) and answer only the newest sample; the older ticks are past
    /// their deadline. Returns the index of the first sample to answer.
    fn re_enter(&mut self) -> usize {
        let Some(newest) = self.inbox.last().copied() else {
            return 0;
        };
        if newest.k == 0 {
            return 0;
        }
        let mut start = self.inbox.len() - 1;
        while start > 0
            && self.inbox[start - 1].k + 1 == self.inbox[start].k
            && self.inbox[start - 1].quality == quality::GOOD
        {
            start -= 1;
        }
        let history: Vec<(f64, f64)> = self.inbox[start..]
            .iter()
            .map(|s| (s.y, s.u_applied))
            .collect();
        self.controller.resume(&history);
        self.next_seq = Some(newest.seq);
        eprintln!(
            "hil-controller: re-entering at tick {} from {} samples of plant history (u(k−1) = {})",
            newest.k,
            history.len(),
            newest.u_applied
        );
        self.inbox.len() - 1
    }

    /// Predictive wake-up: the next sample is due at t_sched(k) + T, T from the last two
    /// samples' scheduled times. Sleep (absolute) until `margin` before it, then return so
    /// that the caller polls; once the sample is more than 2·`margin` late, or without a
    /// schedule (start, lockstep), sleep on the event instead.
    fn predictive_wait(&mut self, io: &Inputs) -> anyhow::Result<()> {
        let now = now_ns();
        match self.next_due_ns {
            Some(due) if now + self.margin_ns < due => {
                let until = (due - self.margin_ns).min(now + WAIT_SLICE.as_nanos() as u64);
                sleep_until_ns(until);
            }
            Some(due) if now <= due + 2 * self.margin_ns => std::hint::spin_loop(),
            _ => {
                io.armed.wait(WAIT_SLICE)?;
            }
        }
        Ok(())
    }

    /// Learn the plant's schedule from an answered sample.
    fn learn_schedule(&mut self, s: &SensorSample) {
        if s.t_sched_ns == 0 {
            self.next_due_ns = None;
            return;
        }
        if let Some((k0, t0)) = self.last_sched
            && s.k > k0
            && s.t_sched_ns > t0
        {
            self.period_ns = Some((s.t_sched_ns - t0) / (s.k - k0));
        }
        self.last_sched = Some((s.k, s.t_sched_ns));
        self.next_due_ns = self.period_ns.map(|p| s.t_sched_ns + p);
    }

    fn apply_setpoints(&mut self, io: &Inputs) -> anyhow::Result<()> {
        self.setpoint_inbox.clear();
        io.setpoints.drain_into(&mut self.setpoint_inbox)?;
        for sp in &self.setpoint_inbox {
            if sp.value.is_finite() {
                self.controller.set_setpoint(sp.value);
            } else {
                self.counters.rejected_inputs += 1;
            }
        }
        Ok(())
    }

    /// One iteration for sensor sample `s`.
    fn answer(&mut self, s: &SensorSample) -> anyhow::Result<()> {
        let t_recv_ns = now_ns();
        match self.next_seq {
            Some(next) if s.seq > next => self.counters.lost_inputs += s.seq - next,
            _ => {}
        }
        self.next_seq = Some(s.seq + 1);
        let usable = s.quality == quality::GOOD && s.y.is_finite();
        let (out, compute_ns, mut flags): (ControlOutput, u64, u32) = if usable {
            let t0 = now_ns();
            let out = self.controller.step(s.k, s.y);
            let compute_ns = now_ns() - t0;
            (out, compute_ns, 0)
        } else {
            self.counters.rejected_inputs += 1;
            (self.controller.hold(s.k), 0, command_flags::HELD)
        };
        if out.saturated {
            flags |= command_flags::SATURATED;
        }
        self.counters.compute_ns_max = self.counters.compute_ns_max.max(compute_ns);
        self.commands.send(ActuatorCommand {
            k: s.k,
            t_recv_ns,
            compute_ns,
            t_send_ns: now_ns(),
            u: out.u,
            du: out.du,
            y_r: out.y_r,
            flags,
            ..Default::default()
        })?;
        self.counters.k = s.k;
        self.counters.iterations += 1;
        Ok(())
    }

    fn maybe_publish_stats(&mut self, final_sample: bool) -> anyhow::Result<()> {
        let now = now_ns();
        if !final_sample && now - self.last_stats_ns < NS_PER_S {
            return Ok(());
        }
        self.last_stats_ns = now;
        let c = self.counters;
        self.stats.send(Stats {
            t_ns: now,
            k: c.k,
            iterations: c.iterations,
            rejected_inputs: c.rejected_inputs,
            lost_inputs: c.lost_inputs,
            compute_ns_max: c.compute_ns_max,
            source: stats_source::CONTROLLER,
            final_sample: u32::from(final_sample),
            ..hil_common::rt::stats_base()
        })?;
        Ok(())
    }
}

fn run(args: Args) -> anyhow::Result<ExitCode> {
    args.rt.apply("hil-controller", true)?;
    let shutdown = ShutdownFlag::install()?;
    let sc = Scenario::from_file(&args.scenario)?;
    let names = StackNames::new(&args.stack)?;
    let controller = Controller::from_scenario(&sc)
        .with_context(|| format!("{}: design", args.scenario.display()))?;
    let transport = Transport::open(&names, "controller")?;
    let sensor = transport.sensor_receiver()?;
    let setpoints = transport.setpoint_receiver()?;
    let commands = transport.command_sender()?;
    let stats = transport.stats_sender()?;
    let waiter = transport.waiter()?;
    let ready = transport.announce_ready()?;
    println!(
        "hil-controller: stack `{}`, law {}, wake {:?}",
        names.stack(),
        sc.controller.law.as_str(),
        args.wake
    );
    let mut lp = ControlLoop {
        controller,
        wake: args.wake,
        shutdown: shutdown.clone(),
        commands,
        stats,
        counters: Counters::default(),
        next_seq: None,
        last_stats_ns: now_ns(),
        inbox: Vec::with_capacity(64),
        setpoint_inbox: Vec::new(),
        margin_ns: args
            .margin_us
            .checked_mul(1_000)
            .context("--margin-us is too large")?,
        period_ns: None,
        last_sched: None,
        next_due_ns: None,
    };
    let listener = sensor
        .listener()
        .expect("the sensor receiver has a listener");
    let io = Inputs {
        sensor: &sensor,
        setpoints: &setpoints,
        armed: waiter.arm(&[listener])?,
    };
    let outcome = lp.run(&io);
    let stats_result = lp.maybe_publish_stats(true);
    let c = lp.counters;
    // Release every port before the node (a clean drop leaves no dead node behind).
    drop(io);
    drop(lp);
    drop((sensor, setpoints, waiter));
    drop(ready);
    drop(transport);
    let end_of_run = outcome?;
    stats_result?;
    println!(
        "hil-controller: {} iterations, {} rejected, {} lost, max law cost {} ns ({})",
        c.iterations,
        c.rejected_inputs,
        c.lost_inputs,
        c.compute_ns_max,
        if end_of_run {
            "end of run".to_string()
        } else {
            format!("stopped by signal {}", shutdown.signal())
        }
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
