//! How a stack keeps time, and the flags that choose it.
//!
//! | mode | period | flags | `report.json` `time_mode` |
//! |---|---|---|---|
//! | real time | Ts | (none) | `real-time` |
//! | scaled by N | Ts / N | `--time-scale N` | `scaled` |
//! | lockstep | none: tick k+1 as soon as command k arrived | `--lockstep` | `lockstep` |
//!
//! [`TimeModeArgs`] is the pair of flags every binary that takes a time mode flattens into
//! its arguments (`hil run`, `hil identify --live`, `hil-plant`, `hil-monitor`), with the
//! one check of a time scale ([`check_time_scale`]: finite and > 0); [`TimeMode::flags`] gives
//! them back for a child process. As serde data a mode is the launch file's `[time]` table:
//! `{ mode = "realtime" | "scaled" | "lockstep", scale = N }` (`scale` for `scaled` only).

use serde::{Deserialize, Serialize};

use crate::ConfigError;
use crate::clock::NS_PER_S;

/// What a time scale must be, as every message about one says it.
pub const TIME_SCALE_LIMIT: &str = "the time scale must be a finite number > 0";

/// How the stack keeps time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "TimeTable", into = "TimeTable")]
pub enum TimeMode {
    /// Ticks every Ts seconds of wall-clock time.
    Realtime,
    /// Ticks every Ts / scale seconds (scale finite and > 0).
    Scaled(f64),
    /// No clock: the plant ticks as soon as the command of the previous tick arrived.
    Lockstep,
}

impl TimeMode {
    /// A scaled mode from a file or the command line: `scale` checked by
    /// [`check_time_scale`], the error naming `origin`, `field` and the value.
    pub fn scaled(scale: f64, origin: &str, field: &str) -> Result<Self, ConfigError> {
        check_time_scale(field, scale)
            .map(TimeMode::Scaled)
            .map_err(|e| ConfigError::invalid(origin, field, e.value, TIME_SCALE_LIMIT))
    }

    /// The name `report.json` gives the mode: `real-time`, `scaled` or `lockstep`.
    pub fn name(&self) -> &'static str {
        match self {
            TimeMode::Realtime => "real-time",
            TimeMode::Scaled(_) => "scaled",
            TimeMode::Lockstep => "lockstep",
        }
    }

    /// The mode back from its [`name`](Self::name) and [`time_scale`](Self::time_scale), as
    /// `report.json` holds them (`None` for an unknown name or a scaled mode without a scale).
    pub fn from_name(name: &str, time_scale: Option<f64>) -> Option<Self> {
        match (name, time_scale) {
            ("real-time", _) => Some(TimeMode::Realtime),
            ("scaled", Some(s)) => Some(TimeMode::Scaled(s)),
            ("lockstep", _) => Some(TimeMode::Lockstep),
            _ => None,
        }
    }

    /// For people, with the wall-clock period of a scenario sampled every `ts_s` seconds:
    /// `real time (0.3 s period)`, `scaled ×300 (1 ms period)`, `lockstep`.
    pub fn label(&self, ts_s: f64) -> String {
        let period = || self.period_ns(ts_s).map(period_text).unwrap_or_default();
        match self {
            TimeMode::Realtime => format!("real time ({} period)", period()),
            TimeMode::Scaled(n) => format!("scaled ×{n} ({} period)", period()),
            TimeMode::Lockstep => "lockstep".into(),
        }
    }

    /// The speed-up factor: 1 in real time, none in lockstep.
    pub fn time_scale(&self) -> Option<f64> {
        match *self {
            TimeMode::Realtime => Some(1.0),
            TimeMode::Scaled(n) => Some(n),
            TimeMode::Lockstep => None,
        }
    }

    /// The wall-clock period of a scenario sampled every `ts_s` seconds, ns: Ts / scale
    /// rounded to the nearest ns (`time_scale = 300` turns 0.3 s into 1 ms; `None` in
    /// lockstep). The one place a wall-clock period is derived: the plant's schedule, the
    /// monitor's waits, `hil run`'s floor and `report.json` all take it from here.
    pub fn period_ns(&self, ts_s: f64) -> Option<u64> {
        self.time_scale()
            .map(|s| (ts_s * NS_PER_S as f64 / s).round() as u64)
    }

    /// [`period_ns`](Self::period_ns) in seconds (`None` in lockstep).
    pub fn period_s(&self, ts_s: f64) -> Option<f64> {
        self.period_ns(ts_s).map(|ns| ns as f64 / NS_PER_S as f64)
    }

    /// The command-line flags that select this mode in a child process (monitor, plant).
    pub fn flags(&self) -> Vec<String> {
        match *self {
            TimeMode::Realtime => vec![],
            TimeMode::Scaled(n) => vec!["--time-scale".into(), n.to_string()],
            TimeMode::Lockstep => vec!["--lockstep".into()],
        }
    }
}

/// A time scale that cannot work: the flag (or field), the value, and [`TIME_SCALE_LIMIT`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{flag} {value}: {limit}", limit = TIME_SCALE_LIMIT)]
pub struct TimeScaleError {
    /// The flag or field that gave it, e.g. `--time-scale`.
    pub flag: String,
    /// The value as given.
    pub value: String,
}

/// The one check of a time scale: finite and > 0.
pub fn check_time_scale(flag: &str, scale: f64) -> Result<f64, TimeScaleError> {
    if scale.is_finite() && scale > 0.0 {
        Ok(scale)
    } else {
        Err(TimeScaleError {
            flag: flag.into(),
            value: scale.to_string(),
        })
    }
}

/// `--time-scale N` as clap parses it (clap's message then names the flag and the value);
/// for a binary whose `--time-scale` is not a [`TimeModeArgs`] (e.g. `hil soak`'s).
pub fn parse_time_scale(s: &str) -> Result<f64, String> {
    let v: f64 = s
        .trim()
        .parse()
        .map_err(|_| format!("not a number; {TIME_SCALE_LIMIT}"))?;
    check_time_scale("--time-scale", v).map_err(|_| TIME_SCALE_LIMIT.to_string())
}

/// The time-mode flags, flattened into the arguments of every binary that takes them.
#[derive(Debug, Clone, Copy, Default, PartialEq, clap::Args)]
pub struct TimeModeArgs {
    /// Run N times faster than real time: the period is Ts / N (300 gives 1 ms at Ts = 0.3 s).
    #[arg(
        long,
        value_name = "N",
        conflicts_with = "lockstep",
        allow_negative_numbers = true,
        value_parser = parse_time_scale
    )]
    pub time_scale: Option<f64>,
    /// No clock: the plant ticks as soon as the command of the previous tick arrived.
    #[arg(long)]
    pub lockstep: bool,
}

impl TimeModeArgs {
    /// The mode the flags choose, if they choose one (`None`: neither flag was given, e.g.
    /// keep a launch file's). A scale set in code rather than parsed is checked here too.
    pub fn chosen(&self) -> Result<Option<TimeMode>, TimeScaleError> {
        if self.lockstep {
            return Ok(Some(TimeMode::Lockstep));
        }
        self.time_scale
            .map(|s| check_time_scale("--time-scale", s).map(TimeMode::Scaled))
            .transpose()
    }

    /// The mode the flags choose; real time without either flag.
    pub fn time_mode(&self) -> Result<TimeMode, TimeScaleError> {
        Ok(self.chosen()?.unwrap_or(TimeMode::Realtime))
    }

    /// The flags of `mode`, as they would be parsed.
    pub fn of(mode: TimeMode) -> Self {
        match mode {
            TimeMode::Realtime => Self::default(),
            TimeMode::Scaled(n) => Self {
                time_scale: Some(n),
                lockstep: false,
            },
            TimeMode::Lockstep => Self {
                time_scale: None,
                lockstep: true,
            },
        }
    }
}

/// `1 ms`, `0.3 s`, `333.333 µs`: a period in the unit that reads best.
fn period_text(ns: u64) -> String {
    let (value, unit) = match ns {
        100_000_000.. => (ns as f64 / 1e9, "s"),
        1_000_000.. => (ns as f64 / 1e6, "ms"),
        1_000.. => (ns as f64 / 1e3, "µs"),
        _ => (ns as f64, "ns"),
    };
    format!("{value} {unit}")
}

/// The launch file's `[time]` table: the serde form of a [`TimeMode`].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub(crate) struct TimeTable {
    /// `realtime`, `scaled` or `lockstep`.
    pub(crate) mode: String,
    /// The time scale of `scaled`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub(crate) scale: Option<f64>,
}

impl From<TimeMode> for TimeTable {
    fn from(m: TimeMode) -> Self {
        let (mode, scale) = match m {
            TimeMode::Realtime => ("realtime", None),
            TimeMode::Scaled(n) => ("scaled", Some(n)),
            TimeMode::Lockstep => ("lockstep", None),
        };
        Self {
            mode: mode.into(),
            scale,
        }
    }
}

impl TryFrom<TimeTable> for TimeMode {
    type Error = String;

    fn try_from(t: TimeTable) -> Result<Self, String> {
        match (t.mode.as_str(), t.scale) {
            // `real-time` is how `report.json` spells it.
            ("realtime" | "real-time", None) => Ok(TimeMode::Realtime),
            ("lockstep", None) => Ok(TimeMode::Lockstep),
            ("scaled", Some(s)) => check_time_scale("scale", s)
                .map(TimeMode::Scaled)
                .map_err(|e| e.to_string()),
            ("scaled", None) => Err("mode \"scaled\" needs a scale, e.g. 300".into()),
            ("realtime" | "real-time" | "lockstep", Some(s)) => {
                Err(format!("scale {s}: only mode \"scaled\" takes a scale"))
            }
            (other, _) => Err(format!(
                "mode {other:?}: expected \"realtime\", \"scaled\" or \"lockstep\""
            )),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Debug, Parser)]
    struct Cli {
        #[command(flatten)]
        time: TimeModeArgs,
    }

    fn parse(args: &[&str]) -> Result<TimeModeArgs, clap::Error> {
        Cli::try_parse_from(std::iter::once("x").chain(args.iter().copied())).map(|c| c.time)
    }

    #[test]
    fn flags_choose_the_mode() {
        assert_eq!(parse(&[]).unwrap().chosen().unwrap(), None);
        assert_eq!(parse(&[]).unwrap().time_mode().unwrap(), TimeMode::Realtime);
        assert_eq!(
            parse(&["--time-scale", "300"])
                .unwrap()
                .time_mode()
                .unwrap(),
            TimeMode::Scaled(300.0)
        );
        assert_eq!(
            parse(&["--lockstep"]).unwrap().time_mode().unwrap(),
            TimeMode::Lockstep
        );
        assert!(parse(&["--lockstep", "--time-scale", "2"]).is_err());
        for mode in [
            TimeMode::Realtime,
            TimeMode::Scaled(2.5),
            TimeMode::Lockstep,
        ] {
            let flags = mode.flags();
            let back = parse(&flags.iter().map(String::as_str).collect::<Vec<_>>()).unwrap();
            assert_eq!(back, TimeModeArgs::of(mode));
            assert_eq!(back.time_mode().unwrap(), mode);
        }
    }

    #[test]
    fn a_bad_scale_is_refused_naming_the_flag_the_value_and_the_limit() {
        for bad in ["0", "-3", "inf", "NaN", "fast"] {
            let e = parse(&["--time-scale", bad]).unwrap_err().to_string();
            assert!(
                e.contains("--time-scale") && e.contains(bad) && e.contains(TIME_SCALE_LIMIT),
                "{e}"
            );
        }
        let set_in_code = TimeModeArgs {
            time_scale: Some(0.0),
            lockstep: false,
        };
        assert_eq!(
            set_in_code.time_mode().unwrap_err().to_string(),
            "--time-scale 0: the time scale must be a finite number > 0"
        );
        let e = TimeMode::scaled(-1.0, "l.toml", "time.scale").unwrap_err();
        assert_eq!(
            e.to_string(),
            "l.toml: field `time.scale` = -1: the time scale must be a finite number > 0"
        );
        assert_eq!(
            TimeMode::scaled(300.0, "l.toml", "time.scale").unwrap(),
            TimeMode::Scaled(300.0)
        );
    }

    #[test]
    fn names_labels_and_periods() {
        let ts = 0.3;
        assert_eq!(TimeMode::Realtime.label(ts), "real time (0.3 s period)");
        assert_eq!(
            TimeMode::Scaled(300.0).label(ts),
            "scaled ×300 (1 ms period)"
        );
        assert_eq!(
            TimeMode::Scaled(30.0).label(ts),
            "scaled ×30 (10 ms period)"
        );
        assert_eq!(
            TimeMode::Scaled(0.5).label(ts),
            "scaled ×0.5 (0.6 s period)"
        );
        assert_eq!(
            TimeMode::Scaled(900.0).label(ts),
            "scaled ×900 (333.333 µs period)"
        );
        assert_eq!(TimeMode::Lockstep.label(ts), "lockstep");
        for (m, name, scale) in [
            (TimeMode::Realtime, "real-time", Some(1.0)),
            (TimeMode::Scaled(300.0), "scaled", Some(300.0)),
            (TimeMode::Lockstep, "lockstep", None),
        ] {
            assert_eq!((m.name(), m.time_scale()), (name, scale));
            assert_eq!(TimeMode::from_name(name, scale), Some(m));
        }
        assert_eq!(TimeMode::from_name("warp", Some(2.0)), None);
        assert_eq!(TimeMode::Scaled(300.0).period_s(0.3), Some(0.3 / 300.0));
        assert_eq!(TimeMode::Lockstep.period_s(0.3), None);
        assert_eq!(TimeMode::Realtime.period_ns(0.3), Some(300_000_000));
        assert_eq!(TimeMode::Scaled(300.0).period_ns(0.3), Some(1_000_000));
        assert_eq!(TimeMode::Lockstep.period_ns(0.3), None);
        // Rounded to the nearest ns, not truncated: 0.3 s / 7 = 42 857 142.86 ns.
        assert_eq!(TimeMode::Scaled(7.0).period_ns(0.3), Some(42_857_143));
        assert_eq!(TimeMode::Scaled(3.0).period_s(0.3), Some(0.1));
        assert_eq!(
            TimeMode::Scaled(300.0).flags(),
            ["--time-scale".to_string(), "300".into()]
        );
        assert!(TimeMode::Realtime.flags().is_empty());
    }

    #[test]
    fn serde_is_the_launch_files_time_table() {
        #[derive(Debug, PartialEq, Serialize, Deserialize)]
        struct File {
            time: TimeMode,
        }
        for (m, text) in [
            (TimeMode::Realtime, "[time]\nmode = \"realtime\"\n"),
            (
                TimeMode::Scaled(300.0),
                "[time]\nmode = \"scaled\"\nscale = 300.0\n",
            ),
            (TimeMode::Lockstep, "[time]\nmode = \"lockstep\"\n"),
        ] {
            assert_eq!(toml::to_string(&File { time: m }).unwrap(), text);
            assert_eq!(toml::from_str::<File>(text).unwrap().time, m);
        }
        let json: TimeMode = serde_json::from_str(r#"{"mode": "real-time"}"#).unwrap();
        assert_eq!(json, TimeMode::Realtime);
        for (bad, needle) in [
            ("[time]\nmode = \"scaled\"\n", "needs a scale"),
            ("[time]\nmode = \"scaled\"\nscale = 0\n", "scale 0"),
            ("[time]\nmode = \"lockstep\"\nscale = 2\n", "only mode"),
            ("[time]\nmode = \"warp\"\n", "warp"),
        ] {
            let e = toml::from_str::<File>(bad).unwrap_err().to_string();
            assert!(e.contains(needle), "{e}");
        }
    }
}
