"""A controller process written in Python: subclass :class:`Controller`, call :func:`run`.

::

    class MyLaw(hil.Controller):
        def step(self, tick: hil.Tick) -> float:
            return self.scenario.u0 + 0.1 * (tick.y_r - tick.y)

    if __name__ == "__main__":
        raise SystemExit(hil.run(MyLaw))

The process takes the arguments ``hil run`` gives a controller: ``--scenario FILE --stack
NAME``, optionally ``--time-scale N`` or ``--lockstep``, the real-time flags (``--rt``,
``--cpus``, ``--lock-memory``, ``--timer-slack-ns``, ``--rt-required``, applied as the Rust
processes apply them; a launch file's ``command`` gets none, ``hil run`` applies them before
exec and asks for the memory lock with ``HIL_RT_LOCK_MEMORY=1``), and the law's own
arguments, in any order: those are left to the law in :attr:`Controller.argv`.

It then runs as the Rust ``hil-controller`` does (``controller/src/bin/hil-controller.rs``):
opens the node ``controller`` on the stack's domain and its services (sensor subscriber and
``sensor_event`` listener, setpoint subscriber, command publisher and ``command_event``
notifier, stats publisher), holds the readiness mark ``ready/controller``, runs the loop of
:mod:`hil.loop` until the ``END_OF_RUN`` sample is answered or SIGINT/SIGTERM (the handler
only sets a flag; the sample in hand is finished), publishes the final stats, keeps its
publishers until 250 ms after the loop started (``MIN_PUBLISHER_LIFE``), releases the ports
before the node and returns its exit code: 0 at the end of the run or on a signal, 2 with
one line on stderr on bad arguments, a bad scenario or a transport failure, 1 when the
law's own code raised in the loop (with its traceback).
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
import time
import traceback
from collections.abc import Sequence
from typing import ClassVar

from . import rt as rtmod
from .errors import ArgumentError, HilError
from .log import fail, say, warn
from .names import StackNames
from .scenario import Scenario, load
from .tick import Command, Tick
from .version import require_iceoryx2

MIN_PUBLISHER_LIFE_S = 0.25
"""How long after its loop started the process keeps its publishers at the least, s."""


class Controller:
    """Base class of a control law run by :func:`run`.

    Implement :meth:`step`; the other hooks have defaults. Set up in :meth:`on_start`
    (called once, after the scenario is read and before the stack's services are opened;
    an exception there ends the process with exit code 2 and its message), not in
    ``__init__``.

    Attributes: :attr:`scenario` (:class:`~hil.scenario.Scenario`), :attr:`stack`
    (:class:`~hil.names.StackNames`), :attr:`argv` (the arguments after the standard ones),
    :attr:`time_scale` (``--time-scale`` or ``None``), :attr:`lockstep` (``--lockstep``).
    """

    preview_len: ClassVar[int | None] = None
    """How many future references ``Tick.preview`` holds; ``None``: the scenario's
    max(Ny, d)."""

    def __init__(self, scenario: Scenario, stack: StackNames, argv: list[str],
                 time_scale: float | None = None, lockstep: bool = False) -> None:
        self.scenario = scenario
        self.stack = stack
        self.argv = argv
        self.time_scale = time_scale
        self.lockstep = lockstep

    def step(self, tick: Tick) -> float | Command:
        """u(k) for a usable sample (GOOD quality, finite y), units of u: a number, or a
        :class:`~hil.tick.Command` to give Δu or the ``saturated``/``held`` flags."""
        raise NotImplementedError(f"{type(self).__name__} must implement step(tick)")

    def on_hold(self, tick: Tick) -> float | Command | None:
        """u(k) for a sample that must not be acted on (bad quality or non-finite y); the
        command is flagged ``HELD`` whatever is returned. ``None`` (the default) repeats the
        last u sent with Δu = 0."""
        return None

    def on_setpoint(self, value: float, hold: bool) -> bool:
        """Accept a live setpoint ``value`` (units of y; ``hold``: for good rather than
        until the next reference step)? Default: finite and within the plant's setpoint range (``plant.setpoint_range``). An
        accepted one applies from the next sample :meth:`step` is called with; a refused one
        counts as a rejected input."""
        return self.scenario.accepts_setpoint(value)

    def on_restart(self, history: list[tuple[float, float]]) -> None:
        """This process starts while the plant is past tick 0 (a restart): rebuild the law's
        memory from ``history``, the plant's recent (y(j), u_applied(j) = u(j−1)) for
        consecutive ticks j, oldest first, ending with the sample about to be answered
        (whose y the next :meth:`step` gets; every entry before it has GOOD quality; an
        entry may still hold a non-finite number). Then only that newest sample is answered.
        Same contract as the Rust ``Controller::resume``."""

    def on_start(self) -> None:
        """Set-up before the services are opened (parse :attr:`argv`, design the law)."""

    def log(self, line: str) -> None:
        """One line in the process log: ``hil-controller (python): <line>`` on stdout."""
        say(line)


class ArgumentParser(argparse.ArgumentParser):
    """An ``argparse`` parser whose errors end the process with one line and exit code 2
    (:class:`~hil.errors.ArgumentError`), for a law's own arguments (:attr:`Controller.argv`).
    Abbreviations are off by default, so that no argument is taken for another's prefix."""

    def __init__(self, *args: object, **kwargs: object) -> None:
        kwargs.setdefault("allow_abbrev", False)
        super().__init__(*args, **kwargs)  # type: ignore[arg-type]

    def error(self, message: str) -> None:  # type: ignore[override]
        raise ArgumentError(f"{self.prog}: {message}")


class _StandardParser(ArgumentParser):
    """The standard arguments' parser: its errors need no program name (every line of the
    process log starts with it)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise ArgumentError(message)


def _parser(prog: str) -> ArgumentParser:
    p = _StandardParser(prog=prog, description="A Python controller of a HIL stack")
    p.add_argument("--scenario", required=True, help="scenario file (TOML)")
    p.add_argument("--stack", required=True, help="stack name (services hil/NAME/*), or NAME@HOST")
    time_flags = p.add_mutually_exclusive_group()
    time_flags.add_argument("--time-scale", type=float, metavar="N", help="the stack runs N times faster than real time")
    time_flags.add_argument("--lockstep", action="store_true", help="the stack runs in lockstep")
    rtmod.add_arguments(p)
    return p


class _Shutdown:
    """SIGINT and SIGTERM set a flag (and remember the signal); nothing else runs in the
    handler."""

    def __init__(self) -> None:
        self.signal = 0
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, self._handler)

    def _handler(self, signum: int, _frame: object) -> None:
        self.signal = signum

    def is_raised(self) -> bool:
        return self.signal != 0


def run(controller_class: type[Controller], argv: Sequence[str] | None = None) -> int:
    """Run ``controller_class`` as the controller process of a stack; returns the process's
    exit code (``raise SystemExit(run(MyLaw))``). ``argv``: the arguments, by default
    ``sys.argv[1:]``."""
    args = list(sys.argv[1:] if argv is None else argv)
    try:
        return _run(controller_class, args)
    except HilError as e:
        fail(str(e))
        return e.exit_code


def _run(cls: type[Controller], argv: list[str]) -> int:
    require_iceoryx2()
    shutdown = _Shutdown()
    ns, rest = _parser("hil-controller (python)").parse_known_args(argv)
    if ns.time_scale is not None and not (math.isfinite(ns.time_scale) and ns.time_scale > 0):
        raise ArgumentError(f"--time-scale {ns.time_scale}: must be a positive number")
    obtained = rtmod.apply(rtmod.settings(ns))
    for w in obtained.warnings:
        warn(w)
    say(f"rt: {obtained}")
    scenario = load(ns.scenario)
    names = StackNames.parse(ns.stack)
    law = cls(scenario, names, rest, ns.time_scale, bool(ns.lockstep))
    try:
        law.on_start()
    except HilError:
        raise
    except Exception as e:  # noqa: BLE001 - a law that cannot start is a bad configuration
        if not isinstance(e, (ValueError, KeyError)):
            traceback.print_exc()
        raise ArgumentError(f"{cls.__name__}.on_start: {e}") from None
    if scenario.has_excitation:
        warn("the scenario's [excitation] is not applied: the Python controller sends its law's u")

    from .loop import ControlLoop  # iceoryx2 is imported (and checked) here
    from .stack import Stack

    stack = Stack(names, "controller")
    ports: list = []
    ready = None
    try:
        sensor = stack.sensor_receiver()
        ports.append(sensor)
        setpoints = stack.setpoint_receiver()
        ports.append(setpoints)
        commands = stack.command_sender()
        ports.append(commands)
        stats = stack.stats_sender()
        ports.append(stats)
        ready = stack.announce_ready()
        say(f"stack `{names.stack}`, controller {cls.__name__} (scenario law {scenario.law}), wake event")
        lp = ControlLoop(law, sensor, setpoints, commands, stats, shutdown.is_raised, obtained)
        started = time.monotonic()
        failure: Exception | None = None
        try:
            lp.run()
        except HilError as e:
            failure = e
        except Exception as e:  # noqa: BLE001 - the law's own code raised
            failure = e
            traceback.print_exc()
        # A run that ended in its first ticks must not take its commands with it.
        time.sleep(max(0.0, MIN_PUBLISHER_LIFE_S - (time.monotonic() - started)))
    finally:
        # Every port before the node (a clean close leaves no dead node behind).
        for port in ports:
            port.close()
        if ready is not None:
            ready.close()
        stack.close()
    c = lp.counters
    if isinstance(failure, HilError):
        raise failure
    if failure is not None:
        fail(f"{cls.__name__} raised {type(failure).__name__}: {failure} (at tick {c.k}, after {c.iterations} iterations)")
        return 1
    # A signal names the end even when the END_OF_RUN sample came first: hil run forwards
    # its SIGINT to the plant as well, whose last sample can overtake this process's signal.
    end = f"stopped by signal {shutdown.signal}" if shutdown.signal else "end of run"
    say(
        f"{c.iterations} iterations, {c.rejected_inputs} rejected, {c.lost_inputs} lost, "
        f"max law cost {c.compute_ns_max} ns ({end})"
    )
    return 0
