//! Service names and the iceoryx2 isolation of one stack.
//!
//! Every name derives from one stack name: `StackNames::new("demo")` gives
//! `hil/demo/sensor`, `hil/demo/sensor_event`, `hil/demo/command`, `hil/demo/command_event`,
//! `hil/demo/setpoint`, `hil/demo/stats` and one readiness mark per process,
//! `hil/demo/ready/<role>`. On top of the names, each stack gets its own iceoryx2 domain
//! ([`StackNames::iceoryx_config`], built in `transport`, the module that names iceoryx2
//! types): the `global.prefix` (all files in /dev/shm and the root path) and the root path
//! are derived from the stack name, so two stacks on one host never see each other, even
//! with identical service names.
//!
//! The QoS of every service is fixed here ([`Qos`]) and used by every process, because
//! opening a service with other values than it was created with fails.

use thiserror::Error;

/// Longest accepted stack name, characters.
pub const MAX_STACK_NAME_LEN: usize = 48;

/// Root under which each stack's iceoryx2 root path lives (`<ROOT>/<stack>/`).
pub const IOX_ROOT: &str = "/tmp/hil-iox";

/// A stack name that cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum StackNameError {
    /// Empty name.
    #[error("stack name `{0}` is empty")]
    Empty(String),
    /// Longer than [`MAX_STACK_NAME_LEN`].
    #[error(
        "stack name `{value}` is {len} characters long; at most {MAX_STACK_NAME_LEN} are allowed"
    )]
    TooLong {
        /// The rejected name.
        value: String,
        /// Its length.
        len: usize,
    },
    /// A character outside `[A-Za-z0-9_-]`.
    #[error(
        "stack name `{value}` contains `{ch}`; only ASCII letters, digits, `_` and `-` are allowed"
    )]
    BadChar {
        /// The rejected name.
        value: String,
        /// The first offending character.
        ch: char,
    },
}

/// The messaging pattern of a service (iceoryx2 keeps both kinds apart under one name).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Pattern {
    /// Publish-subscribe: typed samples.
    PublishSubscribe,
    /// Event: wake-ups only.
    Event,
}

/// One service of a stack, named relative to the stack.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ServiceId {
    /// [`crate::samples::SensorSample`] from the plant.
    Sensor,
    /// "A sensor sample was sent" (plant → controller, monitor).
    SensorEvent,
    /// [`crate::samples::ActuatorCommand`] from the controller.
    Command,
    /// "A command was sent" (controller → plant, monitor).
    CommandEvent,
    /// [`crate::samples::Setpoint`] from `hil setpoint`.
    Setpoint,
    /// [`crate::samples::Stats`] from plant and controller.
    Stats,
    /// Readiness mark of one process (an event service that lives as long as the process
    /// holds it): `ready/<role>`.
    Ready(String),
}

impl ServiceId {
    /// Name relative to the stack, as written in launch files (`sensor`, `ready/plant`).
    pub fn relative_name(&self) -> String {
        match self {
            ServiceId::Sensor => "sensor".into(),
            ServiceId::SensorEvent => "sensor_event".into(),
            ServiceId::Command => "command".into(),
            ServiceId::CommandEvent => "command_event".into(),
            ServiceId::Setpoint => "setpoint".into(),
            ServiceId::Stats => "stats".into(),
            ServiceId::Ready(role) => format!("ready/{role}"),
        }
    }

    /// Parse a relative name; `None` if it names no service of a stack.
    pub fn parse(s: &str) -> Option<Self> {
        Some(match s {
            "sensor" => ServiceId::Sensor,
            "sensor_event" => ServiceId::SensorEvent,
            "command" => ServiceId::Command,
            "command_event" => ServiceId::CommandEvent,
            "setpoint" => ServiceId::Setpoint,
            "stats" => ServiceId::Stats,
            other => {
                let role = other.strip_prefix("ready/")?;
                validate_stack_name(role).ok()?;
                ServiceId::Ready(role.into())
            }
        })
    }

    /// Publish-subscribe or event.
    pub fn pattern(&self) -> Pattern {
        match self {
            ServiceId::SensorEvent | ServiceId::CommandEvent | ServiceId::Ready(_) => {
                Pattern::Event
            }
            _ => Pattern::PublishSubscribe,
        }
    }

    /// The QoS of a publish-subscribe service (`None` for events).
    pub fn qos(&self) -> Option<Qos> {
        match self {
            ServiceId::Sensor => Some(Qos::SENSOR),
            ServiceId::Command => Some(Qos::COMMAND),
            ServiceId::Setpoint => Some(Qos::SETPOINT),
            ServiceId::Stats => Some(Qos::STATS),
            _ => None,
        }
    }
}

/// Subscribers admitted at once on `sensor`, `command` and `stats`: the loop's own two
/// (controller and monitor on `sensor`, plant and monitor on `command`) and six more,
/// shared by the watchers (`hil top`, `hil ls`, the progress line of `hil run`), a
/// restarting controller while the killed one's slot is still taken and a `hil setpoint`
/// waiting for its change on `command`. Each slot sizes the publisher's data segment by one
/// more subscriber queue, mapped but touched only as far as that subscriber falls behind
/// (see [`MAX_MONITOR_QUEUE`]). One more is refused with
/// `TransportError::SubscriberLimit`, which names the service and this limit.
pub const WATCHED_SUBSCRIBERS: usize = 8;

/// Publish-subscribe QoS of one service, fixed for every process of every stack.
///
/// Safe overflow stays on (iceoryx2's default) everywhere: a publisher never blocks on a
/// slow subscriber; a subscriber that falls further behind than its buffer loses the
/// oldest samples, which shows as a sequence gap.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Qos {
    /// Publishers admitted at once.
    pub max_publishers: usize,
    /// Subscribers admitted at once.
    pub max_subscribers: usize,
    /// Samples kept for late subscribers (a restarted controller rebuilds its memory), and
    /// what a subscriber other than the monitor takes; the monitor creates `sensor` and
    /// `command` with more ([`monitor_history`]) and `stats` with
    /// [`MONITOR_STATS_HISTORY`].
    pub history_size: usize,
    /// Per-subscriber queue, samples.
    pub subscriber_buffer: usize,
}

impl Qos {
    /// Sensor samples: one plant; a 16-sample history; 4096 samples of queue by default
    /// (the monitor creates the service first, with the larger queue its stall tolerance
    /// needs: [`monitor_queue`]; the other processes require at least this much).
    pub const SENSOR: Qos = Qos {
        max_publishers: 1,
        max_subscribers: WATCHED_SUBSCRIBERS,
        history_size: 16,
        subscriber_buffer: 4096,
    };
    /// Commands: exactly one controller may drive the plant (a second publisher is refused).
    pub const COMMAND: Qos = Qos {
        max_publishers: 1,
        max_subscribers: WATCHED_SUBSCRIBERS,
        history_size: 0,
        subscriber_buffer: 4096,
    };
    /// Setpoints: a few short-lived `hil setpoint` processes at a time.
    pub const SETPOINT: Qos = Qos {
        max_publishers: 4,
        max_subscribers: 4,
        history_size: 0,
        subscriber_buffer: 64,
    };
    /// Stats: plant and controller (and spares), about one sample per second each.
    pub const STATS: Qos = Qos {
        max_publishers: 4,
        max_subscribers: WATCHED_SUBSCRIBERS,
        history_size: 0,
        subscriber_buffer: 256,
    };
}

/// Largest sensor or command queue the monitor may ask for, samples. A publisher's data
/// segment holds [`WATCHED_SUBSCRIBERS`] subscribers' queues: about 124 B of shared memory
/// per sample of queue and subscriber slot (measured with 4 slots: 5.0 MB for the sensor
/// service at 10,064 samples; with 8, 10.0 MB), so at most ~64 MiB per service, mapped but
/// touched only as far as a stall fills it.
pub const MAX_MONITOR_QUEUE: usize = 65_536;

/// Samples added to the queue beyond `tolerance / period` (the drain after a wake-up, the
/// rounding of the period).
pub const MONITOR_QUEUE_MARGIN: usize = 64;

/// A stall tolerance the queue limit cannot hold at the run's period.
#[derive(Debug, Clone, PartialEq, Error)]
#[error(
    "field `monitor.stall_tolerance_s` = {tolerance_s}: needs a queue of {needed} samples at the run's period of {period_s} s; at most {MAX_MONITOR_QUEUE} samples are allowed (MAX_MONITOR_QUEUE, {max_s:.3} s at this period): lower it or run slower"
)]
pub struct MonitorQueueError {
    /// The tolerance asked for, s.
    pub tolerance_s: f64,
    /// The wall-clock period, s.
    pub period_s: f64,
    /// The queue it would take, samples.
    pub needed: u64,
    /// The longest tolerance the limit allows at this period, s.
    pub max_s: f64,
}

/// The monitor's queue on `sensor` and `command`, samples: enough for `spec`'s stall
/// tolerance at the wall-clock `period_s` (`None` in lockstep, where the queue stays
/// [`Qos::SENSOR`]'s), never less than the services' default, at most
/// [`MAX_MONITOR_QUEUE`]. The default tolerance is cut to the limit; one written in the
/// scenario is refused beyond it.
pub fn monitor_queue(
    spec: &crate::scenario::MonitorSpec,
    period_s: Option<f64>,
) -> Result<usize, MonitorQueueError> {
    let floor = Qos::SENSOR
        .subscriber_buffer
        .max(Qos::COMMAND.subscriber_buffer);
    let Some(period_s) = period_s.filter(|p| p.is_finite() && *p > 0.0) else {
        return Ok(floor);
    };
    let tolerance_s = spec
        .stall_tolerance_s
        .unwrap_or(crate::scenario::DEFAULT_STALL_TOLERANCE_S);
    let needed = (tolerance_s / period_s).ceil() as u64 + MONITOR_QUEUE_MARGIN as u64;
    if needed > MAX_MONITOR_QUEUE as u64 {
        if spec.stall_tolerance_s.is_none() {
            return Ok(MAX_MONITOR_QUEUE);
        }
        return Err(MonitorQueueError {
            tolerance_s,
            period_s,
            needed,
            max_s: (MAX_MONITOR_QUEUE - MONITOR_QUEUE_MARGIN) as f64 * period_s,
        });
    }
    Ok((needed as usize).max(floor))
}

/// How long a killed monitor may take to be back without losing a sample, s: `hil run`
/// restarts it after a back-off of 0.1 s that doubles with every restart (0.1, 0.2,
/// 0.4 s, ...), and a monitor takes about 0.1–0.3 s to start and subscribe. The sensor
/// and command services keep this much history (plus a batch of the monitor and a margin,
/// [`monitor_history`]), which a restarted monitor takes.
pub const MONITOR_RESTART_S: f64 = 2.0;

/// Longest time between two wake-ups of the monitor, s: what it takes from the services in
/// one batch and then writes (`hil_monitor::source::BATCH`).
pub const MONITOR_BATCH_S: f64 = 0.1;

/// Stats samples kept for a restarted monitor, per publisher (each sends about one a
/// second, and one at its end).
pub const MONITOR_STATS_HISTORY: usize = 4;

/// The queue and the history a subscriber asks of a publish-subscribe service.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Depth {
    /// Its queue, samples (the service must hold at least this).
    pub queue: usize,
    /// The history it takes when it connects, samples: at most the service's (a service
    /// created with less gives what it has) and at most `queue`.
    pub history: usize,
}

/// The history the monitor takes from `sensor` and `command` (and creates them with), samples:
/// [`MONITOR_RESTART_S`] + [`MONITOR_BATCH_S`] at the wall-clock `period_s`, plus
/// [`MONITOR_QUEUE_MARGIN`], at least [`Qos::SENSOR`]'s 16 and at most its `queue`
/// ([`monitor_queue`]). In lockstep (`None`), where the tick rate is the host's, the whole
/// queue.
pub fn monitor_history(queue: usize, period_s: Option<f64>) -> usize {
    let Some(period_s) = period_s.filter(|p| p.is_finite() && *p > 0.0) else {
        return queue;
    };
    let needed =
        ((MONITOR_RESTART_S + MONITOR_BATCH_S) / period_s).ceil() as usize + MONITOR_QUEUE_MARGIN;
    needed.max(Qos::SENSOR.history_size).min(queue)
}

/// Check a stack name: non-empty, at most [`MAX_STACK_NAME_LEN`] characters of `[A-Za-z0-9_-]`.
pub fn validate_stack_name(name: &str) -> Result<(), StackNameError> {
    if name.is_empty() {
        return Err(StackNameError::Empty(name.into()));
    }
    let len = name.chars().count();
    if len > MAX_STACK_NAME_LEN {
        return Err(StackNameError::TooLong {
            value: name.into(),
            len,
        });
    }
    if let Some(ch) = name
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_' || *c == '-'))
    {
        return Err(StackNameError::BadChar {
            value: name.into(),
            ch,
        });
    }
    Ok(())
}

/// All names of one stack.
///
/// A stack split across hosts (`hil run rig.toml --host sim-pc`) keeps its service names
/// (`hil/<stack>/…`, also the Zenoh key expressions between the hosts) but each host's part
/// gets an iceoryx2 domain of its own, `<stack>@<host>`: two hosts' parts run on one
/// machine (tests, a rehearsal) never meet in shared memory, only over the bridge. Every
/// process takes the host in its `--stack` argument (`--stack rig1@sim-pc`, see
/// [`StackNames::arg`]).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct StackNames {
    stack: String,
    host: Option<String>,
}

impl StackNames {
    /// Names of stack `stack`, or of the part on one host with `stack@host` (both names
    /// validated, see [`validate_stack_name`]).
    pub fn new(stack: &str) -> Result<Self, StackNameError> {
        match stack.split_once('@') {
            Some((s, h)) => Self::on_host(s, h),
            None => {
                validate_stack_name(stack)?;
                Ok(Self {
                    stack: stack.into(),
                    host: None,
                })
            }
        }
    }

    /// Names of the part of stack `stack` that runs on host `host`.
    pub fn on_host(stack: &str, host: &str) -> Result<Self, StackNameError> {
        validate_stack_name(stack)?;
        validate_stack_name(host)?;
        Ok(Self {
            stack: stack.into(),
            host: Some(host.into()),
        })
    }

    /// The stack name (without the host).
    pub fn stack(&self) -> &str {
        &self.stack
    }

    /// The host this part of the stack runs on, if the stack is split across hosts.
    pub fn host(&self) -> Option<&str> {
        self.host.as_deref()
    }

    /// What a process is given as `--stack`: `rig1`, or `rig1@sim-pc` for one host's part.
    pub fn arg(&self) -> String {
        self.domain()
    }

    /// The iceoryx2 domain's name: the stack, or `<stack>@<host>`.
    fn domain(&self) -> String {
        match &self.host {
            Some(h) => format!("{}@{h}", self.stack),
            None => self.stack.clone(),
        }
    }

    /// Full service name, e.g. `hil/demo/sensor`.
    pub fn service(&self, id: &ServiceId) -> String {
        format!("hil/{}/{}", self.stack, id.relative_name())
    }

    /// `hil/<stack>/sensor`.
    pub fn sensor(&self) -> String {
        self.service(&ServiceId::Sensor)
    }
    /// `hil/<stack>/sensor_event`.
    pub fn sensor_event(&self) -> String {
        self.service(&ServiceId::SensorEvent)
    }
    /// `hil/<stack>/command`.
    pub fn command(&self) -> String {
        self.service(&ServiceId::Command)
    }
    /// `hil/<stack>/command_event`.
    pub fn command_event(&self) -> String {
        self.service(&ServiceId::CommandEvent)
    }
    /// `hil/<stack>/setpoint`.
    pub fn setpoint(&self) -> String {
        self.service(&ServiceId::Setpoint)
    }
    /// `hil/<stack>/stats`.
    pub fn stats(&self) -> String {
        self.service(&ServiceId::Stats)
    }

    /// iceoryx2 file prefix of this stack: `hil_<stack>_` (`hil_<stack>@<host>_` for one
    /// host's part). Every file the stack leaves in /dev/shm starts with it (CI and tests
    /// may delete `/dev/shm/<prefix>*` afterwards).
    pub fn iox_prefix(&self) -> String {
        format!("hil_{}_", self.domain())
    }

    /// iceoryx2 root path of this stack: `/tmp/hil-iox/<stack>/` (`<stack>@<host>/`).
    pub fn iox_root_path(&self) -> String {
        format!("{IOX_ROOT}/{}/", self.domain())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::SemanticString;

    #[test]
    fn the_monitor_queue_holds_its_tolerance_within_the_limit() {
        use crate::scenario::MonitorSpec;
        let default = MonitorSpec::default();
        // 10 s at 1 ms: 10,000 samples and the margin.
        assert_eq!(monitor_queue(&default, Some(0.001)), Ok(10_064));
        // Real time (0.3 s) and lockstep: the services' default queue.
        assert_eq!(monitor_queue(&default, Some(0.3)), Ok(4096));
        assert_eq!(monitor_queue(&default, None), Ok(4096));
        // The default is cut to the limit at very short periods ...
        assert_eq!(monitor_queue(&default, Some(1e-5)), Ok(MAX_MONITOR_QUEUE));
        // ... a written tolerance is refused there, naming field, value and limit.
        let asked = MonitorSpec {
            stall_tolerance_s: Some(100.0),
            ..MonitorSpec::default()
        };
        let e = monitor_queue(&asked, Some(0.001)).unwrap_err();
        assert_eq!(e.needed, 100_064);
        let msg = e.to_string();
        assert!(
            msg.contains("monitor.stall_tolerance_s` = 100")
                && msg.contains("65536")
                && msg.contains("65.472 s"),
            "{msg}"
        );
        let small = MonitorSpec {
            stall_tolerance_s: Some(8.0),
            ..MonitorSpec::default()
        };
        assert_eq!(monitor_queue(&small, Some(0.001)), Ok(8_064));
    }

    #[test]
    fn names_derive_from_the_stack() {
        let n = StackNames::new("demo").unwrap();
        assert_eq!(n.sensor(), "hil/demo/sensor");
        assert_eq!(n.sensor_event(), "hil/demo/sensor_event");
        assert_eq!(n.command(), "hil/demo/command");
        assert_eq!(n.command_event(), "hil/demo/command_event");
        assert_eq!(n.setpoint(), "hil/demo/setpoint");
        assert_eq!(n.stats(), "hil/demo/stats");
        assert_eq!(
            n.service(&ServiceId::Ready("plant".into())),
            "hil/demo/ready/plant"
        );
        let c = n.iceoryx_config();
        assert_eq!(c.global.prefix.as_bytes(), b"hil_demo_");
        assert_eq!(c.global.root_path().as_bytes(), b"/tmp/hil-iox/demo/");
    }

    #[test]
    fn a_hosts_part_keeps_the_service_names_in_a_domain_of_its_own() {
        let n = StackNames::new("rig1@sim-pc").unwrap();
        assert_eq!(n, StackNames::on_host("rig1", "sim-pc").unwrap());
        assert_eq!((n.stack(), n.host()), ("rig1", Some("sim-pc")));
        assert_eq!(n.sensor(), "hil/rig1/sensor");
        assert_eq!(n.arg(), "rig1@sim-pc");
        let c = n.iceoryx_config();
        assert_eq!(c.global.prefix.as_bytes(), b"hil_rig1@sim-pc_");
        assert_eq!(
            c.global.root_path().as_bytes(),
            b"/tmp/hil-iox/rig1@sim-pc/"
        );
        // Not inside the single-host stack's prefix (its cleanup never touches the part).
        assert!(
            !n.iox_prefix()
                .starts_with(&StackNames::new("rig1").unwrap().iox_prefix())
        );
        assert_eq!(StackNames::new("rig1").unwrap().arg(), "rig1");
        let e = StackNames::new("rig1@").unwrap_err();
        assert!(matches!(e, StackNameError::Empty(_)), "{e}");
        let e = StackNames::new("rig1@a@b").unwrap_err().to_string();
        assert!(e.contains('@'), "{e}");
    }

    #[test]
    fn bad_stack_names_are_named_in_the_error() {
        assert!(matches!(StackNames::new(""), Err(StackNameError::Empty(_))));
        let e = StackNames::new("a/b").unwrap_err().to_string();
        assert!(e.contains("`a/b`") && e.contains("`/`"), "{e}");
        let long = "x".repeat(MAX_STACK_NAME_LEN + 1);
        let e = StackNames::new(&long).unwrap_err().to_string();
        assert!(e.contains(&long) && e.contains("49"), "{e}");
        assert!(StackNames::new("t1234_two-stacks").is_ok());
    }

    #[test]
    fn relative_names_parse_back() {
        for id in [
            ServiceId::Sensor,
            ServiceId::SensorEvent,
            ServiceId::Command,
            ServiceId::CommandEvent,
            ServiceId::Setpoint,
            ServiceId::Stats,
            ServiceId::Ready("monitor".into()),
        ] {
            assert_eq!(ServiceId::parse(&id.relative_name()), Some(id));
        }
        assert_eq!(ServiceId::parse("sensors"), None);
        assert_eq!(ServiceId::parse("ready/"), None);
        assert_eq!(ServiceId::SensorEvent.pattern(), Pattern::Event);
        assert_eq!(ServiceId::Command.qos().unwrap().max_publishers, 1);
    }
}
