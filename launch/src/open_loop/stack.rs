//! The controller under test on a stack's iceoryx2 services: a real `hil-controller` started
//! with `--stack S` sees this side as its plant. Sensor samples go out on `sensor` (with
//! their own sequence numbers, and the event that wakes the controller), setpoints on
//! `setpoint`, and the answer is awaited on `command`, on its event, up to a timeout.

use std::time::{Duration, Instant};

use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint};
use hil_common::transport::{Receiver, Sender, Transport, TransportError};

use super::ControllerUnderTest;

/// Longest sleep on the command event before the controller's liveness is checked again.
const WAIT_SLICE: Duration = Duration::from_millis(100);

/// What can go wrong with a controller on a stack.
#[derive(Debug, thiserror::Error)]
pub enum StackError {
    /// The services failed.
    #[error(transparent)]
    Transport(#[from] TransportError),
    /// No answer in time.
    #[error(
        "no command for k = {k} within {timeout_s} s (the controller under test answers each sample; is it running on this stack?)"
    )]
    NoAnswer {
        /// The tick waited for.
        k: u64,
        /// How long it was waited for, s.
        timeout_s: f64,
    },
    /// The controller process ended.
    #[error("the controller under test ended ({how}) before it answered k = {k}")]
    Gone {
        /// The tick waited for.
        k: u64,
        /// How it ended.
        how: String,
    },
}

/// The stack side of a controller under test.
pub struct StackController {
    sensor: Sender<SensorSample>,
    setpoint: Sender<Setpoint>,
    commands: Receiver<ActuatorCommand>,
    timeout: Duration,
    gone: Box<dyn FnMut() -> Option<String>>,
    inbox: Vec<ActuatorCommand>,
    /// Commands received that answered no sample sent (another tick than the one waited for).
    pub stray_commands: u64,
}

impl StackController {
    /// The publishers of `sensor` and `setpoint` and a subscriber of `command` on `t`'s
    /// stack; an answer is awaited up to `timeout`. `gone` is asked while waiting: `Some`
    /// (how it ended) when the controller process is no more.
    pub fn open(
        t: &Transport,
        timeout: Duration,
        gone: Box<dyn FnMut() -> Option<String>>,
    ) -> Result<Self, TransportError> {
        Ok(Self {
            sensor: t.sensor_sender()?,
            setpoint: t.setpoint_sender()?,
            commands: t.command_receiver()?,
            timeout,
            gone,
            inbox: Vec::new(),
            stray_commands: 0,
        })
    }
}

impl StackController {
    /// The command for `k` among those received (the others are counted as stray).
    fn take(&mut self, k: u64) -> Result<Option<ActuatorCommand>, TransportError> {
        self.inbox.clear();
        self.commands.drain_into(&mut self.inbox)?;
        let mut found = None;
        for c in &self.inbox {
            if c.k == k && found.is_none() {
                found = Some(*c);
            } else {
                self.stray_commands += 1;
            }
        }
        Ok(found)
    }
}

impl ControllerUnderTest for StackController {
    type Error = StackError;

    fn setpoint(&mut self, sp: Setpoint) -> Result<(), StackError> {
        self.setpoint.send(sp)?;
        Ok(())
    }

    fn answer(&mut self, s: SensorSample) -> Result<ActuatorCommand, StackError> {
        self.sensor.forward(s)?;
        let deadline = Instant::now() + self.timeout;
        loop {
            if let Some(c) = self.take(s.k)? {
                return Ok(c);
            }
            if let Some(how) = (self.gone)() {
                // Its last command may have come in just before it ended.
                return match self.take(s.k)? {
                    Some(c) => Ok(c),
                    None => Err(StackError::Gone { k: s.k, how }),
                };
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(StackError::NoAnswer {
                    k: s.k,
                    timeout_s: self.timeout.as_secs_f64(),
                });
            }
            if let Some(l) = self.commands.listener() {
                l.timed_wait(WAIT_SLICE.min(deadline - now))?;
            }
        }
    }
}

impl std::fmt::Debug for StackController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StackController")
            .field("sensor", &self.sensor)
            .field("timeout", &self.timeout)
            .finish()
    }
}
