//! The transports `hil bench loop` compares.

use clap::ValueEnum;
use serde::Serialize;

/// One way of carrying the round trip plant → controller → plant between two processes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, ValueEnum, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// The stack's default path: the plant side waits as `hil-plant` does (WaitSet on the
    /// command event), the controller side is `hil_controller::process::ControlLoop` itself
    /// with `--wake event` (the sensor listener alone, no WaitSet). The reference (1).
    IoxStack,
    /// The stack's types with busy polling on both sides (the controller's `ControlLoop`
    /// with `--wake busy`).
    IoxStackBusy,
    /// Bare iceoryx2 ping-pong, raw API, pub-sub + event + WaitSet, no controller: the floor.
    IoxBare,
    /// Bare iceoryx2, each side sleeps in `Listener::timed_wait` (no WaitSet), no controller.
    IoxBareListener,
    /// Bare iceoryx2 over the semaphore-in-shared-memory event variant, `blocking_wait`,
    /// no controller.
    IoxSemaphore,
    /// Two futex words in a shared mapping carrying the samples: the sleeping floor.
    Futex,
    /// UDP on 127.0.0.1, blocking `recv`.
    UdpBlocking,
    /// UDP on 127.0.0.1, non-blocking `recv` in a spin loop.
    UdpSpin,
    /// Unix datagram socket in a temp dir, blocking `recv`.
    UdsBlocking,
    /// Unix datagram socket, non-blocking `recv` in a spin loop.
    UdsSpin,
}

impl Mode {
    /// Every mode, in table order; the reference first.
    pub const ALL: [Mode; 10] = [
        Mode::IoxStack,
        Mode::IoxStackBusy,
        Mode::IoxBare,
        Mode::IoxBareListener,
        Mode::IoxSemaphore,
        Mode::Futex,
        Mode::UdpBlocking,
        Mode::UdpSpin,
        Mode::UdsBlocking,
        Mode::UdsSpin,
    ];

    /// The command-line name (`iox-stack`, ...).
    pub fn name(self) -> String {
        self.to_possible_value()
            .map(|v| v.get_name().to_string())
            .unwrap_or_default()
    }

    /// Whether the pong side runs `Controller::step` (the bare iceoryx2 floors do not: they
    /// echo `u_applied`).
    pub fn runs_controller(self) -> bool {
        !matches!(
            self,
            Mode::IoxBare | Mode::IoxBareListener | Mode::IoxSemaphore
        )
    }

    /// Whether both sides poll instead of sleeping (each takes a whole core).
    pub fn spins(self) -> bool {
        matches!(self, Mode::IoxStackBusy | Mode::UdpSpin | Mode::UdsSpin)
    }

    /// One line for the tables.
    pub fn describe(self) -> &'static str {
        match self {
            Mode::IoxStack => {
                "stack: the controller's own loop, sensor listener waited on alone (default path)"
            }
            Mode::IoxStackBusy => "stack: the controller's own loop, busy polling",
            Mode::IoxBare => "bare iceoryx2, event + WaitSet, no controller",
            Mode::IoxBareListener => "bare iceoryx2, Listener::timed_wait, no controller",
            Mode::IoxSemaphore => "bare iceoryx2, semaphore event variant, no controller",
            Mode::Futex => "futex words + samples in shared memory",
            Mode::UdpBlocking => "UDP loopback, blocking",
            Mode::UdpSpin => "UDP loopback, non-blocking spin",
            Mode::UdsBlocking => "Unix datagram socket, blocking",
            Mode::UdsSpin => "Unix datagram socket, non-blocking spin",
        }
    }
}
