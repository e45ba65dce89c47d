//! What `hil top` knows about one stack, fed with samples and process readings, and the
//! [`Snapshot`] it renders (and `--once --json` prints). Pure: no I/O, no clock; every
//! method takes the wall-clock time it applies to.

use std::collections::{BTreeMap, VecDeque};

use hil_common::samples::{ActuatorCommand, SensorSample, Stats, sensor_flags, stats_source};
use serde::Serialize;

use super::procfs::ProcReading;
use super::window::{SlidingHistogram, WindowedSummary};

/// Emulated time the chart covers, s.
pub const CHART_SPAN_S: f64 = 60.0;
/// Sensor samples kept to pair with their commands (a command follows its sensor within a
/// few ticks).
const PENDING_SENSORS: usize = 64;

/// What `hil ls` and `hil top` know of a stack from outside its samples.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct StackMeta {
    /// Stack name.
    pub stack: String,
    /// Time mode: `real-time`, `scaled` or `lockstep` (`unknown` if no plant was found).
    pub time_mode: String,
    /// Speed-up factor of a scaled or real-time stack.
    pub time_scale: Option<f64>,
    /// Wall-clock period, s (`None` in lockstep or unknown).
    pub period_s: Option<f64>,
    /// Scenario period Ts, s (emulated time per tick).
    pub ts_s: Option<f64>,
    /// Control law of the scenario (`uhpc`, `gpc`, ...).
    pub law: Option<String>,
    /// Ticks the scenario runs.
    pub ticks_expected: Option<u64>,
    /// The scenario file the processes read.
    pub scenario: Option<String>,
}

/// A batch of samples taken from a stack.
#[derive(Debug, Clone, Default)]
pub struct Batch {
    /// Sensor samples, in order.
    pub sensors: Vec<SensorSample>,
    /// Commands, in order.
    pub commands: Vec<ActuatorCommand>,
    /// Stats of plant and controller.
    pub stats: Vec<Stats>,
}

impl Batch {
    /// Empty every list.
    pub fn clear(&mut self) {
        self.sensors.clear();
        self.commands.clear();
        self.stats.clear();
    }
}

/// Liveness of a process of the stack, from its iceoryx2 node.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ProcState {
    /// Its node is alive.
    Alive,
    /// Its node is dead (crashed or killed, resources left behind).
    Dead,
    /// It was seen before and its node is gone (it exited cleanly).
    Gone,
}

/// One node of the stack as `hil ls` / `hil top` lists it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeSeen {
    /// Node name (role: `plant`, `controller`, `monitor`, `setpoint-<pid>`, ...).
    pub role: String,
    /// Its process.
    pub pid: i32,
    /// Alive or dead.
    pub state: ProcState,
}

/// One process row of the view.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ProcessRow {
    /// Node name.
    pub role: String,
    /// Process id.
    pub pid: i32,
    /// Alive, dead or gone.
    pub state: ProcState,
    /// Times a new process took this role while watched.
    pub restarts: u64,
    /// CPU use over the last reading interval, % of one CPU.
    pub cpu_pct: Option<f64>,
    /// Resident memory, KiB.
    pub rss_kib: Option<u64>,
    /// Ticks (plant) or iterations (controller) so far, from its stats.
    pub iterations: Option<u64>,
    /// Iterations per second of wall-clock time, between its last two stats samples.
    pub iterations_per_s: Option<f64>,
    /// Input samples it rejected so far.
    pub rejected_inputs: Option<u64>,
    /// Input samples it lost (sequence gaps) so far.
    pub lost_inputs: Option<u64>,
}

/// The loop's counters, from the plant's stats (cumulative since the plant started).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct LoopCounters {
    /// Deadline misses, all causes.
    pub deadline_misses: u64,
    /// Misses where the plant itself was late.
    pub misses_plant_late: u64,
    /// Misses where no valid command had been sent by the deadline.
    pub misses_command_late: u64,
    /// Watchdog trips into the safe state.
    pub watchdog_trips: u64,
    /// Commands discarded as too late.
    pub stale_commands: u64,
    /// Inputs rejected by plant and controller.
    pub rejected_inputs: u64,
    /// Inputs lost by plant and controller (sequence gaps).
    pub lost_inputs: u64,
    /// Host stalls the plant saw.
    pub host_stalls: u64,
}

/// What `hil top` itself received: it may miss samples (it never slows the loop down).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct ViewCounters {
    /// Sensor samples received.
    pub sensors: u64,
    /// Commands received.
    pub commands: u64,
    /// Stats samples received.
    pub stats: u64,
    /// Samples the view missed (sequence gaps in what it received).
    pub missed: u64,
}

/// The latency percentiles of the view, µs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LatencyTable {
    /// Sliding window, s.
    pub window_s: u32,
    /// Sensor published → command sent, per tick.
    pub sensor_to_command: WindowedSummary,
    /// Cost of the control law.
    pub control_law: WindowedSummary,
    /// Sensor publish time − scheduled tick time (not in lockstep).
    pub tick_lateness: WindowedSummary,
}

/// One point of the chart: emulated time, y, y_r, u.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChartPoint {
    /// Emulated time k·Ts, s (k if Ts is unknown).
    pub t: f64,
    /// Output y(k).
    pub y: f64,
    /// Reference y_r(k).
    pub y_r: f64,
    /// Control u(k).
    pub u: f64,
}

/// Everything the view shows at one instant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Snapshot {
    /// The stack and its scenario.
    pub meta: StackMeta,
    /// Processes: the loop's first (monitor, controller, plant), then observers.
    pub processes: Vec<ProcessRow>,
    /// Last tick the plant reported (stats) or published (sensor), whichever is later.
    pub ticks_done: u64,
    /// Loop counters.
    pub counters: LoopCounters,
    /// What the view received.
    pub view: ViewCounters,
    /// Latency percentiles.
    pub latency_us: LatencyTable,
    /// The last complete tick.
    pub last: Option<ChartPoint>,
    /// The plant signalled the end of the run.
    pub ended: bool,
    /// The last minute of emulated time (not in the JSON: `chart_points` counts it).
    #[serde(skip)]
    pub chart: Vec<ChartPoint>,
    /// Points in the chart.
    pub chart_points: usize,
}

#[derive(Debug, Clone)]
struct ProcTrack {
    pid: i32,
    state: ProcState,
    restarts: u64,
    last: Option<(u64, ProcReading)>,
    cpu_pct: Option<f64>,
    rss_kib: Option<u64>,
}

#[derive(Debug, Clone, Default)]
struct StatsTrack {
    last: Option<Stats>,
    rate: Option<f64>,
}

/// The state of the view of one stack.
#[derive(Debug, Clone)]
pub struct StackView {
    meta: StackMeta,
    window_s: u32,
    procs: BTreeMap<String, ProcTrack>,
    plant: StatsTrack,
    controller: StatsTrack,
    sensors: VecDeque<SensorSample>,
    last_sensor_seq: Option<u64>,
    last_command_seq: Option<u64>,
    last_k: u64,
    view: ViewCounters,
    s2c: SlidingHistogram,
    law: SlidingHistogram,
    lateness: SlidingHistogram,
    chart: VecDeque<ChartPoint>,
    ended: bool,
    ticks_per_s: f64,
}

fn gap(last: &mut Option<u64>, seq: u64) -> u64 {
    let g = match *last {
        Some(l) if seq > l + 1 => seq - l - 1,
        _ => 0, // first sample, in order, or a restarted publisher
    };
    *last = Some(seq);
    g
}

/// Display order of the roles: the loop first.
fn role_rank(role: &str) -> u8 {
    match role {
        "monitor" => 0,
        "controller" => 1,
        "plant" => 2,
        _ => 3,
    }
}

impl StackView {
    /// A view of the stack `meta` with a sliding window of `window_s` seconds.
    pub fn new(meta: StackMeta, window_s: u32) -> Self {
        Self {
            meta,
            window_s,
            procs: BTreeMap::new(),
            plant: StatsTrack::default(),
            controller: StatsTrack::default(),
            sensors: VecDeque::new(),
            last_sensor_seq: None,
            last_command_seq: None,
            last_k: 0,
            view: ViewCounters::default(),
            s2c: SlidingHistogram::new(window_s),
            law: SlidingHistogram::new(window_s),
            lateness: SlidingHistogram::new(window_s),
            chart: VecDeque::new(),
            ended: false,
            ticks_per_s: super::procfs::clock_ticks_per_s(),
        }
    }

    /// The stack and its scenario.
    pub fn meta(&self) -> &StackMeta {
        &self.meta
    }

    /// Stats samples received from the plant and from the controller.
    pub fn has_stats_of_both(&self) -> bool {
        self.plant.last.is_some() && self.controller.last.is_some()
    }

    /// Two stats samples or more received from both plant and controller, so their
    /// iteration rates are known.
    pub fn has_rates_of_both(&self) -> bool {
        self.plant.rate.is_some() && self.controller.rate.is_some()
    }

    /// Take a batch of samples received at wall-clock time `now_ns`. Sensors and commands
    /// are taken in tick order (each sensor before the commands of its tick and later), so a
    /// command finds its sensor however large the batch.
    pub fn ingest(&mut self, batch: &Batch, now_ns: u64) {
        let mut next_sensor = 0;
        for c in &batch.commands {
            while let Some(s) = batch.sensors.get(next_sensor).filter(|s| s.k <= c.k) {
                self.on_sensor(s, now_ns);
                next_sensor += 1;
            }
            self.on_command(c, now_ns);
        }
        for s in &batch.sensors[next_sensor..] {
            self.on_sensor(s, now_ns);
        }
        if let Some(last) = self.chart.back().map(|p| p.t) {
            while self
                .chart
                .front()
                .is_some_and(|p| p.t < last - CHART_SPAN_S)
            {
                self.chart.pop_front();
            }
        }
        for st in &batch.stats {
            self.view.stats += 1;
            let track = match st.source {
                stats_source::PLANT => &mut self.plant,
                stats_source::CONTROLLER => &mut self.controller,
                _ => continue,
            };
            if let Some(prev) = track.last
                && st.t_ns > prev.t_ns
                && st.iterations >= prev.iterations
            {
                track.rate = Some(
                    (st.iterations - prev.iterations) as f64 * 1e9 / (st.t_ns - prev.t_ns) as f64,
                );
            }
            if st.source == stats_source::PLANT {
                self.last_k = self.last_k.max(st.k);
            }
            track.last = Some(*st);
        }
    }

    fn on_sensor(&mut self, s: &SensorSample, now_ns: u64) {
        self.view.sensors += 1;
        self.view.missed += gap(&mut self.last_sensor_seq, s.seq);
        self.last_k = self.last_k.max(s.k);
        if s.t_sched_ns != 0 {
            self.lateness
                .record(now_ns, s.t_pub_ns.saturating_sub(s.t_sched_ns));
        }
        if s.flags & sensor_flags::END_OF_RUN != 0 {
            self.ended = true;
        }
        if self.sensors.len() == PENDING_SENSORS {
            self.sensors.pop_front();
        }
        self.sensors.push_back(*s);
    }

    fn on_command(&mut self, c: &ActuatorCommand, now_ns: u64) {
        self.view.commands += 1;
        self.view.missed += gap(&mut self.last_command_seq, c.seq);
        self.law.record(now_ns, c.compute_ns);
        if let Some(s) = self.sensors.iter().rev().find(|s| s.k == c.k) {
            self.s2c
                .record(now_ns, c.t_send_ns.saturating_sub(s.t_pub_ns));
            let t = self.meta.ts_s.map_or(c.k as f64, |ts| c.k as f64 * ts);
            self.chart.push_back(ChartPoint {
                t,
                y: s.y,
                y_r: c.y_r,
                u: c.u,
            });
        }
    }

    /// The nodes of the stack as listed at `now_ns`, each with its `/proc` reading (if it
    /// could be read). A role whose pid changed counts as a restart; a role no longer listed
    /// is `gone`.
    pub fn update_processes(&mut self, nodes: &[(NodeSeen, Option<ProcReading>)], now_ns: u64) {
        for t in self.procs.values_mut() {
            t.state = ProcState::Gone;
        }
        for (n, reading) in nodes {
            let t = self.procs.entry(n.role.clone()).or_insert(ProcTrack {
                pid: n.pid,
                state: n.state,
                restarts: 0,
                last: None,
                cpu_pct: None,
                rss_kib: None,
            });
            if t.pid != n.pid {
                t.pid = n.pid;
                t.restarts += 1;
                t.last = None;
                t.cpu_pct = None;
            }
            t.state = n.state;
            if let Some(r) = reading {
                if let Some((t0, r0)) = t.last
                    && now_ns > t0
                    && r.cpu_ticks >= r0.cpu_ticks
                {
                    let cpu_s = (r.cpu_ticks - r0.cpu_ticks) as f64 / self.ticks_per_s;
                    t.cpu_pct = Some(100.0 * cpu_s * 1e9 / (now_ns - t0) as f64);
                }
                t.last = Some((now_ns, *r));
                t.rss_kib = Some(r.rss_kib);
            }
        }
    }

    fn stats_of(&self, role: &str) -> Option<&StatsTrack> {
        match role {
            "plant" => Some(&self.plant),
            "controller" => Some(&self.controller),
            _ => None,
        }
    }

    /// What the view shows at `now_ns`.
    pub fn snapshot(&mut self, now_ns: u64) -> Snapshot {
        let mut processes: Vec<ProcessRow> = self
            .procs
            .iter()
            .map(|(role, t)| {
                let st = self.stats_of(role);
                let last = st.and_then(|s| s.last);
                ProcessRow {
                    role: role.clone(),
                    pid: t.pid,
                    state: t.state,
                    restarts: t.restarts,
                    cpu_pct: t.cpu_pct,
                    rss_kib: t.rss_kib,
                    iterations: last.map(|s| s.iterations),
                    iterations_per_s: st.and_then(|s| s.rate),
                    rejected_inputs: last.map(|s| s.rejected_inputs),
                    lost_inputs: last.map(|s| s.lost_inputs),
                }
            })
            .collect();
        processes.sort_by_key(|p| (role_rank(&p.role), p.role.clone()));
        let p = self.plant.last.unwrap_or_default();
        let c = self.controller.last.unwrap_or_default();
        let counters = LoopCounters {
            deadline_misses: p.deadline_misses,
            misses_plant_late: p.misses_plant_late,
            misses_command_late: p.misses_command_late,
            watchdog_trips: p.watchdog_trips,
            stale_commands: p.stale_commands,
            rejected_inputs: p.rejected_inputs + c.rejected_inputs,
            lost_inputs: p.lost_inputs + c.lost_inputs,
            host_stalls: p.host_stalls,
        };
        let chart: Vec<ChartPoint> = self.chart.iter().copied().collect();
        Snapshot {
            meta: self.meta.clone(),
            processes,
            ticks_done: self.last_k,
            counters,
            view: self.view,
            latency_us: LatencyTable {
                window_s: self.window_s,
                sensor_to_command: self.s2c.summary(now_ns),
                control_law: self.law.summary(now_ns),
                tick_lateness: self.lateness.summary(now_ns),
            },
            last: chart.last().copied(),
            ended: self.ended,
            chart_points: chart.len(),
            chart,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn meta() -> StackMeta {
        StackMeta {
            stack: "demo".into(),
            time_mode: "scaled".into(),
            ts_s: Some(0.3),
            ..Default::default()
        }
    }

    #[test]
    fn ticks_pair_into_latencies_chart_and_gaps() {
        let mut v = StackView::new(meta(), 10);
        let mut b = Batch::default();
        for k in [0u64, 1, 2, 4] {
            b.sensors.push(SensorSample {
                seq: k,
                k,
                t_sched_ns: 1_000_000 * k,
                t_pub_ns: 1_000_000 * k + 20_000,
                y: k as f64,
                ..Default::default()
            });
            b.commands.push(ActuatorCommand {
                seq: k,
                k,
                t_send_ns: 1_000_000 * k + 120_000,
                compute_ns: 3_000,
                u: 0.5,
                y_r: 1.0,
                ..Default::default()
            });
        }
        v.ingest(&b, 5_000_000_000);
        let s = v.snapshot(5_000_000_000);
        assert_eq!(s.view.sensors, 4);
        assert_eq!(s.view.missed, 2, "seq 3 missing on both services");
        assert_eq!(s.latency_us.sensor_to_command.window.count, 4);
        assert!((s.latency_us.sensor_to_command.window.p50 - 100.0).abs() < 0.2);
        assert!((s.latency_us.tick_lateness.total.max - 20.0).abs() < 0.05);
        assert!((s.latency_us.control_law.window.p99 - 3.0).abs() < 0.01);
        assert_eq!(s.chart_points, 4);
        assert!((s.last.unwrap().t - 1.2).abs() < 1e-9);
        assert_eq!(s.ticks_done, 4);
    }

    #[test]
    fn stats_give_counters_rates_and_pid_changes_restarts() {
        let mut v = StackView::new(meta(), 10);
        let st = |t_ns, iterations, misses| Stats {
            source: stats_source::PLANT,
            t_ns,
            iterations,
            k: iterations,
            deadline_misses: misses,
            misses_command_late: misses,
            ..Default::default()
        };
        v.ingest(
            &Batch {
                stats: vec![st(1_000_000_000, 100, 0), st(2_000_000_000, 400, 3)],
                ..Default::default()
            },
            2_000_000_000,
        );
        let node = |pid| NodeSeen {
            role: "plant".into(),
            pid,
            state: ProcState::Alive,
        };
        let r = |cpu_ticks| ProcReading {
            cpu_ticks,
            rss_kib: 4096,
        };
        v.update_processes(&[(node(10), Some(r(0)))], 1_000_000_000);
        v.update_processes(&[(node(10), Some(r(50)))], 2_000_000_000);
        let s = v.snapshot(2_000_000_000);
        assert_eq!(s.counters.deadline_misses, 3);
        assert_eq!(s.counters.misses_command_late, 3);
        let p = &s.processes[0];
        assert_eq!(p.iterations_per_s, Some(300.0));
        let expect = 100.0 * 50.0 / super::super::procfs::clock_ticks_per_s();
        assert!((p.cpu_pct.unwrap() - expect).abs() < 1e-9);
        assert_eq!(p.restarts, 0);
        v.update_processes(&[(node(11), None)], 3_000_000_000);
        assert_eq!(v.snapshot(3_000_000_000).processes[0].restarts, 1);
        v.update_processes(&[], 4_000_000_000);
        assert_eq!(
            v.snapshot(4_000_000_000).processes[0].state,
            ProcState::Gone
        );
    }
}
