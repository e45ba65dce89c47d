"""The four samples of a stack, as ``ctypes.Structure`` mirrors of ``common/src/samples.rs``.

Plain ``#[repr(C)]`` data on the Rust side: the field order, the C types and therefore the
offsets, the size and the alignment of every mirror here equal the Rust struct's
(``python -m hil.layout`` prints them for a Rust test to compare with ``offset_of!``). Each
mirror's ``type_name()`` returns the name the Rust struct pins with
``#[type_name("hil::...")]``: iceoryx2 compares that name, the size and the alignment when
a service is opened.

Every sample carries its publisher's sequence number ``seq`` (0, 1, 2, ... per publisher;
a gap is a lost sample). Time stamps are CLOCK_MONOTONIC nanoseconds
(``time.clock_gettime_ns(time.CLOCK_MONOTONIC)``); ``compute_ns`` is a duration.
"""

from __future__ import annotations

import ctypes
from typing import ClassVar

u64 = ctypes.c_uint64
u32 = ctypes.c_uint32
f64 = ctypes.c_double


class Quality:
    """Quality bits of a :class:`SensorSample` (``quality``)."""

    GOOD: ClassVar[int] = 0
    """The measurement is valid."""
    BAD_READ: ClassVar[int] = 1 << 0
    """The read failed or timed out; ``y`` repeats the last good value and must not be acted on."""
    OUT_OF_RANGE: ClassVar[int] = 1 << 1
    """The value was outside its configured physical bounds or not finite."""
    DIVERGED: ClassVar[int] = 1 << 2
    """The plant state diverged; the run stops."""


class SensorFlags:
    """Loop bits of a :class:`SensorSample` (``flags``)."""

    DEADLINE_MISSED: ClassVar[int] = 1 << 0
    """The command for tick k−1 did not arrive by t_k − guard: the last command was held."""
    END_OF_RUN: ClassVar[int] = 1 << 1
    """Last sample of the scenario: processes finish after it."""
    SAFE_STATE: ClassVar[int] = 1 << 2
    """The watchdog holds the actuator in its safe state."""
    SKIPPED_BEFORE: ClassVar[int] = 1 << 3
    """The plant skipped overdue ticks before this one (``overrun = "skip"``)."""


class CommandFlags:
    """Bits of an :class:`ActuatorCommand` (``flags``)."""

    HELD: ClassVar[int] = 1 << 0
    """The controller held its output (bad-quality input or re-entry)."""
    SATURATED: ClassVar[int] = 1 << 1
    """The output was clamped by the actuator limits."""
    SETPOINT: ClassVar[int] = 1 << 2
    """The first command computed with a live setpoint (``y_r`` is its value)."""
    SETPOINT_REFUSED: ClassVar[int] = 1 << 3
    """A live setpoint received since the last command was refused (``y_r`` is the
    reference still tracked)."""


class SetpointHold:
    """How long a live :class:`Setpoint` holds (its ``hold`` field)."""

    UNTIL_NEXT_STEP: ClassVar[int] = 0
    """Until the scenario's next reference step, which then applies as scheduled."""
    FOR_GOOD: ClassVar[int] = 1
    """For the rest of the run: the scenario's later steps are overridden."""


class StatsSource:
    """Which process a :class:`Stats` sample comes from (``source``)."""

    PLANT: ClassVar[int] = 1
    CONTROLLER: ClassVar[int] = 2


class OverrunCode:
    """The plant's overrun policy as carried in ``Stats.overrun_policy``."""

    NONE: ClassVar[int] = 0
    CATCH_UP: ClassVar[int] = 1
    SKIP: ClassVar[int] = 2
    SLIP: ClassVar[int] = 3


class StatsPolicy:
    """``Stats.rt_policy`` values: the scheduling policy a process runs with."""

    NOT_REPORTED: ClassVar[int] = 0
    OTHER: ClassVar[int] = 1
    FIFO: ClassVar[int] = 2
    RR: ClassVar[int] = 3


class SensorSample(ctypes.Structure):
    """y(k), published by the plant at tick k.

    ``seq``: publisher sequence number; ``k``: tick; ``t_sched_ns``: scheduled tick time
    t_k = t_0 + k·T, ns (0 in lockstep); ``t_pub_ns``: actual publish time, ns;
    ``cmd_arrival_ns``: arrival at the plant of the command applied over [t_{k−1}, t_k], ns
    (0 if none); ``y``: measured output y(k), units of y; ``u_applied``: u(k−1), the input
    applied over the last period, units of u; ``quality``: :class:`Quality` bits;
    ``flags``: :class:`SensorFlags` bits.
    """

    _fields_ = [
        ("seq", u64),
        ("k", u64),
        ("t_sched_ns", u64),
        ("t_pub_ns", u64),
        ("cmd_arrival_ns", u64),
        ("y", f64),
        ("u_applied", f64),
        ("quality", u32),
        ("flags", u32),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust type name pinned for the iceoryx2 type check."""
        return "hil::SensorSample"


class ActuatorCommand(ctypes.Structure):
    """u(k), published by the controller in answer to sensor sample k; applied at t_{k+1}.

    ``seq``: publisher sequence number; ``k``: the tick answered; ``t_recv_ns``: when the
    controller took sensor sample k, ns; ``compute_ns``: cost of the law's iteration, ns
    (a duration); ``t_send_ns``: when the command was published, ns; ``u``: control u(k),
    units of u; ``du``: Δu(k) = u(k) − u(k−1); ``y_r``: the reference y_r(k) tracked, units
    of y; ``flags``: :class:`CommandFlags` bits; ``_pad``: padding to 8 bytes.
    """

    _fields_ = [
        ("seq", u64),
        ("k", u64),
        ("t_recv_ns", u64),
        ("compute_ns", u64),
        ("t_send_ns", u64),
        ("u", f64),
        ("du", f64),
        ("y_r", f64),
        ("flags", u32),
        ("_pad", u32),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust type name pinned for the iceoryx2 type check."""
        return "hil::ActuatorCommand"


class Setpoint(ctypes.Structure):
    """A live setpoint change (from ``hil setpoint``).

    ``seq``: publisher sequence number; ``t_ns``: when it was sent, ns; ``value``: the new
    reference, units of y; ``hold``: :class:`SetpointHold` value.
    """

    _fields_ = [
        ("seq", u64),
        ("t_ns", u64),
        ("value", f64),
        ("hold", u64),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust type name pinned for the iceoryx2 type check."""
        return "hil::Setpoint"


class Stats(ctypes.Structure):
    """Periodic counters of one process (about once a second, and once at exit).

    The controller fills ``t_ns`` (ns), ``k`` (last tick answered), ``iterations``,
    ``rejected_inputs``, ``lost_inputs`` (sensor samples missing in sequence gaps),
    ``compute_ns_max`` (largest law cost, ns), ``source`` (:class:`StatsSource`),
    ``final_sample`` (1 at exit) and the ``rt_*`` fields (``rt_cpus_mask``: bit i = CPU i;
    ``rt_timer_slack_ns``: ns; ``rt_policy``: :class:`StatsPolicy`; ``rt_priority``;
    ``rt_memory_locked``: 1 if locked). The other counters are the plant's.
    """

    _fields_ = [
        ("seq", u64),
        ("t_ns", u64),
        ("k", u64),
        ("iterations", u64),
        ("deadline_misses", u64),
        ("stale_commands", u64),
        ("rejected_inputs", u64),
        ("lost_inputs", u64),
        ("compute_ns_max", u64),
        ("last_miss_ns", u64),
        ("watchdog_trips", u64),
        ("safe_periods", u64),
        ("clamped_commands", u64),
        ("misses_plant_late", u64),
        ("misses_command_late", u64),
        ("host_stalls", u64),
        ("stall_longest_ns", u64),
        ("stall_total_ns", u64),
        ("skipped_ticks", u64),
        ("safe_u", f64),
        ("overrun_policy", u32),
        ("_pad", u32),
        ("source", u32),
        ("final_sample", u32),
        ("rt_cpus_mask", u64),
        ("rt_timer_slack_ns", u64),
        ("rt_policy", u32),
        ("rt_priority", u32),
        ("rt_memory_locked", u32),
        ("_rt_pad", u32),
    ]

    @staticmethod
    def type_name() -> str:
        """The Rust type name pinned for the iceoryx2 type check."""
        return "hil::Stats"


ALL_SAMPLES: tuple[type[ctypes.Structure], ...] = (SensorSample, ActuatorCommand, Setpoint, Stats)
"""Every sample mirror, in the order of ``common/src/samples.rs``."""

RUST_SIZES: dict[str, int] = {
    "hil::SensorSample": 64,
    "hil::ActuatorCommand": 72,
    "hil::Setpoint": 32,
    "hil::Stats": 208,
}
"""The sizes ``samples_are_plain_data_of_fixed_size`` asserts on the Rust side, bytes."""


def copy_of(cls: type[ctypes.Structure], address: int) -> ctypes.Structure:
    """A private copy of the ``cls`` payload at ``address`` (a sample's ``payload_ptr``),
    so that the shared-memory slot can be released at once."""
    value = cls()
    ctypes.memmove(ctypes.byref(value), address, ctypes.sizeof(cls))
    return value
