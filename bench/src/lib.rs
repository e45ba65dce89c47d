//! `hil-bench`: what the live stack costs, in benchmarks anyone can rerun; the `hil bench`
//! verb of the `hil` command dispatches to [`main`].
//!
//! - `hil bench loop` (`round_trip.rs`): the plant → controller → plant round trip between
//!   two processes over the stack's iceoryx2 transport, bare iceoryx2, the semaphore event
//!   variant, a futex floor, UDP and a Unix datagram socket;
//! - `hil bench scale` (`scale.rs`): how many stacks one host carries before the first
//!   deadline miss, with CPU, resident memory and shared memory per stack;
//! - `hil bench jitter` (`jitter_cmd.rs`): the host's own timer floor, the wake-up lateness
//!   of absolute periodic sleeps (like cyclictest), measured by [`jitter::measure`].
//!
//! The bench re-executes itself for the other side of a round trip (`hil bench pong`,
//! hidden), so it needs no other binary; `scale` runs `hil run` (itself) N times. Both
//! assume that [`main`] runs inside the `hil` executable.
//!
//! [`transport_variant`] holds the bench's own iceoryx2 code (the semaphore event variant
//! and the bare ping-pong port), so that the stack's processes do not link it.

mod futex;
mod iox;
pub mod jitter;
mod jitter_cmd;
mod link;
mod machine;
mod mode;
mod ping;
mod pong;
mod report;
mod round_trip;
mod scale;
mod sockets;
mod syscalls;
pub mod transport_variant;
mod wire;

use std::process::ExitCode;

pub use machine::{Machine, loadavg};

use clap::Subcommand;

/// The subcommands of `hil bench` this crate implements (`hil bench watch` lives with the
/// watchers, in `hil-launch`, and is added there).
#[derive(Debug, Subcommand)]
pub enum BenchCmd {
    /// Round trip plant → controller → plant between two processes, per transport.
    Loop(round_trip::LoopArgs),
    /// How many stacks one host carries; CPU, resident and shared memory per stack.
    Scale(scale::ScaleArgs),
    /// The host's timer floor: wake-up lateness of absolute periodic sleeps (µs).
    Jitter(jitter_cmd::JitterArgs),
    /// System calls per tick of each process of one stack (strace -c).
    Syscalls(syscalls::SyscallsArgs),
    /// The controller side of `bench loop` (started by it).
    #[command(hide = true)]
    Pong(pong::PongArgs),
}

/// The running `hil` executable. If it was rebuilt while the bench runs, the kernel reports
/// the old file as `<path> (deleted)`; the new binary at `<path>` is used then.
pub fn self_exe() -> anyhow::Result<std::path::PathBuf> {
    let exe = std::env::current_exe()
        .map_err(|e| anyhow::anyhow!("cannot locate the running hil executable: {e}"))?;
    let s = exe.to_string_lossy();
    Ok(match s.strip_suffix(" (deleted)") {
        Some(p) => std::path::PathBuf::from(p),
        None => exe,
    })
}

/// Entry point of `hil bench`.
pub fn main(cmd: BenchCmd) -> anyhow::Result<ExitCode> {
    match cmd {
        BenchCmd::Loop(a) => round_trip::main(a),
        BenchCmd::Scale(a) => scale::main(a),
        BenchCmd::Jitter(a) => jitter_cmd::main(a),
        BenchCmd::Syscalls(a) => syscalls::main(a),
        BenchCmd::Pong(a) => pong::main(a),
    }
}
