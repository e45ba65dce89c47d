//! `hil bench watch`: what watching a stack costs its loop.
//!
//! ```text
//! hil bench watch [--scenario scenarios/demo.toml] [--runs 3] [--duration 30s] [--time-scale 300]
//!                 [--out target/bench] [--keep-runs]
//! ```
//!
//! Runs the same scenario `2 × --runs` times with `hil run` (the `hil` running this bench),
//! each run `--duration` of wall clock, alternating runs without watchers and runs with
//! them in ABBA order ([`figures::order`]). A run *with* watchers has the monitor's metrics
//! endpoint on (`[monitor] metrics` on a free loopback port), scraped once a second
//! ([`scrape`]), and a real `hil top` attached to the stack from the plant's start to the
//! end of the run, on a pty of its own (120 × 40, [`super::pty`]), quit with `q`. A run
//! *without* has neither. From each run's `report.json` the bench takes sensor→command
//! and tick lateness p50 and p99 and prints them per run, then per figure the median and
//! range of each kind, the difference of the medians and the run-to-run spread of the runs
//! without watchers (largest − smallest) as the noise it is judged against. Everything
//! goes to `OUT/watch.json`; each run's directory is `OUT/watch-runs/NN-with|without/`
//! (its `samples.bin`, `trajectory.csv` and plots are removed unless `--keep-runs`).
//!
//! On a terminal each run draws the progress line of `hil run` ([`super::progress`]); in a
//! pipe only the lines above are printed.

pub mod figures;
pub mod scrape;

use std::net::{Ipv4Addr, SocketAddr, TcpListener};
use std::path::{Path, PathBuf};
use std::process::{Command, ExitCode, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use hil_common::Scenario;
use hil_common::services::{ServiceId, StackNames};
use hil_common::time_mode::TimeMode;
use hil_common::transport::missing_services;
use serde::Serialize;

use figures::{Kind, RunFigures, compare, order, table};
use scrape::{ScrapeCounts, Scraper};

use super::progress::Progress;
use super::pty::PtyChild;

/// Arguments of `hil bench watch`.
#[derive(Debug, clap::Args)]
pub struct WatchArgs {
    /// Scenario of every run (its `samples` is set from --duration and --time-scale).
    #[arg(long, default_value = "scenarios/demo.toml")]
    pub scenario: PathBuf,
    /// Pairs of runs: each pair is one run without watchers and one with (1 to 50).
    #[arg(long, default_value_t = 3)]
    pub runs: u32,
    /// Wall-clock length of each run (e.g. 30s; 1 s to 1 h).
    #[arg(long, default_value = "30s", value_parser = hil_common::duration::parse_duration)]
    pub duration: Duration,
    /// Time scale of every run (300: the paper's 0.3 s period as 1 ms; 1 to 1000).
    #[arg(long, default_value_t = 300.0)]
    pub time_scale: f64,
    /// Output directory of watch.json and of the runs (`watch-runs/`).
    #[arg(long, default_value = "target/bench")]
    pub out: PathBuf,
    /// Keep every file of the runs (samples.bin, trajectory.csv, plots: ~15 MB per 30 s
    /// at 1 ms); by default only reports and logs stay.
    #[arg(long)]
    pub keep_runs: bool,
}

/// Size of the pty of `hil top`, characters.
const TOP_COLS: u16 = 120;
const TOP_ROWS: u16 = 40;
/// How long a run's plant may take to come up, and `hil top` to quit on `q`.
const READY_LIMIT: Duration = Duration::from_secs(60);
const QUIT_LIMIT: Duration = Duration::from_secs(10);

/// `hil top`'s side of a run with watchers.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct TopOutcome {
    /// Exit code after `q` (`None`: killed after [`QUIT_LIMIT`], or by a signal).
    pub exit_code: Option<i32>,
    /// Bytes it drew on its terminal.
    pub drawn_bytes: u64,
}

/// One run of the bench.
#[derive(Debug, Clone, Serialize)]
pub struct Run {
    /// 1-based position in the order of runs.
    pub index: usize,
    /// With or without watchers.
    pub kind: Kind,
    /// Its stack name.
    pub stack: String,
    /// Its run directory.
    pub dir: PathBuf,
    /// What its report says.
    pub figures: RunFigures,
    /// The attached `hil top` (runs with watchers).
    pub top: Option<TopOutcome>,
    /// The 1 Hz scrapes (runs with watchers).
    pub scrapes: Option<ScrapeCounts>,
}

impl Run {
    /// Whether the watchers did what they were there for: `hil top` drew and quit with 0,
    /// and at least one scrape was answered.
    pub fn watchers_ok(&self) -> bool {
        match (self.top, self.scrapes) {
            (Some(t), Some(s)) => t.exit_code == Some(0) && t.drawn_bytes > 0 && s.ok > 0,
            _ => self.kind == Kind::Without,
        }
    }

    fn line(&self, total: usize) -> String {
        let f = &self.figures;
        let mut s = format!(
            "run {}/{total} {:<7}: sensor→command p50 {:.1} p99 {:.1} µs, tick lateness p50 {:.1} p99 {:.1} µs, {} samples, {} lost, {} misses",
            self.index,
            self.kind.as_str(),
            f.s2c_p50_us,
            f.s2c_p99_us,
            f.lateness_p50_us,
            f.lateness_p99_us,
            f.samples,
            f.lost_samples,
            f.deadline_misses
        );
        if let (Some(t), Some(sc)) = (self.top, self.scrapes) {
            s += &format!(
                "; hil top drew {} KiB, exit {}; scrapes {} ok, {} failed",
                t.drawn_bytes / 1024,
                t.exit_code
                    .map_or_else(|| "none (killed)".to_string(), |c| c.to_string()),
                sc.ok,
                sc.failed
            );
        }
        s
    }
}

/// `watch.json`.
#[derive(Debug, Serialize)]
pub struct WatchReport {
    /// The host and its load before and after.
    pub machine: hil_bench::Machine,
    /// The command line.
    pub command: String,
    /// The scenario file.
    pub scenario: PathBuf,
    /// Time scale of every run.
    pub time_scale: f64,
    /// Wall-clock period of every run, ms.
    pub period_ms: f64,
    /// Ticks per run.
    pub samples_per_run: u64,
    /// Every run, in order.
    pub runs: Vec<Run>,
    /// Per figure: with against without.
    pub comparison: Vec<figures::Comparison>,
}

/// The arguments checked, naming flag, value and limit.
fn check(a: &WatchArgs) -> anyhow::Result<()> {
    if !(1..=50).contains(&a.runs) {
        bail!("--runs {}: must be 1 to 50 pairs", a.runs);
    }
    if !(Duration::from_secs(1)..=Duration::from_secs(3600)).contains(&a.duration) {
        bail!("--duration {:?}: must be 1 s to 1 h", a.duration);
    }
    if !(a.time_scale.is_finite() && (1.0..=1000.0).contains(&a.time_scale)) {
        bail!("--time-scale {}: must be 1 to 1000", a.time_scale);
    }
    Ok(())
}

/// The scenario text with `samples` set and, for a run with watchers, the metrics endpoint
/// on `metrics`.
fn scenario_text(
    base: &toml::Table,
    samples: u64,
    metrics: Option<SocketAddr>,
) -> anyhow::Result<String> {
    let mut t = base.clone();
    t.insert("samples".into(), toml::Value::Integer(samples as i64));
    if let Some(addr) = metrics {
        let m = t
            .entry("monitor")
            .or_insert_with(|| toml::Value::Table(Default::default()));
        let m = m
            .as_table_mut()
            .context("the scenario's `monitor` is not a table")?;
        m.insert("metrics".into(), toml::Value::String(addr.to_string()));
        m.remove("metrics_remote");
    }
    Ok(toml::to_string(&t)?)
}

/// A loopback port free right now.
fn free_port() -> anyhow::Result<SocketAddr> {
    let l = TcpListener::bind((Ipv4Addr::LOCALHOST, 0)).context("no free loopback port")?;
    Ok(l.local_addr()?)
}

/// Wait until the plant of `names` is ready; fails if `run` ends first.
fn wait_ready(names: &StackNames, run: &mut std::process::Child, log: &Path) -> anyhow::Result<()> {
    let t0 = Instant::now();
    let plant = [ServiceId::Ready("plant".into())];
    while !missing_services(names, &plant).is_ok_and(|m| m.is_empty()) {
        if let Some(st) = run.try_wait()? {
            bail!(
                "hil run ended ({st}) before its plant was ready; see {}",
                log.display()
            );
        }
        if t0.elapsed() > READY_LIMIT {
            bail!(
                "the plant of stack `{}` was not ready after {} s; see {}",
                names.stack(),
                READY_LIMIT.as_secs(),
                log.display()
            );
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    Ok(())
}

/// Remove what a run's report does not need (its record and plots).
fn prune(dir: &Path) {
    for f in [
        "samples.bin",
        "trajectory.csv",
        "trajectory.svg",
        "latency.svg",
    ] {
        let _ = std::fs::remove_file(dir.join(f));
    }
}

/// Entry point of `hil bench watch`.
pub fn main(a: WatchArgs) -> anyhow::Result<ExitCode> {
    check(&a)?;
    let exe = hil_bench::self_exe()?;
    let origin = a.scenario.display().to_string();
    let text = std::fs::read_to_string(&a.scenario)
        .with_context(|| format!("--scenario {origin}: cannot read"))?;
    let sc = Scenario::from_toml_str(&text, &origin)?;
    let base: toml::Table = toml::from_str(&text).with_context(|| origin.clone())?;
    let period_s = TimeMode::Scaled(a.time_scale)
        .period_s(sc.ts)
        .expect("a scaled mode has a period");
    let samples = (a.duration.as_secs_f64() / period_s).round().max(1.0) as u64;
    let runs_dir = a.out.join("watch-runs");
    std::fs::create_dir_all(&runs_dir)
        .with_context(|| format!("cannot create {}", runs_dir.display()))?;
    let mut machine = hil_bench::Machine::probe();
    let kinds = order(a.runs);
    println!(
        "hil bench watch: {} runs of {} ticks at {:.3} ms ({} s each), alternating without/with watchers (hil top on a pty, metrics scraped at 1 Hz); load {}",
        kinds.len(),
        samples,
        period_s * 1e3,
        a.duration.as_secs_f64(),
        machine.load_before
    );
    let mut runs = Vec::new();
    for (i, &kind) in kinds.iter().enumerate() {
        let index = i + 1;
        let names = StackNames::new(&format!("bw{}_{index}", std::process::id()))?;
        let tag = format!("{index:02}-{}", kind.as_str());
        let dir = runs_dir.join(&tag);
        let _ = std::fs::remove_dir_all(&dir);
        let metrics = match kind {
            Kind::With => Some(free_port()?),
            Kind::Without => None,
        };
        let sc_path = runs_dir.join(format!("{tag}-scenario.toml"));
        std::fs::write(&sc_path, scenario_text(&base, samples, metrics)?)
            .with_context(|| format!("cannot write {}", sc_path.display()))?;
        let log = runs_dir.join(format!("{tag}.log"));
        let log_file = std::fs::File::create(&log)
            .with_context(|| format!("cannot create {}", log.display()))?;
        let mut run = Command::new(&exe)
            .arg("run")
            .arg(&sc_path)
            .arg("--time-scale")
            .arg(a.time_scale.to_string())
            .arg("--stack")
            .arg(names.stack())
            .arg("--out")
            .arg(&dir)
            .stdin(Stdio::null())
            .stdout(log_file.try_clone()?)
            .stderr(log_file)
            .spawn()
            .context("cannot start hil run")?;
        let label = format!("run {index}/{} {}", kinds.len(), kind.as_str());
        let progress = Progress::start(&names, &dir, samples, sc.ts, &label);
        let watched = wait_ready(&names, &mut run, &log).and_then(|()| match metrics {
            Some(addr) => {
                let mut top = Command::new(&exe);
                top.args(["top", "--stack", names.stack()])
                    .stderr(std::fs::File::create(
                        runs_dir.join(format!("{tag}.top.err")),
                    )?);
                let top =
                    PtyChild::spawn(top, TOP_COLS, TOP_ROWS).context("cannot start hil top")?;
                Ok(Some((top, Scraper::start(addr, Duration::from_secs(1)))))
            }
            None => Ok(None),
        });
        let status = run.wait()?;
        if let Some(p) = progress {
            p.finish();
        }
        let (top, scrapes) = match watched? {
            Some((mut top, scraper)) => {
                let scrapes = scraper.stop();
                let _ = top.type_keys(b"q");
                let st = top.wait_for(QUIT_LIMIT)?;
                let outcome = TopOutcome {
                    exit_code: st.and_then(|s| s.code()),
                    drawn_bytes: top.drawn_bytes(),
                };
                (Some(outcome), Some(scrapes))
            }
            None => (None, None),
        };
        if !status.success() {
            bail!(
                "run {index} ({tag}): hil run exited with {status}; see {}",
                log.display()
            );
        }
        let report_path = dir.join("report.json");
        let report: serde_json::Value = serde_json::from_str(
            &std::fs::read_to_string(&report_path)
                .with_context(|| format!("cannot read {}", report_path.display()))?,
        )
        .with_context(|| report_path.display().to_string())?;
        let figures =
            RunFigures::from_report(&report).with_context(|| report_path.display().to_string())?;
        if !a.keep_runs {
            prune(&dir);
        }
        let r = Run {
            index,
            kind,
            stack: names.stack().into(),
            dir,
            figures,
            top,
            scrapes,
        };
        println!("{}", r.line(kinds.len()));
        runs.push(r);
    }
    machine.load_after = hil_bench::loadavg();
    let of = |k: Kind| -> Vec<RunFigures> {
        runs.iter()
            .filter(|r| r.kind == k)
            .map(|r| r.figures)
            .collect()
    };
    let comparison = compare(&of(Kind::Without), &of(Kind::With));
    print!("{}", table(&comparison));
    let failed: Vec<usize> = runs
        .iter()
        .filter(|r| !r.watchers_ok())
        .map(|r| r.index)
        .collect();
    let report = WatchReport {
        machine,
        command: std::env::args().collect::<Vec<_>>().join(" "),
        scenario: a.scenario.clone(),
        time_scale: a.time_scale,
        period_ms: period_s * 1e3,
        samples_per_run: samples,
        runs,
        comparison,
    };
    let json = a.out.join("watch.json");
    std::fs::write(&json, serde_json::to_string_pretty(&report)?)
        .with_context(|| format!("cannot write {}", json.display()))?;
    println!(
        "load after: {}; wrote {}",
        report.machine.load_after,
        json.display()
    );
    if !failed.is_empty() {
        eprintln!(
            "hil bench watch: the watchers of run(s) {failed:?} did not work (hil top did not draw or quit with 0, or no scrape was answered); see {}",
            runs_dir.display()
        );
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_scenario_gets_its_samples_and_the_endpoint() {
        let base: toml::Table =
            toml::from_str("name = \"demo\"\nsamples = 2000\n[monitor]\nmetrics_remote = true\n")
                .unwrap();
        let addr: SocketAddr = "127.0.0.1:9999".parse().unwrap();
        let with: toml::Table =
            toml::from_str(&scenario_text(&base, 30_000, Some(addr)).unwrap()).unwrap();
        assert_eq!(with["samples"].as_integer(), Some(30_000));
        assert_eq!(with["monitor"]["metrics"].as_str(), Some("127.0.0.1:9999"));
        assert!(with["monitor"].get("metrics_remote").is_none());
        let without: toml::Table =
            toml::from_str(&scenario_text(&base, 30_000, None).unwrap()).unwrap();
        assert!(without["monitor"].get("metrics").is_none());
        assert_eq!(without["name"].as_str(), Some("demo"));
    }

    #[test]
    fn bad_arguments_name_the_flag_and_the_limit() {
        let a = |runs, secs, scale| WatchArgs {
            scenario: "x.toml".into(),
            runs,
            duration: Duration::from_secs(secs),
            time_scale: scale,
            out: "o".into(),
            keep_runs: false,
        };
        assert!(check(&a(3, 30, 300.0)).is_ok());
        let e = check(&a(0, 30, 300.0)).unwrap_err().to_string();
        assert!(e.contains("--runs 0") && e.contains("1 to 50"), "{e}");
        let e = check(&a(3, 0, 300.0)).unwrap_err().to_string();
        assert!(e.contains("--duration") && e.contains("1 s to 1 h"), "{e}");
        let e = check(&a(3, 30, f64::NAN)).unwrap_err().to_string();
        assert!(e.contains("--time-scale NaN"), "{e}");
    }
}
