//! The ping side of `hil bench loop`: start the pong process for one transport, drive the
//! plant → controller → plant round trip over it, stop it and clean up.
//!
//! Each round trip: the plant emulator of the scenario computes y(k) from the last command
//! (outside the timed region), then `t0 = now_ns()`, send the sensor sample, wait for the
//! command answering tick k, `t1 = now_ns()`; `t1 − t0` (ns, CLOCK_MONOTONIC) goes into
//! the phase's histogram. Phases: warm-up (not recorded), back-to-back (the next round trip
//! starts at once), periodic (round trip k starts at t_0 + k·T, `clock_nanosleep`
//! TIMER_ABSTIME, as the plant ticks).

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use anyhow::{Context, bail};
use hil_common::Scenario;
use hil_common::clock::{NS_PER_S, Ticker, now_ns, thread_cpu_ns};
use hil_common::histogram::LatencyHistogram;
use hil_common::samples::{SensorSample, sensor_flags};
use hil_common::services::StackNames;
use hil_common::transport::Transport;
// Re-exported for `scale`, which takes it from here.
pub use hil_common::transport::remove_domain;
use hil_plant::backend::PlantBackend;
use hil_plant::emulator::Emulator;

use crate::futex::{End, FutexSide};
use crate::iox::{BareSide, StackSide};
use crate::link::PingLink;
use crate::mode::Mode;
use crate::pong::{futex_path, uds_path};
use crate::sockets::{Datagram, SocketSide, udp_connect, uds_connect};
use crate::transport_variant::{BareWaitSet, DefaultPort, SemaphorePort, Side};

/// How many round trips of each phase, and the period of the periodic one.
#[derive(Debug, Clone, Copy)]
pub struct Plan {
    /// Round trips before measuring (not recorded).
    pub warmup: u64,
    /// Measured round trips started back to back.
    pub back_to_back: u64,
    /// Measured round trips started on absolute ticks.
    pub periodic: u64,
    /// Period of the periodic phase, ns.
    pub period_ns: u64,
    /// Longest wait for one reply, ns (then the run fails).
    pub timeout_ns: u64,
}

/// One measured phase.
#[derive(Debug, Clone)]
pub struct Phase {
    /// Round trip times, ns.
    pub rtt: LatencyHistogram,
    /// CPU time of the ping thread over the phase, ns.
    pub ping_cpu_ns: u64,
    /// Wall time of the phase, ns.
    pub wall_ns: u64,
}

impl Phase {
    fn new() -> Self {
        Self {
            rtt: LatencyHistogram::new(10 * NS_PER_S),
            ping_cpu_ns: 0,
            wall_ns: 0,
        }
    }
}

impl Phase {
    /// Add another run of the same phase (histograms merged, times summed).
    pub fn merge(&mut self, other: &Phase) {
        self.rtt.merge(&other.rtt);
        self.ping_cpu_ns += other.ping_cpu_ns;
        self.wall_ns += other.wall_ns;
    }
}

/// What one transport measured.
#[derive(Debug, Clone)]
pub struct Measured {
    /// The back-to-back phase.
    pub back_to_back: Phase,
    /// The periodic phase.
    pub periodic: Phase,
    /// CPU time of the whole pong process (user + system), ns.
    pub pong_cpu_ns: u64,
    /// Round trips the pong answered (warm-up included).
    pub round_trips: u64,
}

impl Measured {
    /// Add another round of the same transport.
    pub fn merge(&mut self, other: &Measured) {
        self.back_to_back.merge(&other.back_to_back);
        self.periodic.merge(&other.periodic);
        self.pong_cpu_ns += other.pong_cpu_ns;
        self.round_trips += other.round_trips;
    }
}

/// Last time (CLOCK_MONOTONIC, ns) a round trip completed; read by the watchdog.
pub static PROGRESS_NS: AtomicU64 = AtomicU64::new(0);

/// Round trips completed so far (warm-up included); read by the progress line.
pub static ROUND_TRIPS: AtomicU64 = AtomicU64::new(0);

/// Kill the whole bench if no round trip completes for `limit_ns` (a transport that can
/// only block without a timeout, such as the semaphore variant, cannot bound itself).
pub fn start_watchdog(limit_ns: u64) {
    PROGRESS_NS.store(now_ns(), Ordering::Relaxed);
    std::thread::spawn(move || {
        loop {
            std::thread::sleep(Duration::from_millis(500));
            let last = PROGRESS_NS.load(Ordering::Relaxed);
            if now_ns().saturating_sub(last) > limit_ns {
                eprintln!(
                    "hil bench: no round trip for {} s, giving up (the pong dies with us)",
                    limit_ns / NS_PER_S
                );
                std::process::exit(3);
            }
        }
    });
}

/// Run the three phases over `link`, then send END_OF_RUN.
fn drive(link: &mut dyn PingLink, plan: &Plan, sc: &Scenario) -> anyhow::Result<[Phase; 2]> {
    let mut plant = Emulator::from_scenario(sc);
    let mut u_prev = sc.plant.u0;
    let mut k = 0u64;
    let mut phases = [Phase::new(), Phase::new()];
    for (i, n) in [plan.warmup, plan.back_to_back, plan.periodic]
        .into_iter()
        .enumerate()
    {
        let ticker = (i == 2).then(|| Ticker::starting_in(plan.period_ns, plan.period_ns));
        let (cpu0, wall0) = (thread_cpu_ns(), now_ns());
        let mut rtt = LatencyHistogram::new(10 * NS_PER_S);
        for j in 0..n {
            let t_sched_ns = match &ticker {
                Some(t) => {
                    t.wait_for(j);
                    t.deadline_ns(j)
                }
                None => 0,
            };
            let m = plant
                .tick(k, u_prev)
                .with_context(|| format!("plant at k = {k}"))?;
            let t0 = now_ns();
            link.send(&SensorSample {
                k,
                t_sched_ns,
                t_pub_ns: t0,
                y: m.y,
                u_applied: m.u_applied,
                quality: m.quality,
                ..Default::default()
            })?;
            let deadline = t0 + plan.timeout_ns;
            let c = loop {
                match link.recv(deadline)? {
                    Some(c) if c.k == k => break c,
                    Some(_) => continue, // an older answer (cannot happen one at a time)
                    None => bail!(
                        "no answer to tick {k} within {} ms",
                        plan.timeout_ns / 1_000_000
                    ),
                }
            };
            let t1 = now_ns();
            rtt.record_between(t0, t1);
            PROGRESS_NS.store(t1, Ordering::Relaxed);
            ROUND_TRIPS.fetch_add(1, Ordering::Relaxed);
            u_prev = c.u;
            k += 1;
        }
        if i > 0 {
            let p = &mut phases[i - 1];
            p.rtt = rtt;
            p.ping_cpu_ns = thread_cpu_ns() - cpu0;
            p.wall_ns = now_ns() - wall0;
        }
    }
    link.send(&SensorSample {
        k,
        flags: sensor_flags::END_OF_RUN,
        ..Default::default()
    })?;
    Ok(phases)
}

/// Files and names of one transport's run, removed on drop.
struct Scratch {
    names: StackNames,
    dir: PathBuf,
}

impl Drop for Scratch {
    fn drop(&mut self) {
        remove_domain(&self.names);
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// The pong child: its pid and the address it announced.
struct Pong {
    pid: libc::pid_t,
    address: String,
    reaped: Option<libc::rusage>,
}

impl Pong {
    fn spawn(
        mode: Mode,
        names: &StackNames,
        dir: &Path,
        scenario: &Path,
        cpu: Option<usize>,
    ) -> anyhow::Result<Self> {
        let exe = crate::self_exe()?;
        let mut cmd = Command::new(exe);
        if let Some(cpu) = cpu {
            cmd.args(["bench", "pong", "--cpu", &cpu.to_string()]);
        } else {
            cmd.args(["bench", "pong"]);
        }
        let mut child = cmd
            .args(["--mode", &mode.name(), "--stack"])
            .arg(names.stack())
            .arg("--dir")
            .arg(dir)
            .arg("--scenario")
            .arg(scenario)
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .context("cannot start the pong process")?;
        let pid = child.id() as libc::pid_t;
        let mut line = String::new();
        let stdout = child.stdout.take().context("pong stdout")?;
        BufReader::new(stdout).read_line(&mut line)?;
        let Some(address) = line.trim().strip_prefix("ready ") else {
            let _ = child.kill();
            let _ = child.wait();
            bail!("the pong process of {} did not get ready", mode.name());
        };
        Ok(Self {
            pid,
            address: address.to_string(),
            reaped: None,
        })
    }

    /// Wait up to `timeout` for the exit (SIGKILL after it); the child's rusage.
    fn finish(&mut self, timeout: Duration) -> anyhow::Result<libc::rusage> {
        let until = now_ns() + timeout.as_nanos() as u64;
        loop {
            let mut status = 0;
            // SAFETY: an all-zero rusage is a valid value to be overwritten.
            let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
            // SAFETY: wait4 on our own child with valid out-pointers.
            let r = unsafe { libc::wait4(self.pid, &mut status, libc::WNOHANG, &mut ru) };
            if r == self.pid {
                self.reaped = Some(ru);
                if !(libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0) {
                    bail!("the pong process failed (status {status:#x})");
                }
                return Ok(ru);
            }
            anyhow::ensure!(r == 0, "wait4: {}", std::io::Error::last_os_error());
            if now_ns() > until {
                // SAFETY: kill(2) on our own unreaped child.
                unsafe { libc::kill(self.pid, libc::SIGKILL) };
            }
            std::thread::sleep(Duration::from_millis(2));
        }
    }
}

impl Drop for Pong {
    fn drop(&mut self) {
        if self.reaped.is_none() {
            // SAFETY: kill(2) and a blocking wait on our own unreaped child.
            unsafe {
                libc::kill(self.pid, libc::SIGKILL);
                libc::waitpid(self.pid, std::ptr::null_mut(), 0);
            }
        }
    }
}

fn cpu_ns(ru: &libc::rusage) -> u64 {
    let tv = |t: libc::timeval| t.tv_sec as u64 * NS_PER_S + t.tv_usec as u64 * 1_000;
    tv(ru.ru_utime) + tv(ru.ru_stime)
}

/// Where ping and pong run on the CPUs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Placement {
    /// Wherever the scheduler puts them (what a user gets; varies from run to run).
    Free,
    /// Both on CPU 0: every wake-up is a context switch on one core.
    Same,
    /// Ping on CPU 0, pong on CPU 1: every wake-up crosses cores (an IPI to the other vCPU).
    Split,
}

impl Placement {
    /// (ping CPU, pong CPU).
    pub fn cpus(self) -> (Option<usize>, Option<usize>) {
        match self {
            Placement::Free => (None, None),
            Placement::Same => (Some(0), Some(0)),
            Placement::Split => (Some(0), Some(1)),
        }
    }
}

/// Pin the calling process (all its future threads) to `cpu`.
pub fn pin_to(cpu: usize) -> anyhow::Result<()> {
    // SAFETY: an all-zero cpu_set_t is the empty set; CPU_SET and sched_setaffinity get
    // valid pointers and the set's size.
    unsafe {
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu, &mut set);
        if libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) != 0 {
            bail!(
                "cannot pin to CPU {cpu}: {}",
                std::io::Error::last_os_error()
            );
        }
    }
    Ok(())
}

/// Measure one transport: start its pong, drive the phases, stop the pong, clean up.
/// `run_id` makes the stack name and directory unique; `pong_cpu` pins the pong.
pub fn measure(
    mode: Mode,
    plan: &Plan,
    scenario: &Path,
    run_id: &str,
    pong_cpu: Option<usize>,
) -> anyhow::Result<Measured> {
    let sc = Scenario::from_file(scenario)?;
    let names = StackNames::new(&format!("{run_id}_{}", mode.name()))?;
    let dir = std::env::temp_dir().join(format!("hil-bench-{}", names.stack()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).with_context(|| format!("create {}", dir.display()))?;
    let scratch = Scratch { names, dir };
    let names = &scratch.names;
    let dir = scratch.dir.as_path();
    let mut pong = Pong::spawn(mode, names, dir, scenario, pong_cpu)?;
    PROGRESS_NS.store(now_ns(), Ordering::Relaxed);
    let [back_to_back, periodic] = match mode {
        Mode::IoxStack | Mode::IoxStackBusy => {
            let t = Transport::open(names, "plant")?;
            let tx = t.sensor_sender()?;
            let rx = t.command_receiver()?;
            let waiter = t.waiter()?;
            let listener = rx
                .listener()
                .context("the command receiver has a listener")?;
            let armed = match mode {
                Mode::IoxStack => Some(waiter.arm(&[listener])?),
                _ => None,
            };
            let mut side = StackSide::new(tx, &rx, armed);
            drive(&mut side, plan, &sc)?
        }
        Mode::IoxBare => {
            let port = DefaultPort::open(names, Side::Ping)?;
            let ws = BareWaitSet::new()?;
            let mut side = BareSide::WaitSet {
                port: &port,
                armed: ws.arm(&port)?,
            };
            drive(&mut side, plan, &sc)?
        }
        Mode::IoxBareListener => {
            let port = DefaultPort::open(names, Side::Ping)?;
            drive(&mut BareSide::Listener(&port), plan, &sc)?
        }
        Mode::IoxSemaphore => {
            let port = SemaphorePort::open(names, Side::Ping)?;
            drive(&mut BareSide::Semaphore(&port), plan, &sc)?
        }
        Mode::Futex => drive(
            &mut FutexSide::open(&futex_path(dir), End::Ping)?,
            plan,
            &sc,
        )?,
        Mode::UdpBlocking | Mode::UdpSpin => {
            let sock = Datagram::Udp(udp_connect(&pong.address)?);
            drive(&mut SocketSide::new(sock, mode.spins())?, plan, &sc)?
        }
        Mode::UdsBlocking | Mode::UdsSpin => {
            let sock = Datagram::Unix(uds_connect(&dir.join("ping.sock"), &uds_path(dir))?);
            drive(&mut SocketSide::new(sock, mode.spins())?, plan, &sc)?
        }
    };
    let ru = pong.finish(Duration::from_secs(10))?;
    drop(scratch);
    Ok(Measured {
        back_to_back,
        periodic,
        pong_cpu_ns: cpu_ns(&ru),
        round_trips: plan.warmup + plan.back_to_back + plan.periodic,
    })
}
