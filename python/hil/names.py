"""Service names, iceoryx2 domain and QoS of one stack (``common/src/services.rs``).

Every name derives from one stack name: stack ``demo`` has the services
``hil/demo/sensor``, ``sensor_event``, ``command``, ``command_event``, ``setpoint``,
``stats`` and one readiness mark per process, ``hil/demo/ready/<role>``. Each stack lives
in an iceoryx2 domain of its own: file prefix ``hil_<domain>_`` and root path
``/tmp/hil-iox/<domain>/``, where the domain is the stack name, or ``<stack>@<host>`` for
one host's part of a stack split across hosts. The service names use the stack name only.

The QoS of every publish-subscribe service is fixed (:class:`Qos`) and used by every
process: a service opened with other values than it was created with fails to open. This
module imports nothing of iceoryx2.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from typing import ClassVar

from .errors import ArgumentError

MAX_STACK_NAME_LEN = 48
"""Longest accepted stack (or host) name, characters."""

IOX_ROOT = "/tmp/hil-iox"
"""Root under which each stack's iceoryx2 root path lives (``<ROOT>/<domain>/``)."""

WATCHED_SUBSCRIBERS = 8
"""Subscribers admitted at once on ``sensor``, ``command`` and ``stats``."""

_NAME_CHAR = re.compile(r"[A-Za-z0-9_-]")


def validate_stack_name(name: str) -> None:
    """Refuse (:class:`ArgumentError`) a name that is empty, longer than
    :data:`MAX_STACK_NAME_LEN` characters or holds a character outside ``[A-Za-z0-9_-]``;
    the messages are those of the Rust ``StackNameError``."""
    if not name:
        raise ArgumentError(f"stack name `{name}` is empty")
    if len(name) > MAX_STACK_NAME_LEN:
        raise ArgumentError(
            f"stack name `{name}` is {len(name)} characters long; "
            f"at most {MAX_STACK_NAME_LEN} are allowed"
        )
    for ch in name:
        if not (ch.isascii() and _NAME_CHAR.fullmatch(ch)):
            raise ArgumentError(
                f"stack name `{name}` contains `{ch}`; only ASCII letters, digits, `_` and "
                "`-` are allowed"
            )


@dataclass(frozen=True)
class Qos:
    """Publish-subscribe QoS of one service: publishers and subscribers admitted at once,
    samples kept for late subscribers, per-subscriber queue (samples). Safe overflow stays
    on (iceoryx2's default) everywhere."""

    max_publishers: int
    max_subscribers: int
    history_size: int
    subscriber_buffer: int

    SENSOR: ClassVar[Qos]
    COMMAND: ClassVar[Qos]
    SETPOINT: ClassVar[Qos]
    STATS: ClassVar[Qos]


Qos.SENSOR = Qos(1, WATCHED_SUBSCRIBERS, 16, 4096)
"""Sensor samples: one plant, a 16-sample history (a restarted controller re-enters from
it), 4096 samples of queue (the monitor may create it with more)."""
Qos.COMMAND = Qos(1, WATCHED_SUBSCRIBERS, 0, 4096)
"""Commands: exactly one controller may drive the plant (a second publisher is refused)."""
Qos.SETPOINT = Qos(4, 4, 0, 64)
"""Setpoints: a few short-lived ``hil setpoint`` processes at a time."""
Qos.STATS = Qos(4, WATCHED_SUBSCRIBERS, 0, 256)
"""Stats: plant and controller (and spares), about one sample per second each."""


@dataclass(frozen=True)
class StackNames:
    """All names of one stack, or of one host's part of it (``stack@host``)."""

    stack: str
    host: str | None = None

    @staticmethod
    def parse(arg: str) -> StackNames:
        """From a ``--stack`` argument: ``rig1`` or ``rig1@sim-pc`` (both names checked)."""
        if "@" in arg:
            stack, host = arg.split("@", 1)
            validate_stack_name(stack)
            validate_stack_name(host)
            return StackNames(stack, host)
        validate_stack_name(arg)
        return StackNames(arg)

    @property
    def domain(self) -> str:
        """The iceoryx2 domain's name: the stack, or ``<stack>@<host>``."""
        return self.stack if self.host is None else f"{self.stack}@{self.host}"

    @property
    def arg(self) -> str:
        """What a process is given as ``--stack``."""
        return self.domain

    def service(self, relative: str) -> str:
        """Full service name of a relative one: ``sensor`` gives ``hil/<stack>/sensor``."""
        return f"hil/{self.stack}/{relative}"

    @property
    def sensor(self) -> str:
        return self.service("sensor")

    @property
    def sensor_event(self) -> str:
        return self.service("sensor_event")

    @property
    def command(self) -> str:
        return self.service("command")

    @property
    def command_event(self) -> str:
        return self.service("command_event")

    @property
    def setpoint(self) -> str:
        return self.service("setpoint")

    @property
    def stats(self) -> str:
        return self.service("stats")

    def ready(self, role: str) -> str:
        """The readiness mark of process ``role``: ``hil/<stack>/ready/<role>``."""
        return self.service(f"ready/{role}")

    @property
    def iox_prefix(self) -> str:
        """iceoryx2 file prefix: ``hil_<domain>_`` (every file the stack leaves in /dev/shm)."""
        return f"hil_{self.domain}_"

    @property
    def iox_root_path(self) -> str:
        """iceoryx2 root path: ``/tmp/hil-iox/<domain>/``."""
        return f"{IOX_ROOT}/{self.domain}/"
