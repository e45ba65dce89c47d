//! Received samples: any bytes as sensor samples and setpoints fed to the controller loop
//! (through its own checks: quality, finiteness, the setpoint range, bumpless re-entry)
//! and as actuator commands fed to the plant's watchdog.
//!
//! The samples are plain `#[repr(C)]` data in shared memory, so any bit pattern of their
//! fields can arrive from a faulty or hostile publisher of the same user.

use std::cell::RefCell;
use std::rc::Rc;
use std::sync::OnceLock;

use hil_common::Scenario;
use hil_common::clock::ManualClock;
use hil_common::samples::{ActuatorCommand, SensorSample, Setpoint, Stats, command_flags, quality};
use hil_common::transport::TransportError;
use hil_controller::Controller;
use hil_controller::process::{CommandSink, ControlLoop, SensorSource, Wake};
use hil_plant::watchdog::Watchdog;

use crate::bytes::Bytes;

/// The controller under test: the paper's UHPC with actuator limits [U_MIN, U_MAX].
const SCENARIO: &str = "samples = 100\n\
    [controller]\nlaw = \"uhpc\"\nny = 18\nlambda = 10.0\n\
    [controller.limits]\nu_min = -2.0\nu_max = 8.0\n\
    [plant]\nu_range = [-2.0, 8.0]\n";
const U_MIN: f64 = -2.0;
const U_MAX: f64 = 8.0;
/// Most samples one input feeds (so that one run stays short).
const MAX_SAMPLES: usize = 512;

fn controller() -> Controller {
    static SC: OnceLock<Scenario> = OnceLock::new();
    let sc = SC.get_or_init(|| Scenario::from_toml_str(SCENARIO, "received").expect("valid"));
    Controller::from_scenario(sc).expect("the paper's law")
}

#[derive(Default)]
struct Bus {
    batches: Vec<Vec<SensorSample>>,
    setpoints: Vec<Vec<Setpoint>>,
    /// The setpoints the loop drained, in order.
    given: Vec<Setpoint>,
    commands: Vec<ActuatorCommand>,
}

#[derive(Clone)]
struct Fake(Rc<RefCell<Bus>>, ManualClock);

impl SensorSource for Fake {
    fn wait(&mut self, timeout_ns: u64) -> Result<(), TransportError> {
        self.1.advance(timeout_ns.min(1_000));
        Ok(())
    }
    fn consume_notifications(&mut self) -> Result<(), TransportError> {
        Ok(())
    }
    fn drain_samples(&mut self, out: &mut Vec<SensorSample>) -> Result<(), TransportError> {
        let mut b = self.0.borrow_mut();
        if !b.batches.is_empty() {
            out.extend(b.batches.remove(0));
        }
        Ok(())
    }
    fn drain_setpoints(&mut self, out: &mut Vec<Setpoint>) -> Result<(), TransportError> {
        let mut b = self.0.borrow_mut();
        if !b.setpoints.is_empty() {
            let batch = b.setpoints.remove(0);
            b.given.extend_from_slice(&batch);
            out.extend(batch);
        }
        Ok(())
    }
}

impl CommandSink for Fake {
    fn publish(&mut self, c: ActuatorCommand) -> Result<(), TransportError> {
        self.0.borrow_mut().commands.push(c);
        Ok(())
    }
    fn publish_stats(&mut self, _: Stats) -> Result<(), TransportError> {
        Ok(())
    }
    fn log(&mut self, _: &str) {}
}

fn sensor(b: &mut Bytes) -> SensorSample {
    SensorSample {
        seq: b.u64(),
        k: u64::from(b.u16()),
        t_sched_ns: b.u64(),
        t_pub_ns: b.u64(),
        cmd_arrival_ns: b.u64(),
        y: b.number(),
        u_applied: b.number(),
        quality: u32::from(b.u8().is_multiple_of(8)) * b.u32(),
        flags: b.u32() & !hil_common::samples::sensor_flags::END_OF_RUN,
    }
}

fn setpoint(b: &mut Bytes) -> Setpoint {
    Setpoint {
        seq: b.u64(),
        t_ns: b.u64(),
        value: b.number(),
        hold: u64::from(b.u8() % 3),
    }
}

/// What one run feeds: the sensor samples of each wake-up, the setpoints that came with
/// them, and the commands offered to the plant's watchdog (None: none in time), one per
/// tick.
#[derive(Debug, Clone, Default)]
pub struct Feed {
    /// Sensor samples, one batch per wake-up of the controller.
    pub batches: Vec<Vec<SensorSample>>,
    /// Setpoints drained at the same wake-up as the batch of the same index.
    pub setpoints: Vec<Vec<Setpoint>>,
    /// Commands offered to the watchdog, one per tick.
    pub offered: Vec<Option<f64>>,
}

/// Operations from the bytes (one byte each): a sensor sample, a setpoint, the end of a
/// wake-up's batch, or a command for the watchdog; then [`check`].
pub fn received(data: &[u8]) {
    let mut b = Bytes::new(data);
    let mut feed = Feed::default();
    let (mut batch, mut sps) = (Vec::new(), Vec::new());
    let mut n = 0;
    while !b.is_empty() && n < MAX_SAMPLES {
        n += 1;
        match b.u8() % 4 {
            0 => batch.push(sensor(&mut b)),
            1 => sps.push(setpoint(&mut b)),
            2 => {
                feed.batches.push(std::mem::take(&mut batch));
                feed.setpoints.push(std::mem::take(&mut sps));
            }
            _ => feed
                .offered
                .push((!b.u8().is_multiple_of(4)).then(|| b.number())),
        }
    }
    feed.batches.push(batch);
    feed.setpoints.push(sps);
    check(feed);
}

/// Feed the controller loop, the monitor's recorder and the plant's watchdog, and check:
/// every command the controller published is finite and within its limits; a sample that
/// is not GOOD or not finite is never fed to the law (its command is flagged `HELD`);
/// every input refused is counted (`rejected_inputs` = held samples + refused setpoints);
/// the monitor takes every sample and command without a panic; every value the watchdog
/// applies is finite and within the actuator's range, and every non-finite command offered
/// is counted as rejected.
pub fn check(feed: Feed) {
    let Feed {
        batches,
        setpoints,
        offered,
    } = feed;
    let mut bus = Bus {
        batches,
        setpoints,
        ..Bus::default()
    };
    // As many setpoint batches as sample batches: the loop drains one of each per wake-up.
    bus.setpoints.resize(bus.batches.len(), Vec::new());
    let sent: Vec<SensorSample> = bus.batches.iter().flatten().copied().collect();

    let clock = ManualClock::new(0);
    let fake = Fake(Rc::new(RefCell::new(bus)), clock.clone());
    let probe = fake.clone();
    let stop = Box::new(move || probe.0.borrow().batches.is_empty());
    let mut lp = ControlLoop::new(
        controller(),
        Wake::Event,
        0,
        fake.clone(),
        fake.clone(),
        clock,
        stop,
    );
    lp.run().expect("the fake transport never fails");
    let counters = lp.counters();
    drop(lp);
    let commands = std::mem::take(&mut fake.0.borrow_mut().commands);
    let given = std::mem::take(&mut fake.0.borrow_mut().given);
    assert!(commands.len() <= sent.len(), "more commands than samples");
    assert_eq!(counters.iterations, commands.len() as u64);
    let mut held = 0;
    for c in &commands {
        assert!(
            c.u.is_finite() && (U_MIN..=U_MAX).contains(&c.u),
            "command u = {} for tick {} outside [{U_MIN}, {U_MAX}]",
            c.u,
            c.k
        );
        assert!(c.du.is_finite(), "command du = {} for tick {}", c.du, c.k);
        held += u64::from(c.flags & command_flags::HELD != 0);
        if let Some(s) = sent.iter().find(|s| s.k == c.k)
            && sent.iter().filter(|s| s.k == c.k).count() == 1
            && !(s.quality == quality::GOOD && s.y.is_finite())
        {
            assert!(
                c.flags & command_flags::HELD != 0,
                "a bad sample (quality {}, y {}) was fed to the law",
                s.quality,
                s.y
            );
        }
    }
    let law = controller();
    let refused = given
        .iter()
        .filter(|sp| !law.accepts_setpoint(sp.value))
        .count() as u64;
    assert_eq!(
        counters.rejected_inputs,
        held + refused,
        "refused inputs not counted: {held} held samples, {refused} refused setpoints"
    );

    // The monitor records whatever came, and summarizes it.
    let mut rec = monitor_recorder();
    for s in &sent {
        rec.on_sensor(s);
    }
    for c in &commands {
        rec.on_command(c);
    }
    for sp in &given {
        rec.on_setpoint(sp);
    }
    let _ = (
        rec.indices(),
        rec.services(),
        rec.lost_ranges(),
        rec.quality(),
    );
    let _ = (
        rec.loop_counts(),
        rec.wake_gaps(),
        rec.latencies().clone(),
        rec.lost_samples(),
    );
    let _ = rec.take_rows();

    let mut dog = Watchdog::new(Default::default(), U_MIN, U_MAX, 0.0);
    let mut last = 0.0;
    let non_finite = offered
        .iter()
        .filter(|u| u.is_some_and(|u| !u.is_finite()))
        .count() as u64;
    for (k, u) in offered.into_iter().enumerate() {
        let d = dog.decide(k as u64, u, last);
        assert!(
            d.u.is_finite() && (U_MIN..=U_MAX).contains(&d.u),
            "the watchdog applied {} for the command {u:?}",
            d.u
        );
        last = d.u;
    }
    assert_eq!(dog.counters().rejected, non_finite);
}

/// The monitor's recorder for the scenario under test.
fn monitor_recorder() -> hil_monitor::Recorder {
    let sc = Scenario::from_toml_str(SCENARIO, "received").expect("valid");
    hil_monitor::Recorder::new(
        hil_monitor::RecorderConfig::new(sc.ts, hil_controller::phi_params(&sc))
            .with_period_ns(Some(1_000_000)),
    )
}
