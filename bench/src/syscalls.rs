//! `hil bench syscalls`: system calls per tick of each process of one stack, counted by
//! `strace -c` attached to the running processes.
//!
//! ```text
//! hil bench syscalls [--scenario scenarios/fig4.toml] [--time-scale 30] [--window-s 10]
//!                    [--hil PATH] [--out DIR]
//! ```
//!
//! It starts `hil run SCENARIO --time-scale S` on a stack of its own (with `samples` set so
//! that the run outlasts the window), waits 3 s for the loop to settle, attaches
//! `strace -c -f -p PID` to `hil run` and to each of its three processes for `--window-s`
//! seconds, then detaches (SIGINT) and divides each process's counts by the ticks of the
//! window (its length over the period). `strace` slows each call it counts, not the number
//! of calls. `--hil` measures another build (its `hil`, whose sibling binaries `hil run`
//! starts), for a table before and after a change side by side. Figures go to stdout and
//! `DIR/syscalls.json` (default `target/bench/`).

use std::path::PathBuf;
use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use hil_common::services::StackNames;
use hil_common::time_mode::TimeMode;
use serde::Serialize;

use crate::machine::Machine;
use crate::ping::remove_domain;
use crate::scale::{comm_of, family};

/// Arguments of `hil bench syscalls`.
#[derive(Debug, clap::Args)]
pub struct SyscallsArgs {
    /// Scenario the stack runs (its `samples` is overridden).
    #[arg(long, default_value = "scenarios/fig4.toml")]
    pub scenario: PathBuf,
    /// Time scale of the run (30: a 10 ms period).
    #[arg(long, default_value_t = 30.0)]
    pub time_scale: f64,
    /// How long the processes are traced, s.
    #[arg(long, default_value_t = 10.0)]
    pub window_s: f64,
    /// The `hil` of the build to measure (default: this one).
    #[arg(long)]
    pub hil: Option<PathBuf>,
    /// Output directory of syscalls.json.
    #[arg(long, default_value = "target/bench")]
    pub out: PathBuf,
}

/// Longest trace window, s.
pub const MAX_WINDOW_S: f64 = 3_600.0;

/// The counts of one process.
#[derive(Debug, Clone, Serialize)]
pub struct ProcessCalls {
    /// `hil`, `hil-plant`, `hil-controller` or `hil-monitor`.
    pub process: String,
    /// Every call of the window.
    pub calls: u64,
    /// Calls per tick.
    pub per_tick: f64,
    /// Failed calls per tick (strace's errors column).
    pub errors_per_tick: f64,
    /// Per system call: calls per tick, most first.
    pub by_call: Vec<(String, f64)>,
}

/// The whole measurement.
#[derive(Debug, Clone, Serialize)]
pub struct SyscallsReport {
    /// Host.
    pub machine: Machine,
    /// The `hil` measured.
    pub hil: String,
    /// Period, ms.
    pub period_ms: f64,
    /// Ticks in the window.
    pub ticks: f64,
    /// Each process.
    pub processes: Vec<ProcessCalls>,
}

/// `strace -c` output: (calls, errors, per call), from its table.
fn parse_strace(text: &str) -> (u64, u64, Vec<(String, u64)>) {
    let (mut calls, mut errors, mut by) = (0, 0, Vec::new());
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        // `% time  seconds  usecs/call  calls  [errors]  syscall`
        if f.len() < 5 || f[0].parse::<f64>().is_err() {
            continue;
        }
        let name = f[f.len() - 1];
        let n: u64 = f[3].parse().unwrap_or(0);
        let e: u64 = if f.len() == 6 {
            f[4].parse().unwrap_or(0)
        } else {
            0
        };
        if name == "total" {
            continue;
        }
        calls += n;
        errors += e;
        by.push((name.to_string(), n));
    }
    by.sort_by_key(|b| std::cmp::Reverse(b.1));
    (calls, errors, by)
}

/// The children of `root` whose `comm` is one of the loop's processes, by name.
fn loop_children(root: i32) -> Vec<(i32, String)> {
    let mut out: Vec<(i32, String)> = family(root)
        .into_iter()
        .filter(|&p| p != root)
        .map(|p| (p, comm_of(p)))
        .filter(|(_, c)| ["hil-plant", "hil-controller", "hil-monitor"].contains(&c.as_str()))
        .collect();
    out.sort_by(|a, b| a.1.cmp(&b.1));
    out
}

/// Run `hil bench syscalls`.
pub fn main(args: SyscallsArgs) -> anyhow::Result<ExitCode> {
    if !(args.window_s > 0.0 && args.window_s <= MAX_WINDOW_S) {
        bail!(
            "field `--window-s` = {}: must be a number of seconds in (0, {MAX_WINDOW_S}]",
            args.window_s
        );
    }
    if !(args.time_scale.is_finite() && args.time_scale > 0.0) {
        bail!(
            "field `--time-scale` = {}: must be a positive number",
            args.time_scale
        );
    }
    if Command::new("strace").arg("-V").output().is_err() {
        bail!("strace is not installed (apt-get install -y strace)");
    }
    let hil = match &args.hil {
        Some(p) => p.clone(),
        None => crate::self_exe()?,
    };
    let sc = hil_common::Scenario::from_file(&args.scenario)?;
    let period_s = TimeMode::Scaled(args.time_scale)
        .period_s(sc.ts)
        .expect("a scaled mode has a period");
    let samples = ((args.window_s + 8.0) / period_s).ceil() as u64;
    let names = StackNames::new(&format!("sys{}", std::process::id()))?;
    let work = std::env::temp_dir().join(format!("hil-bench-syscalls-{}", std::process::id()));
    std::fs::create_dir_all(&work)?;
    let text = std::fs::read_to_string(&args.scenario)?;
    let mut copy = format!("samples = {samples}\n");
    for line in text
        .lines()
        .filter(|l| !l.trim_start().starts_with("samples"))
    {
        copy.push_str(line);
        copy.push('\n');
    }
    let scenario = work.join("scenario.toml");
    std::fs::write(&scenario, copy)?;
    let mut run = Command::new(&hil)
        .arg("run")
        .arg(&scenario)
        .args(["--time-scale", &args.time_scale.to_string(), "--stack"])
        .arg(names.stack())
        .arg("--out")
        .arg(work.join("run"))
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(std::fs::File::create(work.join("run.stderr"))?)
        .spawn()
        .with_context(|| format!("cannot start {} run", hil.display()))?;
    let root = run.id() as i32;
    let t0 = Instant::now();
    let mut procs = loop_children(root);
    while procs.len() < 3 && t0.elapsed() < Duration::from_secs(30) {
        std::thread::sleep(Duration::from_millis(100));
        procs = loop_children(root);
    }
    if procs.len() < 3 {
        let _ = run.kill();
        let _ = run.wait();
        remove_domain(&names);
        bail!(
            "the stack's processes did not all start within 30 s (see {})",
            work.join("run.stderr").display()
        );
    }
    std::thread::sleep(Duration::from_secs(3));
    procs.insert(0, (root, "hil".into()));
    let mut tracers = Vec::new();
    for (pid, name) in &procs {
        let file = work.join(format!("{name}.strace"));
        let child = Command::new("strace")
            .args(["-c", "-f", "-p", &pid.to_string(), "-o"])
            .arg(&file)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .context("cannot start strace")?;
        tracers.push((child, name.clone(), file));
    }
    let started = Instant::now();
    std::thread::sleep(Duration::from_secs_f64(args.window_s));
    for (child, _, _) in &tracers {
        // SAFETY: kill(2) on our own child.
        unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    }
    let window = started.elapsed().as_secs_f64();
    let ticks = window / period_s;
    let mut processes = Vec::new();
    for (mut child, name, file) in tracers {
        let _ = child.wait();
        let (calls, errors, by) = parse_strace(&std::fs::read_to_string(&file).unwrap_or_default());
        processes.push(ProcessCalls {
            process: name,
            calls,
            per_tick: calls as f64 / ticks,
            errors_per_tick: errors as f64 / ticks,
            by_call: by.into_iter().map(|(n, c)| (n, c as f64 / ticks)).collect(),
        });
    }
    let status = run.wait()?;
    remove_domain(&names);
    let report = SyscallsReport {
        machine: Machine::probe(),
        hil: hil.display().to_string(),
        period_ms: period_s * 1e3,
        ticks,
        processes,
    };
    println!(
        "system calls per tick, {} at {:.3} ms, {:.0} ticks traced:",
        report.hil, report.period_ms, report.ticks
    );
    println!(
        "{:<16} {:>9} {:>8}  top calls",
        "process", "per tick", "failed"
    );
    for p in &report.processes {
        let top: Vec<String> = p
            .by_call
            .iter()
            .take(6)
            .map(|(n, c)| format!("{n} {c:.2}"))
            .collect();
        println!(
            "{:<16} {:>9.2} {:>8.2}  {}",
            p.process,
            p.per_tick,
            p.errors_per_tick,
            top.join(", ")
        );
    }
    std::fs::create_dir_all(&args.out)?;
    let path = args.out.join("syscalls.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)?)?;
    println!("written {}", path.display());
    let _ = std::fs::remove_dir_all(&work);
    if !status.success() {
        eprintln!("hil bench syscalls: the run ended with {status}");
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn strace_tables_are_read_with_and_without_errors() {
        let text = "% time     seconds  usecs/call     calls    errors syscall\n\
------ ----------- ----------- --------- --------- ----------------\n\
 36.40    0.016404           8      2000           sendto\n\
 14.07    0.006342           4      1363       365 recvfrom\n\
------ ----------- ----------- --------- --------- ----------------\n\
100.00    0.045061           8      3363       365 total\n";
        let (calls, errors, by) = parse_strace(text);
        assert_eq!((calls, errors), (3363, 365));
        assert_eq!(by[0], ("sendto".to_string(), 2000));
        assert_eq!(by[1], ("recvfrom".to_string(), 1363));
    }
}
