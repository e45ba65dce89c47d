//! Live metrics of a stack for Prometheus: what the monitor receives, as counters, gauges
//! and histograms, served in the OpenMetrics text format over HTTP ([`server`]).
//!
//! [`Metered`] wraps any [`SampleSource`] and feeds [`Metrics`] with every record it
//! drains, so the recorder and the pump are unchanged. Names (prefix `hil_`, label
//! `stack`):
//!
//! | metric | kind | what |
//! |---|---|---|
//! | `hil_samples_total{service}` | counter | samples received per service |
//! | `hil_samples_lost_total{service}` | counter | samples lost in sequence gaps |
//! | `hil_deadline_misses_total{cause}` | counter | `plant_late`, `command_late` (plant stats) |
//! | `hil_watchdog_trips_total` | counter | watchdog trips into the safe state |
//! | `hil_stale_commands_total` | counter | commands discarded as too late |
//! | `hil_rejected_inputs_total{process}` | counter | inputs plant / controller rejected |
//! | `hil_restarts_total{process}` | counter | new publishers of plant / controller stats |
//! | `hil_bad_quality_samples_total` | counter | sensor samples with a quality flag set |
//! | `hil_y`, `hil_y_r`, `hil_u`, `hil_setpoint` | gauge | last y(k), y_r(k), u(k), setpoint |
//! | `hil_tick` | gauge | last tick k |
//! | `hil_rss_bytes{process}` | gauge | resident memory of each live node's process, at scrape |
//! | `hil_sensor_to_command_seconds` | histogram | sensor published → command sent |
//! | `hil_control_law_seconds` | histogram | cost of the control law |
//! | `hil_tick_lateness_seconds` | histogram | sensor publish − scheduled tick (clocked modes) |
//!
//! The histograms' buckets double from 1 µs to about 1 s (21 buckets, then `+Inf`).

use std::collections::VecDeque;
use std::sync::atomic::AtomicU64;
use std::sync::{Arc, Mutex};

use hil_common::samples::{ActuatorCommand, SensorSample, Stats, quality, stats_source};
use hil_common::seq::{SeqEvent, SeqTracker};
use prometheus_client::encoding::EncodeLabelSet;
use prometheus_client::metrics::counter::Counter;
use prometheus_client::metrics::family::Family;
use prometheus_client::metrics::gauge::Gauge;
use prometheus_client::metrics::histogram::{Histogram, exponential_buckets};
use prometheus_client::registry::Registry;

use crate::pump::SampleSource;
use crate::record::{Record, Sample};

pub mod server;

pub use server::MetricsServer;

/// One label `name = value`.
#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
struct Service {
    service: String,
}
#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
struct Cause {
    cause: String,
}
#[derive(Debug, Clone, Hash, PartialEq, Eq, EncodeLabelSet)]
struct Process {
    process: String,
}

type FGauge = Gauge<f64, AtomicU64>;

fn latency_histogram() -> Histogram {
    Histogram::new(exponential_buckets(1e-6, 2.0, 21))
}

/// A counter fed from a cumulative value of a stats sample: it grows by the increase; after
/// a restart of the publisher (the value went back) by the new value.
#[derive(Debug, Default, Clone, Copy)]
struct Cumulative {
    last: u64,
}

impl Cumulative {
    fn feed(&mut self, value: u64, c: &Counter) {
        let delta = if value >= self.last {
            value - self.last
        } else {
            value
        };
        c.inc_by(delta);
        self.last = value;
    }
}

/// Per-source cumulative counters of the stats.
#[derive(Debug, Default, Clone, Copy)]
struct SourceCum {
    plant_late: Cumulative,
    command_late: Cumulative,
    watchdog: Cumulative,
    stale: Cumulative,
    rejected: Cumulative,
}

/// The metrics of one stack and their registry.
#[derive(Debug)]
pub struct Metrics {
    registry: Registry,
    samples: Family<Service, Counter>,
    lost: Family<Service, Counter>,
    misses: Family<Cause, Counter>,
    watchdog: Counter,
    stale: Counter,
    rejected: Family<Process, Counter>,
    restarts: Family<Process, Counter>,
    bad_quality: Counter,
    y: FGauge,
    y_r: FGauge,
    u: FGauge,
    setpoint: FGauge,
    tick: Gauge,
    rss: Family<Process, Gauge>,
    s2c: Histogram,
    law: Histogram,
    lateness: Histogram,
    seq: [SeqTracker; 4],
    stats_seq: [SeqTracker; 2],
    cum: [SourceCum; 2],
    sensors: VecDeque<SensorSample>,
}

impl Metrics {
    /// The metrics of stack `stack`, every one labelled `stack="<stack>"`.
    pub fn new(stack: &str) -> Self {
        let mut registry = Registry::with_prefix_and_labels(
            "hil",
            [("stack".into(), stack.to_string().into())].into_iter(),
        );
        let samples = Family::<Service, Counter>::default();
        let lost = Family::<Service, Counter>::default();
        let misses = Family::<Cause, Counter>::default();
        let rejected = Family::<Process, Counter>::default();
        let restarts = Family::<Process, Counter>::default();
        let rss = Family::<Process, Gauge>::default();
        let m = Self {
            samples: samples.clone(),
            lost: lost.clone(),
            misses: misses.clone(),
            watchdog: Counter::default(),
            stale: Counter::default(),
            rejected: rejected.clone(),
            restarts: restarts.clone(),
            bad_quality: Counter::default(),
            y: FGauge::default(),
            y_r: FGauge::default(),
            u: FGauge::default(),
            setpoint: FGauge::default(),
            tick: Gauge::default(),
            rss: rss.clone(),
            s2c: latency_histogram(),
            law: latency_histogram(),
            lateness: latency_histogram(),
            seq: Default::default(),
            stats_seq: Default::default(),
            cum: Default::default(),
            sensors: VecDeque::new(),
            registry: Registry::default(),
        };
        let r = &mut registry;
        r.register("samples", "Samples received per service", samples);
        r.register(
            "samples_lost",
            "Samples lost in sequence gaps per service",
            lost,
        );
        r.register(
            "deadline_misses",
            "Deadline misses of the loop by cause",
            misses,
        );
        r.register(
            "watchdog_trips",
            "Watchdog trips into the safe state",
            m.watchdog.clone(),
        );
        r.register(
            "stale_commands",
            "Commands discarded as too late",
            m.stale.clone(),
        );
        r.register(
            "rejected_inputs",
            "Input samples rejected per process",
            rejected,
        );
        r.register(
            "restarts",
            "Restarts of plant or controller (new stats publisher)",
            restarts,
        );
        r.register(
            "bad_quality_samples",
            "Sensor samples with a quality flag set",
            m.bad_quality.clone(),
        );
        r.register("y", "Last measured output y(k)", m.y.clone());
        r.register("y_r", "Reference y_r(k) of the last command", m.y_r.clone());
        r.register("u", "Last control u(k)", m.u.clone());
        r.register(
            "setpoint",
            "Last setpoint received (NaN before any)",
            m.setpoint.clone(),
        );
        r.register("tick", "Last tick k received", m.tick.clone());
        r.register(
            "rss_bytes",
            "Resident memory per process at scrape time",
            rss,
        );
        r.register(
            "sensor_to_command_seconds",
            "Sensor published to command sent, per tick",
            m.s2c.clone(),
        );
        r.register(
            "control_law_seconds",
            "Cost of the control law",
            m.law.clone(),
        );
        r.register(
            "tick_lateness_seconds",
            "Sensor publish time minus the scheduled tick time",
            m.lateness.clone(),
        );
        m.setpoint.set(f64::NAN);
        // Every series exists from the first scrape on, at 0.
        for service in ["sensor", "command", "setpoint", "stats"] {
            let l = Service {
                service: service.into(),
            };
            let _ = m.samples.get_or_create(&l);
            let _ = m.lost.get_or_create(&l);
        }
        for cause in ["plant_late", "command_late"] {
            let _ = m.misses.get_or_create(&Cause {
                cause: cause.into(),
            });
        }
        for process in ["plant", "controller"] {
            let l = Process {
                process: process.into(),
            };
            let _ = m.rejected.get_or_create(&l);
            let _ = m.restarts.get_or_create(&l);
        }
        Self { registry, ..m }
    }

    /// The registry, to encode.
    pub fn registry(&self) -> &Registry {
        &self.registry
    }

    /// Set the memory gauge of `process`, bytes.
    pub fn set_rss(&self, process: &str, bytes: u64) {
        self.rss
            .get_or_create(&Process {
                process: process.into(),
            })
            .set(bytes as i64);
    }

    fn count(&mut self, idx: usize, service: &str, seq: u64) {
        self.samples
            .get_or_create(&Service {
                service: service.into(),
            })
            .inc();
        if let SeqEvent::Gap { lost } = self.seq[idx].observe(seq) {
            self.lost
                .get_or_create(&Service {
                    service: service.into(),
                })
                .inc_by(lost);
        }
    }

    fn on_sensor(&mut self, s: &SensorSample) {
        self.count(0, "sensor", s.seq);
        self.y.set(s.y);
        self.tick.set(s.k as i64);
        if s.quality != quality::GOOD {
            self.bad_quality.inc();
        }
        if s.t_sched_ns != 0 {
            self.lateness
                .observe(s.t_pub_ns.saturating_sub(s.t_sched_ns) as f64 * 1e-9);
        }
        if self.sensors.len() == 64 {
            self.sensors.pop_front();
        }
        self.sensors.push_back(*s);
    }

    fn on_command(&mut self, c: &ActuatorCommand) {
        self.count(1, "command", c.seq);
        self.u.set(c.u);
        self.y_r.set(c.y_r);
        self.law.observe(c.compute_ns as f64 * 1e-9);
        if let Some(s) = self.sensors.iter().rev().find(|s| s.k == c.k) {
            self.s2c
                .observe(c.t_send_ns.saturating_sub(s.t_pub_ns) as f64 * 1e-9);
        }
    }

    fn on_stats(&mut self, st: &Stats) {
        self.count(3, "stats", st.seq);
        let (i, name) = match st.source {
            stats_source::PLANT => (0, "plant"),
            stats_source::CONTROLLER => (1, "controller"),
            _ => return,
        };
        let process = Process {
            process: name.into(),
        };
        if let SeqEvent::Restart { .. } = self.stats_seq[i].observe(st.seq) {
            self.restarts.get_or_create(&process).inc();
            self.cum[i] = SourceCum::default();
        }
        let c = &mut self.cum[i];
        c.rejected
            .feed(st.rejected_inputs, &self.rejected.get_or_create(&process));
        if i == 0 {
            let cause = |c: &str| Cause { cause: c.into() };
            c.plant_late.feed(
                st.misses_plant_late,
                &self.misses.get_or_create(&cause("plant_late")),
            );
            c.command_late.feed(
                st.misses_command_late,
                &self.misses.get_or_create(&cause("command_late")),
            );
            c.watchdog.feed(st.watchdog_trips, &self.watchdog);
            c.stale.feed(st.stale_commands, &self.stale);
        }
    }

    /// Account for one record.
    pub fn observe(&mut self, r: &Record) {
        match &r.sample {
            Sample::Sensor(s) => self.on_sensor(s),
            Sample::Command(c) => self.on_command(c),
            Sample::Setpoint(sp) => {
                self.count(2, "setpoint", sp.seq);
                self.setpoint.set(sp.value);
            }
            Sample::Stats(st) => self.on_stats(st),
        }
    }

    /// The OpenMetrics text of every metric.
    pub fn encode(&self) -> String {
        let mut s = String::new();
        prometheus_client::encoding::text::encode(&mut s, &self.registry)
            .expect("writing to a String cannot fail");
        s
    }
}

/// A [`SampleSource`] that feeds [`Metrics`] (if any) with everything it drains.
pub struct Metered<S> {
    /// The wrapped source.
    pub inner: S,
    metrics: Option<Arc<Mutex<Metrics>>>,
    mark: usize,
}

impl<S> Metered<S> {
    /// Wrap `inner`, feeding `metrics` (`None`: a plain pass-through).
    pub fn new(inner: S, metrics: Option<Arc<Mutex<Metrics>>>) -> Self {
        Self {
            inner,
            metrics,
            mark: 0,
        }
    }
}

impl<S: SampleSource> SampleSource for Metered<S> {
    type Error = S::Error;

    fn wait(&mut self, timeout: std::time::Duration) -> Result<(), S::Error> {
        self.inner.wait(timeout)
    }

    fn drain(&mut self, out: &mut Vec<Record>) -> Result<(), S::Error> {
        self.mark = out.len();
        let r = self.inner.drain(out);
        if let Some(m) = &self.metrics {
            let mut m = m.lock().unwrap_or_else(|e| e.into_inner());
            for rec in &out[self.mark..] {
                m.observe(rec);
            }
        }
        r
    }

    fn loop_present(&mut self) -> Option<bool> {
        self.inner.loop_present()
    }
}

#[cfg(test)]
mod tests;
