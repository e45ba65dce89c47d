//! The command-line flags of the real-time settings, shared by every process binary (and
//! `hil run` / `hil soak`, which pass them on).

use std::sync::Mutex;

use super::apply::{RtObtained, apply};
use super::settings::{
    CpuCheck, RtError, RtLayer, RtPolicy, RtSettings, RtTable, check_priority, check_timer_slack,
    resolve_layers,
};
use crate::samples::Stats;

/// `--rt fifo:50 | rr:10 | other`, `--cpus 0,1`, `--lock-memory`, `--timer-slack-ns N`,
/// `--rt-required`: flatten into a binary's arguments with `#[command(flatten)]`.
#[derive(Debug, Clone, Default, PartialEq, Eq, clap::Args)]
pub struct RtArgs {
    /// Scheduling policy: fifo:N or rr:N (real-time, priority N = 1..99), or other.
    #[arg(long = "rt", value_name = "POLICY[:PRIORITY]", value_parser = parse_rt_flag)]
    pub rt: Option<RtFlag>,
    /// Run on these CPUs only (comma-separated CPU numbers).
    #[arg(long, value_name = "CPU,..", value_delimiter = ',')]
    pub cpus: Option<Vec<usize>>,
    /// Lock all memory (mlockall) and pre-fault the stack.
    #[arg(long)]
    pub lock_memory: bool,
    /// Timer slack, ns (PR_SET_TIMERSLACK; 1..=1000000000).
    #[arg(long, value_name = "NS", value_parser = parse_timer_slack)]
    pub timer_slack_ns: Option<u64>,
    /// Refuse to start (exit code 2) when a real-time setting cannot be obtained.
    #[arg(long)]
    pub rt_required: bool,
}

/// The value of `--rt`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RtFlag {
    /// Policy.
    pub policy: RtPolicy,
    /// Priority (real-time policies only).
    pub priority: Option<u8>,
}

/// `fifo:50`, `rr:10` or `other`.
pub fn parse_rt_flag(s: &str) -> Result<RtFlag, String> {
    let (name, prio) = match s.split_once(':') {
        Some((n, p)) => (n, Some(p)),
        None => (s, None),
    };
    let policy: RtPolicy = name
        .parse()
        .map_err(|e| format!("`{name}`: {e} (e.g. fifo:50, rr:10, other)"))?;
    let priority = match (policy, prio) {
        (RtPolicy::Other, None) => None,
        (RtPolicy::Other, Some(_)) => {
            return Err("policy other takes no priority (fifo and rr take 1..=99)".into());
        }
        (p, None) => return Err(format!("policy {p} needs a priority, e.g. {p}:50")),
        (_, Some(n)) => {
            let n: i64 = n
                .trim()
                .parse()
                .map_err(|_| format!("priority `{n}` is not a number"))?;
            Some(check_priority("--rt", n).map_err(|e| limit_of(&e))?)
        }
    };
    Ok(RtFlag { policy, priority })
}

fn parse_timer_slack(s: &str) -> Result<u64, String> {
    let n: i64 = s
        .trim()
        .parse()
        .map_err(|_| format!("`{s}` is not a number of ns"))?;
    check_timer_slack("--timer-slack-ns", n).map_err(|e| limit_of(&e))
}

fn limit_of(e: &RtError) -> String {
    e.parts()
        .map_or_else(|| e.to_string(), |(_, _, l)| l.into())
}

/// What this process obtained at its start ([`RtArgs::apply`]).
static OBTAINED: Mutex<Option<RtObtained>> = Mutex::new(None);

/// What this process obtained at its start, if it applied its settings.
pub fn obtained() -> Option<RtObtained> {
    OBTAINED.lock().ok().and_then(|o| o.clone())
}

/// A stats sample with only its `rt_*` fields filled, from what this process obtained (all
/// zero before [`RtArgs::apply`]): `Stats { .., ..rt::stats_base() }`.
pub fn stats_base() -> Stats {
    let mut s = Stats::default();
    if let Ok(o) = OBTAINED.lock()
        && let Some(o) = o.as_ref()
    {
        o.write_stats(&mut s);
    }
    s
}

impl RtArgs {
    /// These flags as one settings layer.
    pub fn to_table(&self) -> RtTable {
        RtTable {
            policy: self.rt.map(|f| f.policy.as_str().to_string()),
            priority: self.rt.and_then(|f| f.priority).map(i64::from),
            cpus: self
                .cpus
                .as_ref()
                .map(|c| c.iter().map(|&n| n as i64).collect()),
            lock_memory: self.lock_memory.then_some(true),
            timer_slack_ns: self.timer_slack_ns.map(|n| n as i64),
            required: self.rt_required.then_some(true),
        }
    }

    /// The settings these flags give (values checked; CPUs against the host).
    pub fn settings(&self) -> Result<RtSettings, RtError> {
        resolve_layers(&[RtLayer::flags(&self.to_table())], CpuCheck::Host)
    }

    /// At the start of a process, before its loop (and before it starts threads): apply
    /// the settings to the calling thread, print each warning to stderr
    /// (`<process>: warning: ...`) and what was obtained to stdout (`<process>: rt: ...`),
    /// and keep the result for [`obtained`] and [`stats_base`].
    ///
    /// Fails (the process should exit with code 2) on a refused value, or when
    /// `--rt-required` is set and a setting could not be obtained.
    pub fn apply(&self, process: &str, loop_process: bool) -> Result<RtObtained, RtError> {
        let s = self.settings()?;
        let o = apply(&s, loop_process)?;
        for w in &o.warnings {
            eprintln!("{process}: warning: {w}");
        }
        println!("{process}: rt: {o}");
        if let Ok(mut slot) = OBTAINED.lock() {
            *slot = Some(o.clone());
        }
        Ok(o)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        rt: RtArgs,
    }

    fn parse(args: &[&str]) -> Result<RtArgs, clap::Error> {
        Cli::try_parse_from(std::iter::once("p").chain(args.iter().copied())).map(|c| c.rt)
    }

    #[test]
    fn flags_give_settings() {
        let a = parse(&[
            "--rt",
            "fifo:50",
            "--cpus",
            "0",
            "--lock-memory",
            "--timer-slack-ns",
            "1000",
            "--rt-required",
        ])
        .unwrap();
        let s = a.settings().unwrap();
        assert_eq!(
            s,
            RtSettings {
                policy: RtPolicy::Fifo,
                priority: Some(50),
                cpus: Some(vec![0]),
                lock_memory: true,
                timer_slack_ns: Some(1000),
                required: true,
            }
        );
        // And back: the launcher passes to_args() to the process.
        let back = parse(&s.to_args().iter().map(String::as_str).collect::<Vec<_>>()).unwrap();
        assert_eq!(back, a);
        assert_eq!(
            parse(&[]).unwrap().settings().unwrap(),
            RtSettings::default()
        );
        let rr = parse(&["--rt", "rr:10"]).unwrap().settings().unwrap();
        assert_eq!((rr.policy, rr.priority), (RtPolicy::Rr, Some(10)));
        let other = parse(&["--rt", "other"]).unwrap().settings().unwrap();
        assert_eq!((other.policy, other.priority), (RtPolicy::Other, None));
    }

    #[test]
    fn bad_flags_are_refused_by_the_parser() {
        for (args, needle) in [
            (&["--rt", "fifo:0"][..], "1..=99"),
            (&["--rt", "fifo:100"][..], "1..=99"),
            (&["--rt", "other:5"][..], "takes no priority"),
            (&["--rt", "fifo"][..], "needs a priority"),
            (&["--rt", "deadline:5"][..], "unknown policy"),
            (&["--rt", "fifo:x"][..], "not a number"),
            (&["--timer-slack-ns", "0"][..], "1..=1000000000"),
            (&["--cpus", "a"][..], "invalid value"),
        ] {
            let e = parse(args).unwrap_err().to_string();
            assert!(e.contains(needle), "{args:?}: {e}");
        }
        // A CPU that does not exist passes the parser and is refused with its flag named.
        let e = parse(&["--cpus", "4096"]).unwrap().settings().unwrap_err();
        assert!(
            e.to_string().contains("`--cpus` = [4096]") && e.to_string().contains("CPU 4096"),
            "{e}"
        );
    }

    #[test]
    fn stats_carry_nothing_before_apply() {
        // Other tests of this binary may have applied; the shape is what matters here.
        let s = stats_base();
        assert_eq!(s.seq, 0);
        assert_eq!(s.source, 0);
    }
}
