//! The pong process of `hil bench loop` (hidden subcommand `hil bench pong`): the controller
//! side of one transport. It answers every sensor sample with the command of
//! `Controller::step` (timed like `hil-controller` does), or for the bare iceoryx2 floors
//! with an echo of `u_applied`, until the `END_OF_RUN` sample.
//!
//! Protocol with the ping (`ping.rs`): the pong sets its transport up, prints one line
//! `ready <address>` on stdout (the UDP port; other transports use fixed names in `--dir`
//! or the stack's iceoryx2 domain) and serves. Bounded: it dies with its parent
//! (PR_SET_PDEATHSIG) and gives up after [`IDLE_LIMIT_NS`] without a sample.

use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use anyhow::{Context, bail};
use hil_common::Scenario;
use hil_common::clock::MonotonicClock;
use hil_common::clock::{NS_PER_S, now_ns};
use hil_common::samples::{ActuatorCommand, SensorSample, sensor_flags};
use hil_common::services::StackNames;
use hil_common::transport::Transport;
use hil_controller::Controller;
use hil_controller::process::stack::{StackInputs, StackOutputs};
use hil_controller::process::{ControlLoop, Wake};

use crate::futex::{End, FutexSide};
use crate::iox::BareSide;
use crate::link::PongLink;
use crate::mode::Mode;
use crate::sockets::{Datagram, SocketSide, udp_accept, udp_bind, uds_accept, uds_bind};
use crate::transport_variant::{BareWaitSet, DefaultPort, SemaphorePort, Side};

/// Longest single wait of the pong, ns (then it checks the idle limit).
const SLICE_NS: u64 = 100_000_000;
/// The pong exits with an error after this long without a sample, ns.
pub const IDLE_LIMIT_NS: u64 = 30 * NS_PER_S;

/// Arguments of `hil bench pong` (started by `hil bench loop`, not by hand).
#[derive(Debug, clap::Args)]
pub struct PongArgs {
    /// Transport.
    #[arg(long, value_enum)]
    pub mode: Mode,
    /// Stack name of the iceoryx2 modes (their own domain).
    #[arg(long)]
    pub stack: String,
    /// Directory for sockets and the futex mapping.
    #[arg(long)]
    pub dir: PathBuf,
    /// Scenario whose controller answers.
    #[arg(long)]
    pub scenario: PathBuf,
    /// Pin this process to one CPU.
    #[arg(long)]
    pub cpu: Option<usize>,
}

/// The `pong.sock` path in `dir`.
pub fn uds_path(dir: &std::path::Path) -> PathBuf {
    dir.join("pong.sock")
}

/// The futex mapping in `dir`.
pub fn futex_path(dir: &std::path::Path) -> PathBuf {
    dir.join("futex")
}

fn announce(address: &str) -> anyhow::Result<()> {
    let mut out = std::io::stdout().lock();
    writeln!(out, "ready {address}")?;
    out.flush()?;
    Ok(())
}

/// The answer to `s`: the controller's command, bookkept as `hil-controller` does
/// (t_recv, the step timed with `now_ns`, t_send), or the bare echo.
fn answer(s: &SensorSample, controller: &mut Option<Controller>) -> ActuatorCommand {
    let t_recv_ns = now_ns();
    match controller {
        Some(c) => {
            let t0 = now_ns();
            let out = c.step(s.k, s.y);
            let compute_ns = now_ns() - t0;
            ActuatorCommand {
                k: s.k,
                t_recv_ns,
                compute_ns,
                t_send_ns: now_ns(),
                u: out.u,
                du: out.du,
                y_r: out.y_r,
                ..Default::default()
            }
        }
        None => ActuatorCommand {
            k: s.k,
            t_recv_ns,
            t_send_ns: t_recv_ns,
            u: s.u_applied,
            ..Default::default()
        },
    }
}

/// Answer samples until END_OF_RUN; returns how many were answered.
fn serve(
    link: &mut dyn PongLink,
    controller: &mut Option<Controller>,
    first: Option<SensorSample>,
) -> anyhow::Result<u64> {
    let mut pending = first;
    let mut last_ns = now_ns();
    let mut answered = 0;
    loop {
        let s = match pending.take() {
            Some(s) => s,
            None => match link.recv(SLICE_NS)? {
                Some(s) => s,
                None => {
                    if now_ns() - last_ns > IDLE_LIMIT_NS {
                        bail!("no sample for {} s", IDLE_LIMIT_NS / NS_PER_S);
                    }
                    continue;
                }
            },
        };
        if s.flags & sensor_flags::END_OF_RUN != 0 {
            return Ok(answered);
        }
        let c = answer(&s, controller);
        link.send(&c)?;
        answered += 1;
        last_ns = c.t_send_ns;
    }
}

/// Entry point of `hil bench pong`.
pub fn main(args: PongArgs) -> anyhow::Result<ExitCode> {
    // SAFETY: prctl(PR_SET_PDEATHSIG) only sets a flag of this process.
    unsafe { libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL) };
    if let Some(cpu) = args.cpu {
        crate::ping::pin_to(cpu)?;
    }
    let sc = Scenario::from_file(&args.scenario)?;
    let mut controller = if args.mode.runs_controller() {
        Some(Controller::from_scenario(&sc).context("design")?)
    } else {
        None
    };
    let names = StackNames::new(&args.stack)?;
    let accept_timeout = Duration::from_nanos(IDLE_LIMIT_NS);
    let answered = match args.mode {
        Mode::IoxStack | Mode::IoxStackBusy => {
            // The controller process's own loop and edges, as `hil-controller` wires them:
            // what this mode measures is the stack's real wake-up path.
            let t = Transport::open(&names, "controller")?;
            let inputs = StackInputs::new(t.sensor_receiver()?, t.setpoint_receiver()?);
            let outputs = StackOutputs::new(t.command_sender()?, t.stats_sender()?);
            let wake = match args.mode {
                Mode::IoxStack => Wake::Event,
                _ => Wake::Busy,
            };
            let controller = controller
                .take()
                .context("the stack modes run the controller")?;
            let mut lp = ControlLoop::new(
                controller,
                wake,
                0,
                inputs,
                outputs,
                MonotonicClock,
                Box::new(|| false),
            );
            announce("iceoryx2")?;
            lp.run()?;
            let answered = lp.counters().iterations;
            drop(lp.into_parts());
            answered
        }
        Mode::IoxBare => {
            let port = DefaultPort::<ActuatorCommand, SensorSample>::open(&names, Side::Pong)?;
            let ws = BareWaitSet::new()?;
            let mut side = BareSide::WaitSet {
                port: &port,
                armed: ws.arm(&port)?,
            };
            announce("iceoryx2")?;
            serve(&mut side, &mut controller, None)?
        }
        Mode::IoxBareListener => {
            let port = DefaultPort::<ActuatorCommand, SensorSample>::open(&names, Side::Pong)?;
            let mut side = BareSide::Listener(&port);
            announce("iceoryx2")?;
            serve(&mut side, &mut controller, None)?
        }
        Mode::IoxSemaphore => {
            let port = SemaphorePort::<ActuatorCommand, SensorSample>::open(&names, Side::Pong)?;
            let mut side = BareSide::Semaphore(&port);
            announce("iceoryx2")?;
            serve(&mut side, &mut controller, None)?
        }
        Mode::Futex => {
            let mut side = FutexSide::open(&futex_path(&args.dir), End::Pong)?;
            announce("futex")?;
            serve(&mut side, &mut controller, None)?
        }
        Mode::UdpBlocking | Mode::UdpSpin => {
            let sock = udp_bind()?;
            announce(&sock.local_addr()?.to_string())?;
            let first = udp_accept(&sock, accept_timeout)?;
            let mut side = SocketSide::new(Datagram::Udp(sock), args.mode.spins())?;
            serve(&mut side, &mut controller, Some(first))?
        }
        Mode::UdsBlocking | Mode::UdsSpin => {
            let path = uds_path(&args.dir);
            let sock = uds_bind(&path)?;
            announce(&path.display().to_string())?;
            let first = uds_accept(&sock, accept_timeout)?;
            let mut side = SocketSide::new(Datagram::Unix(sock), args.mode.spins())?;
            serve(&mut side, &mut controller, Some(first))?
        }
    };
    eprintln!("hil bench pong: {} answered {answered}", args.mode.name());
    Ok(ExitCode::SUCCESS)
}
