//! `hil bench controller`: what a controller costs the loop, the built-in `hil-controller`
//! against a program of the user's (a Python controller on the `hil` package), side by
//! side: each period, each round, one `hil run` of each, alternated, so that a change of
//! the machine's load touches both alike; then a soak of the program at the shortest
//! period.
//!
//! ```text
//! hil bench controller --scenario FILE [--periods-ms 10,1] [--samples 3000] [--rounds 2]
//!                      [--soak-s 60] [--out DIR] -- PROGRAM ARGS...
//! ```
//!
//! Per run: sensor→command p50/p99 (µs, the monitor's `latency.sensor_to_command_us`),
//! deadline misses and lost samples (report.json), and the controller's CPU per tick:
//! the run time of all its threads (`/proc/<pid>/task/*/schedstat`, ns), read every
//! 20 ms while it runs, from the first read after the plant's readiness mark appeared
//! (the controller's start-up, an interpreter's imports, left out) to the last read before
//! it exits (its exit left out), divided by the samples. The scenario must suit both
//! controllers (e.g. `law = "pid"` with kp, ki, kd for `examples/python/pid.py`).

use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::Duration;

use anyhow::{Context, bail};
use hil_common::Scenario;

/// Arguments of `hil bench controller`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// The scenario both controllers run (its `samples` is replaced by `--samples`).
    #[arg(long)]
    pub scenario: PathBuf,
    /// Wall-clock periods, ms (each gives the time scale ts / period).
    #[arg(long, value_delimiter = ',', default_value = "10,1")]
    pub periods_ms: Vec<f64>,
    /// Ticks per run.
    #[arg(long, default_value_t = 3000, value_parser = clap::value_parser!(u64).range(100..=10_000_000))]
    pub samples: u64,
    /// Runs of each controller per period, alternated.
    #[arg(long, default_value_t = 2, value_parser = clap::value_parser!(u32).range(1..=100))]
    pub rounds: u32,
    /// A soak of the program at the shortest period, s (0: none).
    #[arg(long, default_value_t = 0.0)]
    pub soak_s: f64,
    /// Where the runs go (default: a directory under the system's temp directory, removed
    /// at the end).
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// The controller program and its arguments (after `--`), given `--scenario FILE
    /// --stack NAME --time-scale N` as `hil run` gives a launch file's `command`.
    #[arg(last = true, required = true, value_name = "PROGRAM")]
    pub command: Vec<String>,
}

/// One run's figures.
#[derive(Debug, Clone, Copy, Default)]
struct Figures {
    p50_us: f64,
    p99_us: f64,
    cpu_us_per_tick: f64,
    misses: u64,
    lost: u64,
    samples: u64,
}

/// Sum of the run times of every thread of `pid`, ns (`None`: it is gone).
fn run_time_ns(pid: u32) -> Option<u64> {
    let dir = std::fs::read_dir(format!("/proc/{pid}/task")).ok()?;
    let mut sum = 0u64;
    for t in dir.flatten() {
        let s = std::fs::read_to_string(t.path().join("schedstat")).ok()?;
        sum += s.split_whitespace().next()?.parse::<u64>().ok()?;
    }
    Some(sum)
}

/// The controller among the children of `hil run` (pid `parent`): the one that is not the
/// monitor, the plant or a bridge.
fn controller_child(parent: u32) -> Option<u32> {
    let kids = std::fs::read_to_string(format!("/proc/{parent}/task/{parent}/children")).ok()?;
    kids.split_whitespace()
        .filter_map(|p| p.parse::<u32>().ok())
        .find(|p| {
            let exe = std::fs::read(format!("/proc/{p}/cmdline")).unwrap_or_default();
            let argv0 = exe.split(|&b| b == 0).next().unwrap_or_default();
            !(argv0.ends_with(b"hil-monitor")
                || argv0.ends_with(b"hil-plant")
                || argv0.ends_with(b"hil-bridge"))
        })
}

fn toml_str(s: &str) -> String {
    toml::Value::String(s.into()).to_string()
}

/// `hil run` of `scenario` at `scale` on stack `stack` in `dir`, the controller `command`
/// (`None`: hil-controller).
fn one_run(
    hil: &Path,
    dir: &Path,
    stack: &str,
    scenario: &Path,
    scale: f64,
    command: Option<&[String]>,
) -> anyhow::Result<Figures> {
    let mut text = format!(
        "stack = {}\nscenario = {}\n[time]\nmode = \"scaled\"\nscale = {scale}\n",
        toml_str(stack),
        toml_str(&scenario.display().to_string())
    );
    if let Some(cmd) = command {
        let list: Vec<String> = cmd.iter().map(|a| toml_str(a)).collect();
        text.push_str(&format!(
            "[[process]]\nname = \"controller\"\ncommand = [{}]\n",
            list.join(", ")
        ));
    }
    std::fs::create_dir_all(dir)?;
    let launch = dir.join("launch.toml");
    std::fs::write(&launch, text)?;
    let out = dir.join("run");
    let mut child = Command::new(hil)
        .arg("run")
        .arg(&launch)
        .arg("--out")
        .arg(&out)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .context("cannot start hil run")?;
    let names = hil_common::services::StackNames::new(stack)?;
    let plant_ready = [hil_common::services::ServiceId::Ready("plant".into())];
    // The controller's run time when the plant became ready (its start-up left out), and
    // the last one read.
    let mut base: Option<u64> = None;
    let mut last: Option<u64> = None;
    let mut pid: Option<u32> = None;
    let status = loop {
        if let Some(s) = child.try_wait()? {
            break s;
        }
        if pid.is_none() {
            pid = controller_child(child.id());
        }
        if let Some(p) = pid
            && let Some(ns) = run_time_ns(p)
        {
            if base.is_none()
                && hil_common::transport::missing_services(&names, &plant_ready)
                    .is_ok_and(|m| m.is_empty())
            {
                base = Some(ns);
            }
            last = Some(ns);
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    if !status.success() {
        let mut err = String::new();
        if let Some(mut e) = child.stderr.take() {
            use std::io::Read;
            let _ = e.read_to_string(&mut err);
        }
        bail!("hil run {} failed ({status}): {err}", launch.display());
    }
    let r: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(out.join("report.json")).context("report.json")?,
    )?;
    let lat = &r["latency"]["sensor_to_command_us"];
    let samples = r["samples"].as_u64().unwrap_or(0);
    Ok(Figures {
        p50_us: lat["p50"].as_f64().unwrap_or(f64::NAN),
        p99_us: lat["p99"].as_f64().unwrap_or(f64::NAN),
        cpu_us_per_tick: match (base, last) {
            (Some(b), Some(l)) => (l - b) as f64 / 1e3 / samples.max(1) as f64,
            _ => f64::NAN,
        },
        misses: r["deadline_misses"].as_u64().unwrap_or(0),
        lost: r["lost_samples"].as_u64().unwrap_or(0),
        samples,
    })
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// Entry point of `hil bench controller`.
pub fn main(args: Args) -> anyhow::Result<ExitCode> {
    let sc = Scenario::from_file(&args.scenario)?;
    for &p in &args.periods_ms {
        // The plant's shortest period is 10 µs.
        if !(p.is_finite() && p >= 0.01) {
            bail!("--periods-ms {p}: must be a period of at least 0.01 ms (the plant's limit)");
        }
    }
    if !(args.soak_s.is_finite() && args.soak_s >= 0.0) {
        bail!("--soak-s {}: must be seconds >= 0", args.soak_s);
    }
    let hil = std::env::current_exe().context("cannot locate the running hil")?;
    let (root, temporary) = match &args.out {
        Some(d) => (d.clone(), false),
        None => (
            std::env::temp_dir().join(format!("hil-bench-controller-{}", std::process::id())),
            true,
        ),
    };
    let scenario_with = |samples: u64, name: &str| -> anyhow::Result<PathBuf> {
        let text = std::fs::read_to_string(&args.scenario)?;
        let body: String = text
            .lines()
            .filter(|l| !l.trim_start().starts_with("samples"))
            .map(|l| format!("{l}\n"))
            .collect();
        std::fs::create_dir_all(&root)?;
        let p = root.join(name);
        std::fs::write(&p, format!("samples = {samples}\n{body}"))?;
        Ok(p)
    };
    let sc_path = scenario_with(args.samples, "scenario.toml")?;
    let shown = args.command.join(" ");
    println!(
        "controller cost: hil-controller against `{shown}`, {} ticks per run, {} round(s), alternated",
        args.samples, args.rounds
    );
    println!(
        "{:<16} {:>9} {:>14} {:>14} {:>14} {:>8} {:>6}",
        "controller", "period", "s→c p50 µs", "s→c p99 µs", "CPU µs/tick", "misses", "lost"
    );
    let mut n = 0;
    for &p in &args.periods_ms {
        let scale = sc.ts * 1e3 / p;
        let mut rust = Vec::new();
        let mut prog = Vec::new();
        for _ in 0..args.rounds {
            for which in [None, Some(args.command.as_slice())] {
                n += 1;
                let stack = format!("bc{}-{n}", std::process::id());
                let f = one_run(&hil, &root.join(&stack), &stack, &sc_path, scale, which)?;
                if which.is_none() {
                    &mut rust
                } else {
                    &mut prog
                }
                .push(f);
            }
        }
        for (name, v) in [("hil-controller", &rust), ("program", &prog)] {
            println!(
                "{name:<16} {:>6} ms {:>14.1} {:>14.1} {:>14.1} {:>8} {:>6}",
                p,
                median(v.iter().map(|f| f.p50_us).collect()),
                median(v.iter().map(|f| f.p99_us).collect()),
                median(v.iter().map(|f| f.cpu_us_per_tick).collect()),
                v.iter().map(|f| f.misses).sum::<u64>(),
                v.iter().map(|f| f.lost).sum::<u64>(),
            );
        }
    }
    if args.soak_s > 0.0 {
        let p = args
            .periods_ms
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        let samples = (args.soak_s * 1e3 / p).round() as u64;
        let soak = scenario_with(samples, "soak.toml")?;
        let stack = format!("bc{}-soak", std::process::id());
        let f = one_run(
            &hil,
            &root.join(&stack),
            &stack,
            &soak,
            sc.ts * 1e3 / p,
            Some(&args.command),
        )?;
        println!(
            "soak of `{shown}`: {} s at {p} ms, {} of {samples} samples, {} deadline misses, {} lost; s→c p50 {:.1} µs, p99 {:.1} µs, CPU {:.1} µs/tick",
            args.soak_s, f.samples, f.misses, f.lost, f.p50_us, f.p99_us, f.cpu_us_per_tick
        );
    }
    if temporary {
        let _ = std::fs::remove_dir_all(&root);
    }
    Ok(ExitCode::SUCCESS)
}
