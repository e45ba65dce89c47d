"""The controller's loop, mirroring ``controller/src/process/control_loop.rs`` step by step.

One iteration: wait on ``sensor_event`` (slices of 100 ms, so that a stop request and
setpoints are seen), take the setpoints (they apply from this iteration on), drain the
sensor samples oldest first, re-enter bumplessly if this process starts while the plant is
already past tick 0, answer each sample with u(k), publish the stats about once a second.

Per sample: ``t_recv_ns`` = now; a sample with GOOD quality and a finite y goes to the
law's ``step`` (its cost is ``compute_ns``), any other to its ``on_hold`` (the command is
flagged ``HELD`` and the input counted as rejected). All times are CLOCK_MONOTONIC ns.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

from .log import f64_text, say, warn
from .reference import ReferenceSource
from .rt import RtObtained
from .samples import (
    ActuatorCommand,
    CommandFlags,
    Quality,
    SensorFlags,
    SensorSample,
    Setpoint,
    SetpointHold,
    Stats,
    StatsSource,
)
from .seq import SeqTracker
from .tick import Command, Tick

if TYPE_CHECKING:
    from .controller import Controller
    from .stack import Receiver, Sender

WAIT_SLICE_NS = 100_000_000
"""Longest sleep on the sensor event, ns."""

STATS_EVERY_NS = 1_000_000_000
"""Stats are published about this often, ns."""

END_OF_RUN = "end of run"
STOPPED = "stopped"


def now_ns() -> int:
    """CLOCK_MONOTONIC, ns: the clock of every time stamp of the stack."""
    return time.clock_gettime_ns(time.CLOCK_MONOTONIC)


@dataclass
class Counters:
    """What the stats report: last tick answered, samples answered, inputs not fed to the
    law (bad quality, non-finite y, refused setpoints, held answers), sensor samples lost in
    sequence gaps, largest cost of one ``step`` (ns)."""

    k: int = 0
    iterations: int = 0
    rejected_inputs: int = 0
    lost_inputs: int = 0
    compute_ns_max: int = 0


class ControlLoop:
    """The loop of one controller process over its four ports."""

    def __init__(
        self,
        controller: Controller,
        sensor: Receiver[SensorSample],
        setpoints: Receiver[Setpoint],
        commands: Sender[ActuatorCommand],
        stats: Sender[Stats],
        stop: Callable[[], bool],
        rt: RtObtained,
    ) -> None:
        self.controller = controller
        self.sensor = sensor
        self.setpoints = setpoints
        self.commands = commands
        self.stats = stats
        self.stop = stop
        self.rt = rt
        sc = controller.scenario
        self.reference = ReferenceSource(sc.reference_schedule())
        self.preview_len = controller.preview_len if controller.preview_len is not None else sc.horizon
        self.counters = Counters()
        self.last_u = sc.u0
        self._pending: tuple[float, bool] | None = None
        self._refused = False  # a setpoint was refused since the last command
        self._seq = SeqTracker()
        self._stats_last = now_ns()
        self._warned_non_finite = False

    def run(self) -> str:
        """Until ``END_OF_RUN`` (returns :data:`END_OF_RUN`) or a stop request
        (:data:`STOPPED`); then the final stats, also when the loop ends by an exception."""
        try:
            while True:
                if self.stop():
                    outcome = STOPPED
                    break
                if self.iteration():
                    outcome = END_OF_RUN
                    break
        except BaseException:
            try:
                self.publish_stats(final=True)
            except Exception:  # noqa: BLE001 - the first error is the one to report
                pass
            raise
        self.publish_stats(final=True)
        return outcome

    def iteration(self) -> bool:
        """One wake-up: wait, take setpoints, answer every sample that came. Returns whether
        the ``END_OF_RUN`` sample was answered."""
        self.sensor.wait(WAIT_SLICE_NS)
        self.apply_setpoints()
        inbox = self.sensor.drain()
        first = self.re_enter(inbox) if self.counters.iterations == 0 else 0
        end = False
        for s in inbox[first:]:
            self.answer(s)
            end |= bool(s.flags & SensorFlags.END_OF_RUN)
        self.publish_stats(final=False)
        return end

    def re_enter(self, inbox: list[SensorSample]) -> int:
        """A controller that starts while the plant is past tick 0 was restarted: rebuild
        the law's memory from the consecutive GOOD tail of the inbox ending with the newest
        sample (``on_restart``) and answer only the newest. Unless no controller has
        answered yet (:meth:`never_answered`): then every tick from 0 is answered, late.
        Returns the index of the first sample to answer."""
        if not inbox:
            return 0
        newest = inbox[-1]
        if newest.k == 0:
            return 0
        if self.never_answered(inbox):
            say(
                f"started late: the plant is at tick {newest.k}; answering every tick from 0 "
                "(no command of an earlier controller reached it)"
            )
            return 0
        start = len(inbox) - 1
        while start > 0 and inbox[start - 1].k + 1 == inbox[start].k and inbox[start - 1].quality == Quality.GOOD:
            start -= 1
        history = [(s.y, s.u_applied) for s in inbox[start:]]
        self.controller.on_restart(history)
        if math.isfinite(newest.y) and math.isfinite(newest.u_applied):
            self.last_u = newest.u_applied
        say(
            f"re-entering at tick {newest.k} from {len(history)} samples of plant history "
            f"(u(k−1) = {f64_text(newest.u_applied)})"
        )
        return len(inbox) - 1

    @staticmethod
    def never_answered(inbox: list[SensorSample]) -> bool:
        """The inbox holds ticks 0, 1, ... without a hole, and the plant held its output at
        every one after 0 for want of a command (``DEADLINE_MISSED``)."""
        return (
            bool(inbox)
            and inbox[0].k == 0
            and all(a.k + 1 == b.k for a, b in zip(inbox, inbox[1:]))
            and all(s.flags & SensorFlags.DEADLINE_MISSED for s in inbox[1:])
        )

    def apply_setpoints(self) -> None:
        """Each accepted setpoint replaces the pending one, which takes effect at the next
        sample the law steps on; each refused one counts as a rejected input."""
        for sp in self.setpoints.drain():
            hold = sp.hold == SetpointHold.FOR_GOOD
            if self.controller.on_setpoint(sp.value, hold):
                self._pending = (sp.value, hold)
            else:
                self.counters.rejected_inputs += 1
                self._refused = True
                lo, hi = self.controller.scenario.setpoint_range
                say(f"setpoint {f64_text(sp.value)} refused: outside the setpoint range "
                    f"[{f64_text(lo)}, {f64_text(hi)}]")

    def answer(self, s: SensorSample) -> None:
        """Answer sensor sample ``s`` with u(k)."""
        c = self.counters
        t_recv_ns = now_ns()
        self._seq.observe(s.seq)
        c.lost_inputs = self._seq.lost
        usable = s.quality == Quality.GOOD and math.isfinite(s.y)
        if usable:
            applied = False
            if self._pending is not None:
                value, hold = self._pending
                self._pending = None
                self.reference.set_from(s.k, value, hold)
                applied = True
            tick = Tick(s, self.reference, self.preview_len, self.last_u, c.iterations, applied)
            t0 = now_ns()
            out = self.controller.step(tick)
            compute_ns = now_ns() - t0
            cmd = self._command(out, du_default=None, what="step")
            flags = CommandFlags.SETPOINT if applied else 0
        else:
            c.rejected_inputs += 1
            tick = Tick(s, self.reference, self.preview_len, self.last_u, c.iterations, False)
            out = self.controller.on_hold(tick)
            cmd = self._command(out, du_default=0.0, what="on_hold")
            compute_ns = 0
            flags = CommandFlags.HELD
        if cmd.held:
            c.rejected_inputs += 1
            flags = CommandFlags.HELD
        if cmd.saturated:
            flags |= CommandFlags.SATURATED
        if self._refused:
            flags |= CommandFlags.SETPOINT_REFUSED
            self._refused = False
        du = cmd.du if cmd.du is not None else cmd.u - self.last_u
        c.compute_ns_max = max(c.compute_ns_max, compute_ns)
        self.commands.send(
            ActuatorCommand(
                k=s.k,
                t_recv_ns=t_recv_ns,
                compute_ns=compute_ns,
                t_send_ns=now_ns(),
                u=cmd.u,
                du=du,
                y_r=tick.y_r,
                flags=flags,
            )
        )
        self.last_u = cmd.u
        c.k = s.k
        c.iterations += 1

    def _command(self, out: float | Command | None, du_default: float | None, what: str) -> Command:
        """The law's answer as a :class:`Command`; ``None`` (from ``on_hold``) repeats the
        last u. A u or Δu that is not a finite number is never sent: the last u is held
        (``HELD``, counted as rejected), as the Rust law holds on an overflow."""
        if out is None and what == "on_hold":
            return Command(self.last_u, 0.0)
        cmd = out if isinstance(out, Command) else Command(out, None)  # type: ignore[arg-type]
        try:
            u = float(cmd.u)
            du = du_default if cmd.du is None else float(cmd.du)
        except (TypeError, ValueError):
            raise TypeError(
                f"{type(self.controller).__name__}.{what} returned {out!r}: expected a number "
                "of units of u, a hil.Command or (on_hold only) None"
            ) from None
        if math.isfinite(u) and (du is None or math.isfinite(du)):
            return Command(u, du, bool(cmd.saturated), bool(cmd.held))
        if not self._warned_non_finite:
            warn(f"{what} returned u = {cmd.u!r}, du = {cmd.du!r}: not finite; holding u = {f64_text(self.last_u)}")
            self._warned_non_finite = True
        return Command(self.last_u, 0.0, held=True)

    def publish_stats(self, final: bool) -> None:
        """The counters, at most once a second, or now when ``final``."""
        now = now_ns()
        if not final and now - self._stats_last < STATS_EVERY_NS:
            return
        self._stats_last = now
        c = self.counters
        s = Stats(
            t_ns=now,
            k=c.k,
            iterations=c.iterations,
            rejected_inputs=c.rejected_inputs,
            lost_inputs=c.lost_inputs,
            compute_ns_max=c.compute_ns_max,
            source=StatsSource.CONTROLLER,
            final_sample=1 if final else 0,
        )
        self.rt.write_stats(s)
        self.stats.send(s)
