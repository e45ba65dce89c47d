//! What the checks drive the real plant loop with: a [`Recorder`] around the backend (every
//! call the loop makes, in order) and a [`ScriptedBus`] on a manual clock (a controller
//! that answers the first samples, then goes silent).

use std::cell::RefCell;
use std::path::Path;
use std::rc::Rc;

use hil_common::clock::{Clock, ManualClock};
use hil_common::samples::{ActuatorCommand, SensorSample, Stats};
use hil_common::transport::TransportError;

use crate::backend::{Measurement, PlantBackend, PlantError};
use crate::process::{CommandSource, FinishError, ProcessBackend, SensorSink};

/// One call of the loop into its backend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Call {
    /// `tick(k, u_prev)`.
    Tick {
        /// The tick.
        k: u64,
        /// The input given, units of u.
        u_prev: f64,
    },
    /// `command_ready(k, u)`.
    CommandReady {
        /// The tick whose command arrived.
        k: u64,
        /// The command, units of u.
        u: f64,
    },
}

/// A backend that records every call before it passes it on.
#[derive(Debug)]
pub struct Recorder<B> {
    /// The backend.
    pub inner: B,
    /// The calls so far, oldest first.
    pub calls: Vec<Call>,
}

impl<B> Recorder<B> {
    /// Record the calls made to `inner`.
    pub fn new(inner: B) -> Self {
        Self {
            inner,
            calls: Vec::new(),
        }
    }
}

impl<B: PlantBackend> PlantBackend for Recorder<B> {
    fn tick(&mut self, k: u64, u_prev: f64) -> Result<Measurement, PlantError> {
        self.calls.push(Call::Tick { k, u_prev });
        self.inner.tick(k, u_prev)
    }

    fn command_ready(&mut self, k: u64, u: f64) {
        self.calls.push(Call::CommandReady { k, u });
        self.inner.command_ready(k, u);
    }

    fn period_s(&self) -> f64 {
        self.inner.period_s()
    }

    fn last_work_ns(&self) -> u64 {
        self.inner.last_work_ns()
    }
}

impl<B: ProcessBackend> ProcessBackend for Recorder<B> {
    fn log(&mut self) -> Vec<String> {
        self.inner.log()
    }

    fn finish(&self, out: Option<&Path>) -> Result<(), FinishError> {
        self.inner.finish(out)
    }
}

/// What the scripted bus saw.
#[derive(Debug, Default)]
pub struct BusLog {
    /// Every sample published, in order.
    pub samples: Vec<SensorSample>,
    /// The loop's log lines.
    pub lines: Vec<String>,
    /// Commands and the time they become visible, ns.
    pending: Vec<(u64, ActuatorCommand)>,
}

/// A controller on a manual clock: it answers sample k with `answer(k)` after `delay_ns`,
/// or not at all when `answer` says `None`. Both edges of the loop; clones share one log.
#[derive(Clone)]
pub struct ScriptedBus {
    /// What was published.
    pub log: Rc<RefCell<BusLog>>,
    clock: ManualClock,
    delay_ns: u64,
    answer: Rc<dyn Fn(u64) -> Option<f64>>,
}

impl ScriptedBus {
    /// A controller answering after `delay_ns` on `clock`.
    pub fn new(clock: ManualClock, delay_ns: u64, answer: Rc<dyn Fn(u64) -> Option<f64>>) -> Self {
        Self {
            log: Rc::default(),
            clock,
            delay_ns,
            answer,
        }
    }
}

impl CommandSource for ScriptedBus {
    fn drain(&mut self, out: &mut Vec<ActuatorCommand>) -> Result<(), TransportError> {
        let now = self.clock.now_ns();
        let mut log = self.log.borrow_mut();
        let (ready, later): (Vec<_>, Vec<_>) = log.pending.drain(..).partition(|(t, _)| *t <= now);
        log.pending = later;
        out.extend(ready.into_iter().map(|(_, c)| c));
        Ok(())
    }

    /// Wakes at the first command's arrival or at the timeout.
    fn wait(&mut self, timeout_ns: u64) -> Result<(), TransportError> {
        let now = self.clock.now_ns();
        let first = self.log.borrow().pending.iter().map(|(t, _)| *t).min();
        let until = first.map_or(now + timeout_ns, |t| t.min(now + timeout_ns));
        self.clock.advance_to(until);
        Ok(())
    }
}

impl SensorSink for ScriptedBus {
    fn publish(&mut self, s: SensorSample) -> Result<(), TransportError> {
        let mut log = self.log.borrow_mut();
        log.samples.push(s);
        if let Some(u) = (self.answer)(s.k) {
            let t = s.t_pub_ns + self.delay_ns;
            let c = ActuatorCommand {
                k: s.k,
                u,
                seq: s.k,
                t_send_ns: t,
                ..Default::default()
            };
            log.pending.push((t, c));
        }
        Ok(())
    }

    fn publish_stats(&mut self, _: Stats) -> Result<(), TransportError> {
        Ok(())
    }

    fn log(&mut self, line: &str) {
        self.log.borrow_mut().lines.push(line.to_string());
    }
}
