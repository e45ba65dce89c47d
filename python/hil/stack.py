"""The one module of this package that touches iceoryx2's services: the node of one
process on its stack's domain, and the stack's services opened exactly as the Rust
processes open them (``common/src/transport/``).

- The domain: iceoryx2's default configuration with the stack's file prefix and root path
  (:class:`~hil.names.StackNames`), service type IPC.
- The node: named for the role (``controller``), created with
  ``SignalHandlingMode.Disabled``: iceoryx2 installs no signal handler of its own, the
  process owns SIGINT and SIGTERM.
- Publish-subscribe services are opened with ``open_or_create`` and the :class:`Qos` of
  ``services.rs``; event services with iceoryx2's defaults. A :class:`Sender` publishes,
  then notifies; a :class:`Receiver` sleeps on its listener, then drains its subscriber.
- The readiness mark ``ready/<role>`` is an event service that exists while the process
  holds it (:meth:`Stack.announce_ready`).

Failures become :class:`~hil.errors.TransportError` with one clear line: a service whose
sample type differs names the type it carries and the one expected (read from the
service's details, :mod:`hil.service_info`), a second controller is told that the stack
already has one. Importing this module refuses any iceoryx2 but 0.10.0
(:mod:`hil.version`).
"""

from __future__ import annotations

import ctypes
import re
from typing import Generic, TypeVar

from .version import REQUIRED_ICEORYX2, require_iceoryx2

require_iceoryx2()

import iceoryx2 as iox  # noqa: E402 - only after the version check

from .errors import TransportError  # noqa: E402
from .names import Qos, StackNames  # noqa: E402
from .samples import ActuatorCommand, SensorSample, Setpoint, Stats, copy_of  # noqa: E402
from .service_info import TypeInfo, pubsub_info  # noqa: E402

__all__ = ["Qos", "StackNames", "Stack", "Sender", "Receiver", "ReadyMark", "domain_config"]

T = TypeVar("T", bound=ctypes.Structure)

_QOS_FIELDS = {
    "DoesNotSupportRequestedAmountOfPublishers": ("max_publishers", "max_publishers", "publishers"),
    "DoesNotSupportRequestedAmountOfSubscribers": ("max_subscribers", "max_subscribers", "subscribers"),
    "DoesNotSupportRequestedMinHistorySize": ("history_size", "history_size", "samples of history"),
    "DoesNotSupportRequestedMinBufferSize": ("subscriber_max_buffer_size", "subscriber_buffer", "samples of subscriber queue"),
}


def domain_config(names: StackNames) -> iox.config.Config:
    """iceoryx2's defaults (no config file) with the stack's prefix and root path."""
    c = iox.config.default()
    c.global_cfg.prefix = iox.FileName.new(names.iox_prefix)
    c.global_cfg.root_path = iox.Path.new(names.iox_root_path)
    return c


def _variant(e: BaseException) -> str:
    """The innermost error variant of an iceoryx2 exception: ``IncompatibleTypes`` of
    ``PublishSubscribeOpenError(IncompatibleTypes)``."""
    text = str(e.args[0]) if e.args else str(e)
    m = re.search(r"(\w+)\)*\s*$", text)
    return m[1] if m else text


class Sender(Generic[T]):
    """Publisher (+ notifier) of one service; stamps sequence numbers 0, 1, 2, ..."""

    def __init__(self, service: str, publisher: iox.Publisher, notifier: iox.Notifier | None) -> None:
        self.service = service
        self._publisher = publisher
        self._notifier = notifier
        self.next_seq = 0

    def send(self, value: T) -> int:
        """Stamp the next sequence number into ``value``, publish it, then notify the
        listeners. Returns the sequence number used."""
        seq = self.next_seq
        value.seq = seq  # type: ignore[attr-defined]
        try:
            self._publisher.send_copy(value)
        except Exception as e:  # noqa: BLE001 - iceoryx2's errors carry their variant only
            raise TransportError(f"cannot send on `{self.service}`: {e}") from None
        self.next_seq += 1
        if self._notifier is not None:
            try:
                self._notifier.notify()
            except Exception as e:  # noqa: BLE001
                raise TransportError(f"cannot send on `{self.service}`: notify: {e}") from None
        return seq

    def close(self) -> None:
        """Release the ports (publisher first, then the notifier)."""
        for port in (self._publisher, self._notifier):
            if port is not None:
                port.delete()
        self._publisher = None  # type: ignore[assignment]
        self._notifier = None


class Receiver(Generic[T]):
    """Subscriber (+ listener) of one service; samples are copied out of shared memory."""

    def __init__(self, service: str, cls: type[T], subscriber: iox.Subscriber, listener: iox.Listener | None, event: str | None) -> None:
        self.service = service
        self._cls = cls
        self._subscriber = subscriber
        self._listener = listener
        self._event = event

    def wait(self, timeout_ns: int) -> int:
        """Sleep until the publisher notifies or ``timeout_ns`` passes, consuming the
        notifications; returns how many there were (0: timeout, or a signal interrupted the
        wait, which is never an error). No listener: returns 0 at once."""
        if self._listener is None:
            return 0
        try:
            return len(self._listener.timed_wait(iox.Duration.from_nanos(timeout_ns)))
        except iox.ListenerWaitError as e:
            if _variant(e) == "InterruptSignal":
                return 0
            raise TransportError(f"cannot receive on `{self._event}`: {e}") from None

    def drain(self) -> list[T]:
        """Every queued sample, oldest first, each copied out and its slot released."""
        out: list[T] = []
        sub = self._subscriber
        while True:
            try:
                sample = sub.receive()
            except Exception as e:  # noqa: BLE001
                raise TransportError(f"cannot receive on `{self.service}`: {e}") from None
            if sample is None:
                return out
            out.append(copy_of(self._cls, sample.payload_ptr))  # type: ignore[arg-type]
            sample.delete()

    def close(self) -> None:
        """Release the ports (subscriber first, then the listener)."""
        for port in (self._subscriber, self._listener):
            if port is not None:
                port.delete()
        self._subscriber = None  # type: ignore[assignment]
        self._listener = None


class ReadyMark:
    """Keeps the readiness service ``ready/<role>`` alive while it is held."""

    def __init__(self, factory: iox.PortFactoryEvent) -> None:
        self._factory: iox.PortFactoryEvent | None = factory

    def close(self) -> None:
        """Give the mark up (the service goes when its last holder lets go)."""
        self._factory = None


class Stack:
    """The iceoryx2 node of one process of one stack, and the services it opens.

    Close it (:meth:`close`) after every port it opened, as the Rust processes drop their
    ports before their node."""

    def __init__(self, names: StackNames, role: str) -> None:
        iox.set_log_level_from_env_or(iox.LogLevel.Warn)
        self.names = names
        self.role = role
        self.config = domain_config(names)
        try:
            self.node: iox.Node | None = (
                iox.NodeBuilder.new()
                .name(iox.NodeName.new(role))
                .config(self.config)
                .signal_handling_mode(iox.SignalHandlingMode.Disabled)
                .create(iox.ServiceType.Ipc)
            )
        except Exception as e:  # noqa: BLE001
            raise TransportError(
                f"cannot create the iceoryx2 node `{role}` of stack `{names.stack}`: {e}"
            ) from None
        self._factories: list[object] = []

    # -- services -------------------------------------------------------------------------

    def _pubsub(self, relative: str, cls: type[ctypes.Structure], qos: Qos) -> tuple[str, object]:
        full = self.names.service(relative)
        assert self.node is not None
        try:
            builder = self.node.service_builder(iox.ServiceName.new(full)).publish_subscribe(cls)
            factory = (
                builder.max_publishers(qos.max_publishers)
                .max_subscribers(qos.max_subscribers)
                .history_size(qos.history_size)
                .subscriber_max_buffer_size(qos.subscriber_buffer)
                .open_or_create()
            )
        except Exception as e:  # noqa: BLE001
            raise self._open_error(full, cls, qos, e) from None
        self._factories.append(factory)
        return full, factory

    def _event(self, relative: str, keep: bool = True) -> tuple[str, iox.PortFactoryEvent]:
        full = self.names.service(relative)
        assert self.node is not None
        try:
            factory = self.node.service_builder(iox.ServiceName.new(full)).event().open_or_create()
        except Exception as e:  # noqa: BLE001
            raise TransportError(f"cannot open or create service `{full}`: {e}") from None
        if keep:
            self._factories.append(factory)
        return full, factory

    def _open_error(self, full: str, cls: type[ctypes.Structure], qos: Qos, e: BaseException) -> TransportError:
        variant = _variant(e)
        info = pubsub_info(full, self.config)
        expected = TypeInfo(cls.type_name(), ctypes.sizeof(cls), ctypes.alignment(cls))  # type: ignore[attr-defined]
        if variant == "IncompatibleTypes":
            if info is not None and info.payload is not None:
                offered = f"carries {info.payload}"
                if info.user_header is not None and info.user_header.name != "()":
                    offered += f" with the user header {info.user_header}"
            else:
                offered = "carries another sample type (its type details could not be read)"
            return TransportError(
                f"cannot open service `{full}`: it {offered}; this process expects {expected} "
                "with no user header: the stack runs other sample types than this package mirrors "
                "(python -m hil.layout prints them)"
            )
        if variant == "VersionMismatch":
            made = f"iceoryx2 {info.iceoryx2_version}" if info and info.iceoryx2_version else "another iceoryx2 version"
            return TransportError(
                f"cannot open service `{full}`: it was created by {made}; this process runs "
                f"iceoryx2 {REQUIRED_ICEORYX2}, and both sides must run the same version"
            )
        if variant in _QOS_FIELDS:
            theirs, ours, what = _QOS_FIELDS[variant]
            have = getattr(info, theirs, None) if info is not None else None
            have_text = f"{have} {what}" if have is not None else f"fewer {what}"
            return TransportError(
                f"cannot open service `{full}`: it was created with {have_text}; this process "
                f"needs {getattr(qos, ours)} (the QoS of services.rs): the stack's processes "
                "disagree on the service's QoS"
            )
        return TransportError(f"cannot open or create service `{full}`: {e}")

    def sender(self, relative: str, cls: type[T], qos: Qos, event: str | None) -> Sender[T]:
        """Publisher of ``relative`` (+ notifier of ``event``)."""
        full, factory = self._pubsub(relative, cls, qos)
        try:
            publisher = factory.publisher_builder().create()  # type: ignore[attr-defined]
        except Exception as e:  # noqa: BLE001
            if _variant(e) == "ExceedsMaxSupportedPublishers":
                if relative == "command":
                    raise TransportError(
                        f"stack {self.names.stack} already has a controller: {full} admits "
                        f"{qos.max_publishers} publisher"
                    ) from None
                raise TransportError(
                    f"service `{full}` admits {qos.max_publishers} publisher(s) and already has "
                    "them: is another process of this stack running?"
                ) from None
            raise TransportError(f"cannot create the publisher of `{full}`: {e}") from None
        notifier = None
        if event is not None:
            ev_name, ev = self._event(event)
            try:
                notifier = ev.notifier_builder().create()
            except Exception as e:  # noqa: BLE001
                raise TransportError(f"cannot create the notifier of `{ev_name}`: {e}") from None
        return Sender(full, publisher, notifier)

    def receiver(self, relative: str, cls: type[T], qos: Qos, event: str | None) -> Receiver[T]:
        """Subscriber of ``relative`` (+ listener of ``event``)."""
        full, factory = self._pubsub(relative, cls, qos)
        try:
            # Ask for this QoS's history, not the service's: the monitor creates `sensor` and
            # `command` with a longer one for its own restart (docs/protocol.md).
            history = min(qos.history_size, factory.static_config.history_size)  # type: ignore[attr-defined]
            subscriber = (
                factory.subscriber_builder()  # type: ignore[attr-defined]
                .history_request(history)
                .create()
            )
        except Exception as e:  # noqa: BLE001
            if _variant(e) == "ExceedsMaxSupportedSubscribers":
                raise TransportError(
                    f"service `{full}` admits {qos.max_subscribers} subscribers and all "
                    f"{qos.max_subscribers} are taken (the loop's own, and on `sensor`, `command` "
                    "and `stats` one per watcher while it runs: each `hil top`, `hil ls`, progress "
                    "line; limits in `services::Qos`): close a watcher of this stack and try again"
                ) from None
            raise TransportError(f"cannot create the subscriber of `{full}`: {e}") from None
        listener = None
        ev_name = None
        if event is not None:
            ev_name, ev = self._event(event)
            try:
                listener = ev.listener_builder().create()
            except Exception as e:  # noqa: BLE001
                raise TransportError(f"cannot create the listener of `{ev_name}`: {e}") from None
        return Receiver(full, cls, subscriber, listener, ev_name)

    def sensor_receiver(self) -> Receiver[SensorSample]:
        """Sensor samples in: subscriber of ``sensor``, listener of ``sensor_event``."""
        return self.receiver("sensor", SensorSample, Qos.SENSOR, "sensor_event")

    def setpoint_receiver(self) -> Receiver[Setpoint]:
        """Live setpoints in (polled every iteration, no event)."""
        return self.receiver("setpoint", Setpoint, Qos.SETPOINT, None)

    def command_sender(self) -> Sender[ActuatorCommand]:
        """Commands out: the only publisher of ``command``, notifier of ``command_event``."""
        return self.sender("command", ActuatorCommand, Qos.COMMAND, "command_event")

    def stats_sender(self) -> Sender[Stats]:
        """Stats out (no event: the monitor drains them when it wakes)."""
        return self.sender("stats", Stats, Qos.STATS, None)

    def announce_ready(self) -> ReadyMark:
        """Create the readiness mark ``ready/<role>``; call it once every port is set up."""
        _, factory = self._event(f"ready/{self.role}", keep=False)
        return ReadyMark(factory)

    def close(self) -> None:
        """Let go of the service factories, then of the node (call after closing every
        port; a clean close leaves no dead node behind)."""
        self._factories.clear()
        self.node = None
