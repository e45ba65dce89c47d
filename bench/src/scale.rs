//! `hil bench scale`: how many independent stacks one host carries before the first
//! deadline miss, and what each costs in CPU, resident memory and shared memory.
//!
//! ```text
//! hil bench scale [--scenario FILE] [--fast-stacks 1,2,3,4,6,8] [--fast-samples 5000] [--fast-time-scale 300]
//!                 [--slow-stacks 1,8,16] [--slow-samples 100] [--out DIR]
//!                 [--rt fifo:50] [--lock-memory] [--cpus ..]   (passed to every `hil run`)
//! ```
//!
//! For each period (1 ms = `--time-scale 300`, then 0.3 s = real time) and each N of its
//! list, N copies of `hil run SCENARIO --time-scale S --stack <unique>` run at once (the
//! scenario with `samples` overridden). While they run, the bench samples every process of
//! every stack twice (at 40 % and 80 % of the expected duration) from
//! `/proc/<pid>/task/*/schedstat` (the CPU time its threads ran, ns), `/proc/<pid>/status` (VmRSS) and `smaps_rollup` (PSS), and
//! sums the `/dev/shm` files of each stack's iceoryx2 prefix (`hil_<stack>_`); the CPU
//! between the two samples, per tick of the period, is the *steady* cost of each process.
//! After the runs: each `report.json`'s `deadline_misses`, and the CPU of each whole stack
//! from `wait4` (the `hil run` process and its reaped children, start-up and report
//! included). Every N of a list runs; the count "before the first miss" is
//! the largest N below the first one that missed.
//! Figures go to stdout and `DIR/scale.json` (default `target/bench/`).

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::Duration;

use anyhow::{Context, bail};
use hil_common::clock::{NS_PER_S, now_ns};
use hil_common::services::StackNames;
use hil_common::time_mode::TimeMode;
use serde::Serialize;

use crate::machine::{Machine, loadavg};
use crate::ping::remove_domain;

/// Arguments of `hil bench scale`.
#[derive(Debug, clap::Args)]
pub struct ScaleArgs {
    /// Scenario every stack runs (its `samples` is overridden).
    #[arg(long, default_value = "scenarios/demo.toml")]
    pub scenario: PathBuf,
    /// Stack counts of the fast runs (`--fast-time-scale`, 1 ms by default), comma-separated,
    /// in increasing order; `none` skips them.
    #[arg(long, default_value = "1,2,3,4,6,8", value_parser = stack_counts)]
    pub fast_stacks: StackCounts,
    /// Ticks per stack at 1 ms.
    #[arg(long, default_value_t = 5_000)]
    pub fast_samples: u64,
    /// Time scale of the fast runs (300: 1 ms; 30: 10 ms, how a test farm runs many
    /// scenarios at once).
    #[arg(long, default_value_t = 300.0)]
    pub fast_time_scale: f64,
    /// Stack counts at 0.3 s (real time), comma-separated, in increasing order; `none`
    /// skips them.
    #[arg(long, default_value = "1,8,16", value_parser = stack_counts)]
    pub slow_stacks: StackCounts,
    /// Ticks per stack at 0.3 s.
    #[arg(long, default_value_t = 100)]
    pub slow_samples: u64,
    /// Output directory of scale.json.
    #[arg(long, default_value = "target/bench")]
    pub out: PathBuf,
    /// Pause between two stack starts, ms (0: all at once). With a ramp, give the stacks
    /// enough ticks to overlap: every stack must still run when the last one starts.
    #[arg(long, default_value_t = 0)]
    pub ramp_ms: u64,
    /// The `hil` of the build to measure (default: this one); `hil run` starts the
    /// binaries beside it. Run the bench once per build, one after the other, to compare
    /// two builds side by side.
    #[arg(long)]
    pub hil: Option<PathBuf>,
    /// Real-time settings of every stack's loop processes (passed to each `hil run`).
    #[command(flatten)]
    pub rt: hil_common::rt::RtArgs,
}

/// The stack counts of one period (`1,8,16`, or `none`).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StackCounts(pub Vec<usize>);

/// `1,8,16` (each ≥ 1, increasing) or `none` (an empty list).
fn stack_counts(s: &str) -> Result<StackCounts, String> {
    let s = s.trim();
    if s.is_empty() || s == "none" {
        return Ok(StackCounts(Vec::new()));
    }
    let v = s
        .split(',')
        .map(|p| {
            p.trim()
                .parse::<usize>()
                .ok()
                .filter(|&n| (1..=MAX_STACKS).contains(&n))
                .ok_or_else(|| {
                    format!("`{p}`: a stack count is a whole number in 1..={MAX_STACKS}")
                })
        })
        .collect::<Result<Vec<_>, _>>()?;
    if v.windows(2).any(|w| w[0] >= w[1]) {
        return Err(format!("`{s}`: the counts must increase"));
    }
    Ok(StackCounts(v))
}

/// Most stacks one step may start (4 processes each).
pub const MAX_STACKS: usize = 2_000;

/// One process of one stack, sampled while it ran.
#[derive(Debug, Clone, Serialize)]
pub struct ProcSample {
    /// `comm` (hil, hil-monitor, hil-controller, hil-plant).
    pub name: String,
    /// CPU between the two samples / wall time between them (1.0 = one core).
    pub cpu_fraction: f64,
    /// The same as CPU per tick of the run's period, µs (the steady state, without start-up
    /// and report).
    pub cpu_us_per_tick: f64,
    /// VmRSS at the second sample, KiB.
    pub rss_kib: u64,
    /// PSS (proportional set size, `/proc/<pid>/smaps_rollup`) at the second sample, KiB:
    /// the shared binary, libraries and shared memory divided among the processes that
    /// map them, where RSS counts them once per process.
    pub pss_kib: u64,
}

/// One stack of one step.
#[derive(Debug, Clone, Serialize)]
pub struct StackRow {
    /// Stack name.
    pub stack: String,
    /// `hil run` exit code.
    pub exit_code: i32,
    /// `report.json` `samples`.
    pub samples: u64,
    /// `report.json` `deadline_misses`.
    pub deadline_misses: u64,
    /// `report.json` `deadline_misses_by_cause.plant_late`.
    pub misses_plant_late: u64,
    /// `report.json` `deadline_misses_by_cause.command_late`.
    pub misses_command_late: u64,
    /// `report.json` `host_stalls.count`.
    pub host_stalls: u64,
    /// `report.json` `host_stalls.longest_us`, µs.
    pub longest_stall_us: f64,
    /// `report.json` `lost_samples`.
    pub lost_samples: u64,
    /// `report.json` `latency.sensor_to_command_us.p99`, µs.
    pub sensor_to_command_p99_us: f64,
    /// CPU of the whole stack (hil run + its children, wait4), ms.
    pub cpu_ms: f64,
    /// That CPU per tick, µs (start-up, the run and the report).
    pub cpu_us_per_tick: f64,
    /// CPU per tick of the stack's processes between the two samples, µs (the steady
    /// state).
    pub steady_us_per_tick: f64,
    /// Processes sampled while running.
    pub processes: Vec<ProcSample>,
    /// Apparent size of the stack's `/dev/shm/hil_<stack>_*` files, KiB.
    pub shm_kib: u64,
    /// Their allocated size (blocks), KiB.
    pub shm_allocated_kib: u64,
    /// Number of those files.
    pub shm_files: usize,
}

/// N stacks at one period.
#[derive(Debug, Clone, Serialize)]
pub struct Step {
    /// Period, ms.
    pub period_ms: f64,
    /// `--time-scale`.
    pub time_scale: f64,
    /// Stacks at once.
    pub stacks: usize,
    /// Wall time of the step, s.
    pub wall_s: f64,
    /// Deadline misses of all stacks.
    pub deadline_misses: u64,
    /// Stacks that ended without a report (their `hil run` error went to stderr).
    pub failed_stacks: usize,
    /// Load average when the step started.
    pub load_before: String,
    /// Each stack.
    pub rows: Vec<StackRow>,
}

/// The whole run.
#[derive(Debug, Clone, Serialize)]
pub struct ScaleReport {
    /// Host.
    pub machine: Machine,
    /// The command line.
    pub command: String,
    /// Every step.
    pub steps: Vec<Step>,
    /// Per period (ms): the largest N before the first step with a deadline miss (`null`:
    /// the first step already missed).
    pub max_stacks_without_miss: BTreeMap<String, Option<usize>>,
}

/// The parent of a process, from /proc/<pid>/stat.
fn ppid_of(pid: i32) -> Option<i32> {
    let s = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    // Fields after the `(comm)`: state ppid ...
    let rest = &s[s.rfind(')')? + 2..];
    rest.split_whitespace().nth(1)?.parse().ok()
}

/// `comm` of a process (empty once it is gone).
pub(crate) fn comm_of(pid: i32) -> String {
    std::fs::read_to_string(format!("/proc/{pid}/comm"))
        .map(|s| s.trim().to_string())
        .unwrap_or_default()
}

/// The KiB figure of line `key` (e.g. `VmRSS:`) of `/proc/<pid>/<file>`, 0 if unreadable.
fn kib_field(pid: i32, file: &str, key: &str) -> u64 {
    std::fs::read_to_string(format!("/proc/{pid}/{file}"))
        .ok()
        .and_then(|s| {
            s.lines()
                .find_map(|l| l.strip_prefix(key))
                .and_then(|v| v.split_whitespace().next()?.parse().ok())
        })
        .unwrap_or(0)
}

fn rss_kib(pid: i32) -> u64 {
    kib_field(pid, "status", "VmRSS:")
}

fn pss_kib(pid: i32) -> u64 {
    kib_field(pid, "smaps_rollup", "Pss:")
}

/// `root` and its children (one level: `hil run` starts the three processes directly).
pub(crate) fn family(root: i32) -> Vec<i32> {
    let mut pids = vec![root];
    pids.extend(children_by_parent().remove(&root).unwrap_or_default());
    pids
}

/// Every process's children, from one pass over `/proc` (a pass per stack would read
/// every process's `stat` once per stack: minutes at 1,000 stacks).
fn children_by_parent() -> BTreeMap<i32, Vec<i32>> {
    let mut kids: BTreeMap<i32, Vec<i32>> = BTreeMap::new();
    if let Ok(dir) = std::fs::read_dir("/proc") {
        for e in dir.flatten() {
            if let Some(pid) = e.file_name().to_str().and_then(|s| s.parse::<i32>().ok())
                && let Some(ppid) = ppid_of(pid)
            {
                kids.entry(ppid).or_default().push(pid);
            }
        }
    }
    kids
}

/// For each of `roots`, the time and each process's CPU time so far, ns ([`cpu_ns`]: the
/// time its threads ran, to the nanosecond, where `stat`'s utime + stime count 10 ms clock
/// ticks).
fn snapshots(roots: &[i32]) -> Vec<(u64, BTreeMap<i32, u64>)> {
    let kids = children_by_parent();
    roots
        .iter()
        .map(|&root| {
            let t = now_ns();
            let m = std::iter::once(root)
                .chain(kids.get(&root).into_iter().flatten().copied())
                .filter_map(|p| cpu_ns(p).map(|c| (p, c)))
                .collect();
            (t, m)
        })
        .collect()
}

/// CPU time a process has run, ns: the first field of `/proc/<pid>/task/<tid>/schedstat`,
/// summed over its threads (the process's own `schedstat` is its main thread's alone;
/// `hil run` copies its children's logs on threads). `None` if unreadable, or all zero (a
/// kernel without schedstats).
fn cpu_ns(pid: i32) -> Option<u64> {
    let tasks = std::fs::read_dir(format!("/proc/{pid}/task")).ok()?;
    let sum: u64 = tasks
        .flatten()
        .filter_map(|t| {
            std::fs::read_to_string(t.path().join("schedstat"))
                .ok()?
                .split_whitespace()
                .next()?
                .parse::<u64>()
                .ok()
        })
        .sum();
    (sum > 0).then_some(sum)
}

/// (apparent KiB, allocated KiB, files) of the stack's /dev/shm files.
fn shm_of(names: &StackNames) -> (u64, u64, usize) {
    use std::os::unix::fs::MetadataExt;
    let (mut size, mut alloc, mut n) = (0, 0, 0);
    if let Ok(dir) = std::fs::read_dir("/dev/shm") {
        for e in dir.flatten() {
            if names.owns_shm_file(&e.file_name().to_string_lossy())
                && let Ok(m) = e.metadata()
            {
                size += m.len();
                alloc += m.blocks() * 512;
                n += 1;
            }
        }
    }
    (size / 1024, alloc / 1024, n)
}

/// The scenario with `samples` replaced, written to `dir`.
fn scenario_copy(src: &Path, samples: u64, dir: &Path) -> anyhow::Result<PathBuf> {
    let text =
        std::fs::read_to_string(src).with_context(|| format!("cannot read {}", src.display()))?;
    let mut out = format!("samples = {samples}\n");
    for line in text.lines() {
        if !line.trim_start().starts_with("samples") {
            out.push_str(line);
            out.push('\n');
        }
    }
    let p = dir.join("scenario.toml");
    std::fs::write(&p, out)?;
    Ok(p)
}

struct Running {
    names: StackNames,
    pid: i32,
    out: PathBuf,
}

/// How every `hil run` of the bench starts: which build, its real-time arguments, the pause
/// between two starts (ms).
struct How {
    exe: PathBuf,
    rt_args: Vec<String>,
    ramp_ms: u64,
}

/// Run `n` stacks at once at `time_scale` for `samples` ticks.
fn step(
    n: usize,
    time_scale: f64,
    samples: u64,
    scenario: &Path,
    work: &Path,
    how: &How,
) -> anyhow::Result<Step> {
    let How {
        exe,
        rt_args,
        ramp_ms,
    } = how;
    let ramp_ms = *ramp_ms;
    let period_s = TimeMode::Scaled(time_scale)
        .period_s(0.3)
        .expect("a scaled mode has a period");
    let expected_ns = (samples as f64 * period_s * 1e9) as u64;
    let load_before = loadavg();
    let t0 = now_ns();
    let mut running = Vec::new();
    for i in 0..n {
        let names = StackNames::new(&format!("s{}n{n}x{}_{i}", std::process::id(), time_scale))?;
        let out = work.join(names.stack());
        let child = Command::new(exe)
            .arg("run")
            .arg(scenario)
            .args(["--time-scale", &time_scale.to_string(), "--stack"])
            .arg(names.stack())
            .arg("--out")
            .arg(&out)
            .args(rt_args)
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(std::fs::File::create(
                work.join(format!("{}.stderr", names.stack())),
            )?)
            .spawn()
            .context("cannot start hil run")?;
        if ramp_ms > 0 && i + 1 < n {
            std::thread::sleep(Duration::from_millis(ramp_ms));
        }
        running.push(Running {
            names,
            pid: child.id() as i32,
            out,
        });
    }
    // Two snapshots in the steady state (the processes start within ~100 ms of the last
    // start).
    let started = now_ns();
    let wait_until = |frac: f64| {
        let t = started
            + 200_000_000
            + ((t0 + expected_ns).saturating_sub(started) as f64 * frac) as u64;
        hil_common::clock::sleep_until_ns(t);
    };
    let roots: Vec<i32> = running.iter().map(|r| r.pid).collect();
    wait_until(0.4);
    let first = snapshots(&roots);
    wait_until(0.8);
    let second = snapshots(&roots);
    let mut procs: Vec<Vec<ProcSample>> = Vec::new();
    let mut shm = Vec::new();
    for (i, r) in running.iter().enumerate() {
        let (ta, a) = &first[i];
        let (tb, b) = &second[i];
        let wall = (tb - ta) as f64 / 1e9;
        procs.push(
            b.iter()
                .map(|(pid, cb)| {
                    let ca = a.get(pid).copied().unwrap_or(*cb);
                    ProcSample {
                        name: comm_of(*pid),
                        cpu_fraction: cb.saturating_sub(ca) as f64 / 1e9 / wall,
                        cpu_us_per_tick: cb.saturating_sub(ca) as f64 / 1e3 / wall * period_s,
                        rss_kib: rss_kib(*pid),
                        pss_kib: pss_kib(*pid),
                    }
                })
                .collect(),
        );
        shm.push(shm_of(&r.names));
    }
    // Reap every stack (bounded: 3× the expected time plus 30 s, then SIGTERM).
    let limit = t0 + 3 * expected_ns + 30 * NS_PER_S;
    let mut exits: Vec<Option<(i32, libc::rusage)>> = vec![None; running.len()];
    while exits.iter().any(Option::is_none) {
        for (i, r) in running.iter().enumerate() {
            if exits[i].is_some() {
                continue;
            }
            let mut status = 0;
            // SAFETY: an all-zero rusage is a valid value to be overwritten.
            let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
            // SAFETY: wait4 on our own child with valid out-pointers.
            if unsafe { libc::wait4(r.pid, &mut status, libc::WNOHANG, &mut ru) } == r.pid {
                let code = if libc::WIFEXITED(status) {
                    libc::WEXITSTATUS(status)
                } else {
                    128 + libc::WTERMSIG(status)
                };
                exits[i] = Some((code, ru));
            } else if now_ns() > limit {
                // SAFETY: kill(2) on our own unreaped child; hil run forwards it.
                unsafe { libc::kill(r.pid, libc::SIGTERM) };
            }
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let wall_s = (now_ns() - t0) as f64 / 1e9;
    let mut rows = Vec::new();
    for (i, r) in running.iter().enumerate() {
        let (code, ru) = exits[i].expect("every stack was reaped");
        let tv = |t: libc::timeval| t.tv_sec as f64 * 1e3 + t.tv_usec as f64 / 1e3;
        let cpu_ms = tv(ru.ru_utime) + tv(ru.ru_stime);
        let report: serde_json::Value = std::fs::read_to_string(r.out.join("report.json"))
            .ok()
            .and_then(|s| serde_json::from_str(&s).ok())
            .unwrap_or(serde_json::Value::Null);
        let u = |k: &str| report[k].as_u64().unwrap_or(0);
        let got = u("samples");
        rows.push(StackRow {
            stack: r.names.stack().into(),
            exit_code: code,
            samples: got,
            deadline_misses: u("deadline_misses"),
            misses_plant_late: report["deadline_misses_by_cause"]["plant_late"]
                .as_u64()
                .unwrap_or(0),
            misses_command_late: report["deadline_misses_by_cause"]["command_late"]
                .as_u64()
                .unwrap_or(0),
            host_stalls: report["host_stalls"]["count"].as_u64().unwrap_or(0),
            longest_stall_us: report["host_stalls"]["longest_us"].as_f64().unwrap_or(0.0),
            lost_samples: u("lost_samples"),
            sensor_to_command_p99_us: report["latency"]["sensor_to_command_us"]["p99"]
                .as_f64()
                .unwrap_or(f64::NAN),
            cpu_ms,
            cpu_us_per_tick: cpu_ms * 1e3 / got.max(1) as f64,
            steady_us_per_tick: procs[i].iter().map(|p| p.cpu_us_per_tick).sum(),
            processes: procs[i].clone(),
            shm_kib: shm[i].0,
            shm_allocated_kib: shm[i].1,
            shm_files: shm[i].2,
        });
        remove_domain(&r.names);
        let _ = std::fs::remove_dir_all(&r.out);
    }
    let failed: Vec<String> = rows
        .iter()
        .filter(|r| r.exit_code != 0 && r.samples == 0)
        .map(|r| r.stack.clone())
        .collect();
    for bad in rows.iter().filter(|r| failed.contains(&r.stack)).take(3) {
        let err =
            std::fs::read_to_string(work.join(format!("{}.stderr", bad.stack))).unwrap_or_default();
        let why = err
            .lines()
            .rev()
            .find(|l| !l.trim().is_empty())
            .unwrap_or("");
        eprintln!(
            "hil bench scale: stack `{}` failed (exit {}) without a report: {why}",
            bad.stack, bad.exit_code
        );
    }
    for r in &running {
        let _ = std::fs::remove_file(work.join(format!("{}.stderr", r.names.stack())));
    }
    Ok(Step {
        period_ms: period_s * 1e3,
        time_scale,
        stacks: n,
        wall_s,
        deadline_misses: rows.iter().map(|r| r.deadline_misses).sum(),
        failed_stacks: failed.len(),
        load_before,
        rows,
    })
}

fn print_step(s: &Step) {
    // Means over the stacks that ran (a failed stack has no ticks to spread its CPU over).
    let ran = || s.rows.iter().filter(|r| r.samples > 0);
    let n = ran().count().max(1) as f64;
    let mean = |f: &dyn Fn(&StackRow) -> f64| ran().map(f).sum::<f64>() / n;
    let by_name = |name: &str| {
        let v: Vec<&ProcSample> = s
            .rows
            .iter()
            .flat_map(|r| r.processes.iter())
            .filter(|p| p.name == name)
            .collect();
        let k = v.len().max(1) as f64;
        (
            v.iter().map(|p| p.cpu_us_per_tick).sum::<f64>() / k,
            v.iter().map(|p| p.rss_kib).sum::<u64>() as f64 / k / 1024.0,
            v.iter().map(|p| p.pss_kib).sum::<u64>() as f64 / k / 1024.0,
        )
    };
    let (pc, pr, pp) = by_name("hil-plant");
    let (cc, cr, cp) = by_name("hil-controller");
    let (mc, mr, mp) = by_name("hil-monitor");
    let (hc, hr, hp) = by_name("hil");
    println!(
        "| {:.1} ms | {} | {} | {:.1} | {:.1} | {:.1} | {:.1}/{:.1}/{:.1}/{:.1} | {:.1}/{:.1}/{:.1}/{:.1} MiB | {:.1}/{:.1}/{:.1}/{:.1} MiB | {:.0} KiB | {:.0} | {} |",
        s.period_ms,
        s.stacks,
        {
            let sum = |f: &dyn Fn(&StackRow) -> u64| s.rows.iter().map(f).sum::<u64>();
            let stalls = sum(&|r| r.host_stalls);
            let longest = s
                .rows
                .iter()
                .map(|r| r.longest_stall_us)
                .fold(0.0, f64::max);
            let mut m = if s.deadline_misses > 0 {
                format!(
                    "{} ({} plant / {} command late)",
                    s.deadline_misses,
                    sum(&|r| r.misses_plant_late),
                    sum(&|r| r.misses_command_late)
                )
            } else {
                "0".to_string()
            };
            if stalls > 0 {
                m += &format!(", {stalls} stalls (longest {:.1} ms)", longest / 1e3);
            }
            if s.failed_stacks > 0 {
                m += &format!(", {} stacks failed", s.failed_stacks);
            }
            m
        },
        mean(&|r| r.cpu_us_per_tick),
        mean(&|r| r.steady_us_per_tick),
        {
            let v: Vec<f64> = s
                .rows
                .iter()
                .map(|r| r.sensor_to_command_p99_us)
                .filter(|x| x.is_finite())
                .collect();
            v.iter().sum::<f64>() / v.len().max(1) as f64
        },
        pc,
        cc,
        mc,
        hc,
        pr,
        cr,
        mr,
        hr,
        pp,
        cp,
        mp,
        hp,
        mean(&|r| r.shm_kib as f64),
        mean(&|r| r.shm_allocated_kib as f64),
        s.load_before
    );
}

/// Entry point of `hil bench scale`.
pub fn main(args: ScaleArgs) -> anyhow::Result<ExitCode> {
    let ts = args.fast_time_scale;
    if !(ts.is_finite() && (1.0..=3_000.0).contains(&ts)) {
        bail!("--fast-time-scale {ts}: must be a number in [1, 3000] (0.3 s to 100 µs)");
    }
    let mut machine = Machine::probe();
    let work = std::env::temp_dir().join(format!("hil-bench-scale-{}", std::process::id()));
    std::fs::create_dir_all(&work)?;
    println!(
        "hil bench scale: {} CPUs ({}), load {}",
        machine.nproc,
        machine.cpu_model(),
        machine.load_before
    );
    println!(
        "\n| period | stacks | misses | CPU µs/tick/stack | steady µs/tick/stack | s→c p99 µs | steady µs/tick plant/ctl/mon/hil | RSS plant/ctl/mon/hil | PSS plant/ctl/mon/hil | shm/stack | shm alloc KiB | load before |"
    );
    println!("|---|---:|---:|---:|---:|---:|---|---|---|---:|---:|---|");
    let how = How {
        exe: match &args.hil {
            Some(p) => p.clone(),
            None => crate::self_exe()?,
        },
        rt_args: args.rt.settings()?.to_args(),
        ramp_ms: args.ramp_ms,
    };
    let mut steps = Vec::new();
    let mut best = BTreeMap::new();
    for (time_scale, samples, counts) in [
        (args.fast_time_scale, args.fast_samples, &args.fast_stacks.0),
        (1.0, args.slow_samples, &args.slow_stacks.0),
    ] {
        let scenario = {
            let dir = work.join(format!("x{time_scale}"));
            std::fs::create_dir_all(&dir)?;
            scenario_copy(&args.scenario, samples, &dir)?
        };
        let mut ok: Option<usize> = None;
        let mut missed = false;
        let mut key = String::new();
        for &n in counts.iter() {
            let s = step(n, time_scale, samples, &scenario, &work, &how)?;
            print_step(&s);
            key = format!("{}", s.period_ms);
            missed |= s.deadline_misses > 0 || s.failed_stacks > 0;
            if !missed {
                ok = Some(n);
            }
            steps.push(s);
        }
        if !counts.is_empty() {
            best.insert(key, ok);
        }
    }
    let _ = std::fs::remove_dir_all(&work);
    machine.load_after = loadavg();
    let report = ScaleReport {
        machine,
        command: std::env::args().collect::<Vec<_>>().join(" "),
        steps,
        max_stacks_without_miss: best,
    };
    std::fs::create_dir_all(&args.out)?;
    let path = args.out.join("scale.json");
    std::fs::write(&path, serde_json::to_string_pretty(&report)? + "\n")
        .with_context(|| format!("write {}", path.display()))?;
    for (period, n) in &report.max_stacks_without_miss {
        match n {
            Some(n) => println!("at {period} ms: {n} stacks without a deadline miss"),
            None => println!("at {period} ms: a deadline miss already with the first count"),
        }
    }
    println!(
        "load after: {}; wrote {}",
        report.machine.load_after,
        path.display()
    );
    Ok(ExitCode::SUCCESS)
}
