//! The figures of `hil bench loop`: a table on stdout, `loop.json` and `loop.csv`.
//!
//! Every latency is a round trip in µs; each ratio is a mode's percentile divided by the
//! same percentile of the reference mode (`iox-stack`, the stack's default path) in the
//! same phase.

use std::path::Path;

use anyhow::Context;
use hil_common::histogram::{Summary, Unit};
use serde::Serialize;

use crate::machine::Machine;
use crate::mode::Mode;
use crate::ping::{Measured, Phase};

/// One phase of one mode.
#[derive(Debug, Clone, Serialize)]
pub struct PhaseRow {
    /// `back-to-back` or `periodic`.
    pub phase: &'static str,
    /// Round trip, µs.
    pub rtt_us: Summary,
    /// p50 / p50 of `iox-stack` in this phase (`null` without the reference).
    pub ratio_p50: Option<f64>,
    /// p90 ratio.
    pub ratio_p90: Option<f64>,
    /// p99 ratio.
    pub ratio_p99: Option<f64>,
    /// p99.9 ratio.
    pub ratio_p999: Option<f64>,
    /// max ratio.
    pub ratio_max: Option<f64>,
    /// CPU time of the ping (plant) thread per round trip, µs.
    pub ping_cpu_us_per_rtt: f64,
    /// Wall time of the phase, s.
    pub wall_s: f64,
}

/// One mode.
#[derive(Debug, Clone, Serialize)]
pub struct ModeRow {
    /// Command-line name.
    pub mode: Mode,
    /// What it is.
    pub description: &'static str,
    /// The pong ran `Controller::step` (false: echo).
    pub controller: bool,
    /// Both sides poll.
    pub spins: bool,
    /// CPU time of the pong (controller) process per round trip, µs (all phases).
    pub pong_cpu_us_per_rtt: f64,
    /// The phases.
    pub phases: Vec<PhaseRow>,
}

/// The whole run.
#[derive(Debug, Clone, Serialize)]
pub struct LoopReport {
    /// Host.
    pub machine: Machine,
    /// The command line that produced it.
    pub command: String,
    /// Prefix of the run's stack names (`<run_id>_<mode>`), all removed after the run.
    pub run_id: String,
    /// Unrecorded warm-up round trips.
    pub warmup: u64,
    /// Where ping and pong ran (set by the caller; `free` from [`LoopReport::new`]).
    pub placement: crate::ping::Placement,
    /// Rounds the modes ran in turn (set by the caller; 1 from [`LoopReport::new`]).
    pub rounds: u64,
    /// Back-to-back round trips (all rounds).
    pub back_to_back: u64,
    /// Periodic round trips.
    pub periodic: u64,
    /// Period of the periodic phase, µs.
    pub period_us: f64,
    /// The modes.
    pub modes: Vec<ModeRow>,
    /// `iox-stack` / `iox-bare` at p50 and p99 per phase: the stack's own overhead.
    pub stack_overhead: Vec<Overhead>,
}

/// The stack's overhead over the bare iceoryx2 ping-pong in one phase.
#[derive(Debug, Clone, Serialize)]
pub struct Overhead {
    /// Phase.
    pub phase: &'static str,
    /// p50(iox-stack) / p50(iox-bare).
    pub p50_ratio: f64,
    /// p99(iox-stack) / p99(iox-bare).
    pub p99_ratio: f64,
}

const PHASES: [&str; 2] = ["back-to-back", "periodic"];

fn ratio(a: f64, b: f64) -> Option<f64> {
    (b > 0.0).then(|| a / b)
}

impl LoopReport {
    /// Build the rows from the measurements (in `Mode::ALL` order or the order given).
    pub fn new(
        machine: Machine,
        command: String,
        run_id: String,
        plan: &crate::ping::Plan,
        results: &[(Mode, Measured)],
    ) -> Self {
        let summary = |p: &Phase| p.rtt.summary(Unit::Us);
        let phase_of = |m: &Measured, i: usize| -> Phase {
            if i == 0 {
                m.back_to_back.clone()
            } else {
                m.periodic.clone()
            }
        };
        let reference = results.iter().find(|(m, _)| *m == Mode::IoxStack);
        let bare = results.iter().find(|(m, _)| *m == Mode::IoxBare);
        let modes = results
            .iter()
            .map(|(mode, m)| {
                let phases = PHASES
                    .iter()
                    .enumerate()
                    .map(|(i, name)| {
                        let p = phase_of(m, i);
                        let s = summary(&p);
                        let r = reference.map(|(_, r)| summary(&phase_of(r, i)));
                        let rat = |f: fn(&Summary) -> f64| r.and_then(|r| ratio(f(&s), f(&r)));
                        PhaseRow {
                            phase: name,
                            rtt_us: s,
                            ratio_p50: rat(|s| s.p50),
                            ratio_p90: rat(|s| s.p90),
                            ratio_p99: rat(|s| s.p99),
                            ratio_p999: rat(|s| s.p999),
                            ratio_max: rat(|s| s.max),
                            ping_cpu_us_per_rtt: p.ping_cpu_ns as f64 / 1e3 / s.count.max(1) as f64,
                            wall_s: p.wall_ns as f64 / 1e9,
                        }
                    })
                    .collect();
                ModeRow {
                    mode: *mode,
                    description: mode.describe(),
                    controller: mode.runs_controller(),
                    spins: mode.spins(),
                    pong_cpu_us_per_rtt: m.pong_cpu_ns as f64 / 1e3 / m.round_trips.max(1) as f64,
                    phases,
                }
            })
            .collect();
        let stack_overhead = match (reference, bare) {
            (Some((_, r)), Some((_, b))) => PHASES
                .iter()
                .enumerate()
                .map(|(i, name)| {
                    let (r, b) = (summary(&phase_of(r, i)), summary(&phase_of(b, i)));
                    Overhead {
                        phase: name,
                        p50_ratio: ratio(r.p50, b.p50).unwrap_or(f64::NAN),
                        p99_ratio: ratio(r.p99, b.p99).unwrap_or(f64::NAN),
                    }
                })
                .collect(),
            _ => Vec::new(),
        };
        Self {
            machine,
            command,
            run_id,
            warmup: plan.warmup,
            rounds: 1,
            placement: crate::ping::Placement::Free,
            back_to_back: plan.back_to_back,
            periodic: plan.periodic,
            period_us: plan.period_ns as f64 / 1e3,
            modes,
            stack_overhead,
        }
    }

    /// The tables, as printed on stdout (Markdown).
    pub fn table(&self) -> String {
        let mut out = String::new();
        let f = |r: Option<f64>| r.map_or("—".to_string(), |r| format!("{r:.2}"));
        for (i, phase) in PHASES.iter().enumerate() {
            let n = if i == 0 {
                self.back_to_back
            } else {
                self.periodic
            };
            let what = if i == 0 {
                format!("{phase}, {n} round trips")
            } else {
                format!("{phase} at {} µs, {n} round trips", self.period_us)
            };
            out.push_str(&format!(
                "\nround trip, µs ({what}); ratio = mode / iox-stack\n\n"
            ));
            out.push_str(
                "| mode | p50 | p90 | p99 | p99.9 | max | ×p50 | ×p99 | ping CPU µs/rt |\n",
            );
            out.push_str("|---|---:|---:|---:|---:|---:|---:|---:|---:|\n");
            for m in &self.modes {
                let p = &m.phases[i];
                let s = &p.rtt_us;
                out.push_str(&format!(
                    "| {} | {:.1} | {:.1} | {:.1} | {:.1} | {:.0} | {} | {} | {:.2} |\n",
                    m.mode.name(),
                    s.p50,
                    s.p90,
                    s.p99,
                    s.p999,
                    s.max,
                    f(p.ratio_p50),
                    f(p.ratio_p99),
                    p.ping_cpu_us_per_rtt
                ));
            }
        }
        if !self.stack_overhead.is_empty() {
            out.push_str("\nstack overhead (iox-stack / iox-bare; goal <= 1.10):");
            for o in &self.stack_overhead {
                out.push_str(&format!(
                    " {}: p50 {:.3}, p99 {:.3};",
                    o.phase, o.p50_ratio, o.p99_ratio
                ));
            }
            out.push('\n');
        }
        out
    }

    /// Write `loop.json` and `loop.csv` into `dir` (created).
    pub fn write(&self, dir: &Path) -> anyhow::Result<()> {
        std::fs::create_dir_all(dir).with_context(|| format!("create {}", dir.display()))?;
        let json = dir.join("loop.json");
        std::fs::write(&json, serde_json::to_string_pretty(self)? + "\n")
            .with_context(|| format!("write {}", json.display()))?;
        let mut csv = String::from(
            "mode,phase,controller,count,p50_us,p90_us,p99_us,p999_us,max_us,mean_us,\
             ratio_p50,ratio_p90,ratio_p99,ratio_p999,ratio_max,ping_cpu_us_per_rtt,pong_cpu_us_per_rtt\n",
        );
        let o = |r: Option<f64>| r.map_or(String::new(), |r| format!("{r:.4}"));
        for m in &self.modes {
            for p in &m.phases {
                let s = &p.rtt_us;
                csv.push_str(&format!(
                    "{},{},{},{},{:.3},{:.3},{:.3},{:.3},{:.3},{:.3},{},{},{},{},{},{:.4},{:.4}\n",
                    m.mode.name(),
                    p.phase,
                    m.controller,
                    s.count,
                    s.p50,
                    s.p90,
                    s.p99,
                    s.p999,
                    s.max,
                    s.mean,
                    o(p.ratio_p50),
                    o(p.ratio_p90),
                    o(p.ratio_p99),
                    o(p.ratio_p999),
                    o(p.ratio_max),
                    p.ping_cpu_us_per_rtt,
                    m.pong_cpu_us_per_rtt
                ));
            }
        }
        let path = dir.join("loop.csv");
        std::fs::write(&path, csv).with_context(|| format!("write {}", path.display()))?;
        Ok(())
    }
}
