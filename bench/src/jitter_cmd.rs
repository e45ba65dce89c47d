//! `hil bench jitter`: the host's own timer floor, measured by [`crate::jitter::measure`].
//!
//! ```text
//! hil bench jitter [--period-us 1000] [--duration 10s] [--sleepers 1] [--json] [--rt fifo:50] [--cpus 1] [--lock-memory]
//! ```
//!
//! Ticks every `--period-us` µs for `--duration` (`500ms`, `10s`, `2m`, ...) on the calling
//! thread and prints the wake-up lateness (p50, p90, p99, p99.9, max, mean in µs, the count
//! and the overruns) and the CPU time one wake-up took, or with `--json` one JSON object ([`crate::jitter::JitterReport`]).
//! Bad input exits with code 2 and a message naming the flag, the value and the limit.

use std::process::ExitCode;
use std::time::Duration;

use hil_common::clock::NS_PER_S;
use hil_common::duration::parse_duration;

use crate::jitter::{JitterConfig, JitterConfigError, JitterReport, measure};

/// Arguments of `hil bench jitter`.
#[derive(Debug, clap::Args)]
pub struct JitterArgs {
    /// Tick period, µs (1 to 10,000,000, i.e. at most 10 s).
    #[arg(long, default_value_t = 1_000, allow_negative_numbers = true)]
    pub period_us: u64,
    /// How long to tick (e.g. 500ms, 10s, 2m); the count is duration / period.
    #[arg(long, default_value = "10s", value_parser = parse_duration, allow_hyphen_values = true)]
    pub duration: Duration,
    /// Print one JSON object instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Threads ticking at once (1 to 4,096), as the loops of many stacks do: the lateness
    /// is the first thread's, `cpu_per_wake_us` the mean over all (a busier host wakes a
    /// thread for less CPU than an idle one).
    #[arg(long, default_value_t = 1)]
    pub sleepers: u32,
    /// Real-time settings of the measuring process, as the plant's (`--rt fifo:50`,
    /// `--cpus 1`, `--lock-memory`, ...), so that the floor is measured the way the loop
    /// runs.
    #[command(flatten)]
    pub rt: hil_common::rt::RtArgs,
}

/// Most `--sleepers`.
pub const MAX_SLEEPERS: u32 = 4_096;

/// The measurement `args` ask for, or why they are refused (naming flag, value and limit).
pub fn config(args: &JitterArgs) -> Result<JitterConfig, String> {
    if !(1..=MAX_SLEEPERS).contains(&args.sleepers) {
        return Err(format!(
            "--sleepers {}: must be 1 to {MAX_SLEEPERS}",
            args.sleepers
        ));
    }
    let period = Duration::from_micros(args.period_us);
    let max_period_us = JitterConfig::MAX_PERIOD_NS / 1_000;
    JitterConfig::new(period, args.duration).map_err(|e| match e {
        JitterConfigError::PeriodZero => {
            "--period-us 0: the period must be at least 1 µs".to_string()
        }
        JitterConfigError::PeriodTooLong { .. } => format!(
            "--period-us {}: above the limit of {max_period_us} µs (10 s)",
            args.period_us
        ),
        JitterConfigError::DurationTooLong { .. } => format!(
            "--duration {:?}: above the limit of {} s",
            args.duration,
            JitterConfig::MAX_DURATION_NS / NS_PER_S
        ),
        JitterConfigError::DurationShorterThanPeriod { .. } => format!(
            "--duration {:?}: shorter than one period; at least --period-us {} ({:?})",
            args.duration, args.period_us, period
        ),
    })
}

/// Entry point of `hil bench jitter`.
pub fn main(args: JitterArgs) -> anyhow::Result<ExitCode> {
    let cfg = config(&args).map_err(anyhow::Error::msg)?;
    if !args.json {
        println!(
            "hil bench jitter: {} ticks of {} µs ({:.3} s), clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)",
            cfg.ticks(),
            args.period_us,
            cfg.span_ns() as f64 / NS_PER_S as f64
        );
    }
    // `measure` ticks on this thread: the real-time settings apply to it first, as a loop
    // process applies them before its loop (a shortfall is one warning line on stderr).
    // With --json, stdout holds the JSON object alone: the settings obtained go to stderr.
    let rt = hil_common::rt::apply(&args.rt.settings()?, true)?;
    for w in &rt.warnings {
        eprintln!("hil bench jitter: warning: {w}");
    }
    if args.json {
        eprintln!("hil bench jitter: rt: {rt}");
    } else {
        println!("hil bench jitter: rt: {rt}");
    }
    let others = (1..args.sleepers)
        .map(|i| {
            std::thread::Builder::new()
                .spawn(move || measure(&cfg).cpu_per_wake_us)
                .map_err(|e| {
                    anyhow::anyhow!("--sleepers {}: cannot start thread {i}: {e}", args.sleepers)
                })
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    let mut report = measure(&cfg);
    if !others.is_empty() {
        let mut sum = report.cpu_per_wake_us;
        for t in others {
            sum += t
                .join()
                .map_err(|_| anyhow::anyhow!("a sleeper thread panicked"))?;
        }
        report.cpu_per_wake_us = sum / f64::from(args.sleepers);
    }
    if args.json {
        println!("{}", serde_json::to_string(&report)?);
    } else {
        print!("{}", table(&report));
    }
    Ok(ExitCode::SUCCESS)
}

/// The human-readable result: lateness percentiles in µs, count and overruns.
fn table(r: &JitterReport) -> String {
    let mut s = format!("wake-up lateness, µs ({} wake-ups):\n", r.count);
    s += &format!(
        "{:>10} {:>10} {:>10} {:>10} {:>10} {:>10}\n",
        "p50", "p90", "p99", "p99.9", "max", "mean"
    );
    s += &format!(
        "{:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>10.1} {:>10.1}\n",
        r.p50_us, r.p90_us, r.p99_us, r.p999_us, r.max_us, r.mean_us
    );
    s += &format!("overruns (later than one period): {}\n", r.overruns);
    s += &format!("CPU per wake-up: {:.1} µs\n", r.cpu_per_wake_us);
    s += &format!(
        "timer slack of the thread: {} µs\n",
        r.timer_slack_ns as f64 / 1e3
    );
    if r.saturated > 0 {
        s += &format!(
            "later than 60 s (counted as 60 s in the percentiles): {}\n",
            r.saturated
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        args: JitterArgs,
    }

    fn parse(argv: &[&str]) -> Result<JitterArgs, String> {
        Cli::try_parse_from(std::iter::once("jitter").chain(argv.iter().copied()))
            .map(|c| c.args)
            .map_err(|e| e.to_string())
    }

    fn refused(argv: &[&str]) -> String {
        match parse(argv) {
            Ok(a) => config(&a).expect_err(&format!("{argv:?} accepted")),
            Err(e) => e,
        }
    }

    #[test]
    fn defaults_are_1_ms_for_10_s() {
        let c = config(&parse(&[]).unwrap()).unwrap();
        assert_eq!((c.period_ns(), c.ticks()), (1_000_000, 10_000));
        let a = parse(&["--period-us", "1000", "--duration", "300ms", "--json"]).unwrap();
        assert!(a.json);
        assert_eq!(config(&a).unwrap().ticks(), 300);
        let a = parse(&["--period-us", "10000000", "--duration", "2m"]).unwrap();
        assert_eq!(config(&a).unwrap().ticks(), 12);
    }

    #[test]
    fn a_zero_period_is_refused() {
        let e = refused(&["--period-us", "0"]);
        assert!(
            e.contains("--period-us 0") && e.contains("at least 1 µs"),
            "{e}"
        );
    }

    #[test]
    fn a_period_above_10_s_is_refused() {
        for p in ["10000001", "18446744073709551615"] {
            let e = refused(&["--period-us", p]);
            assert!(
                e.contains(&format!("--period-us {p}")) && e.contains("10000000 µs"),
                "{e}"
            );
        }
    }

    #[test]
    fn sleepers_out_of_range_are_refused_with_the_limit() {
        for n in ["0", "4097"] {
            let e = refused(&["--sleepers", n]);
            assert!(
                e.contains(&format!("--sleepers {n}")) && e.contains("4096"),
                "{e}"
            );
        }
        assert!(config(&parse(&["--sleepers", "4096"]).unwrap()).is_ok());
    }

    #[test]
    fn a_duration_shorter_than_one_period_is_refused() {
        let e = refused(&["--period-us", "1000", "--duration", "0.5ms"]);
        assert!(
            e.contains("--duration 500µs") && e.contains("--period-us 1000") && e.contains("1ms"),
            "{e}"
        );
    }

    #[test]
    fn overflowing_durations_are_refused_with_the_limit() {
        // Beyond the u64 ns of the clock: refused by the parser.
        let e = refused(&["--duration", "1e30s"]);
        assert!(
            e.contains("--duration") && e.contains("1e30s") && e.contains("18446744073 s"),
            "{e}"
        );
        // Within it, beyond t_0 + duration fitting the clock: refused by the config.
        let e = refused(&["--duration", "1e10s"]);
        assert!(
            e.contains("--duration 10000000000s") && e.contains("9223372036 s"),
            "{e}"
        );
    }

    #[test]
    fn malformed_values_are_refused_naming_the_flag() {
        for (flag, v) in [
            ("--duration", "10x"),
            ("--duration", "-1s"),
            ("--period-us", "-5"),
            ("--period-us", "1.5"),
        ] {
            let e = refused(&[flag, v]);
            assert!(e.contains(flag) && e.contains(v), "{e}");
        }
    }

    #[test]
    fn the_table_names_every_figure() {
        let cfg = JitterConfig::new(Duration::from_millis(1), Duration::from_secs(1)).unwrap();
        let mut h = hil_common::histogram::LatencyHistogram::default();
        h.record(12_345);
        let t = table(&JitterReport::from_histogram(&cfg, &h, 0, 50_000, 0));
        for w in [
            "p50",
            "p90",
            "p99",
            "p99.9",
            "max",
            "mean",
            "12.3",
            "1 wake-ups",
            "overruns",
            "slack",
        ] {
            assert!(t.contains(w), "{w} missing:\n{t}");
        }
    }
}
