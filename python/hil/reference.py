"""The reference y_r(k): the scenario's schedule in ticks, and live setpoints over it.

Mirrors ``common/src/config/scenario/reference.rs`` (:class:`ReferenceSchedule`,
:func:`tick_of`) and ``controller/src/law.rs`` (:class:`ReferenceSource`) operation for
operation, so that y_r(k) is the same float as the Rust controller's at every tick.

Timing convention: an event at time t (s) takes effect at the first tick k with k·Ts ≥ t
(:func:`tick_of`); tick k is at time k·Ts.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Sequence


def tick_of(t: float, ts: float) -> int:
    """The first tick k with k·ts ≥ t (both in seconds).

    A relative tolerance of 1e-9 of a period absorbs the round-off of t / ts (150 s at
    0.3 s is tick 500, not 501)."""
    if t <= 0.0:
        return 0
    return int(max(math.ceil(t / ts - 1e-9), 0))


def sample_time(k: int, ts: float) -> float:
    """Time of tick k for period ``ts``, seconds, rounded to the nanosecond."""
    return round(k * ts * 1e9) / 1e9


class ReferenceSchedule:
    """Piecewise-constant y_r(k) for every integer k, from ``(t, value)`` steps in seconds
    and units of y: the first step applies from tick 0 whatever its time; before tick 0
    y_r equals y_r(0); after the last step it holds the last value. Steps that fall on the
    same tick keep the later value."""

    def __init__(self, steps: Sequence[tuple[float, float]], ts: float) -> None:
        ticks: list[int] = []
        values: list[float] = []
        for i, (t, value) in enumerate(steps):
            k = 0 if i == 0 else tick_of(t, ts)
            if ticks and ticks[-1] == k:
                values[-1] = value
            else:
                ticks.append(k)
                values.append(value)
        if not ticks:
            ticks, values = [0], [0.0]
        self._ticks = ticks
        self._values = values

    @property
    def steps(self) -> list[tuple[int, float]]:
        """The schedule as (first tick, value) pairs, ticks strictly increasing from 0."""
        return list(zip(self._ticks, self._values))

    def next_step_after(self, k: int) -> int | None:
        """The tick of the first step after tick ``k`` (``None``: no later step)."""
        i = bisect.bisect_right(self._ticks, k)
        return self._ticks[i] if i < len(self._ticks) else None

    def at(self, k: int) -> float:
        """y_r(k), units of y; k < 0 gives y_r(0)."""
        if k <= 0:
            return self._values[0]
        return self._values[bisect.bisect_right(self._ticks, k) - 1]


class ReferenceSource:
    """The reference a law reads: the schedule, overridden from a tick on by a live
    setpoint, which holds until the schedule's next step after that tick (the law previews
    that step as scheduled) or, with ``hold``, for the rest of the run."""

    def __init__(self, schedule: ReferenceSchedule) -> None:
        self.schedule = schedule
        self._override: tuple[int, float, int | None] | None = None

    def at(self, k: int) -> float:
        """y_r(k), units of y, live setpoint applied."""
        o = self._override
        if o is not None:
            k0, value, until = o
            if k >= k0 and (until is None or k < until):
                return value
        return self.schedule.at(k)

    def set_from(self, k0: int, value: float, hold: bool) -> None:
        """From tick ``k0`` on, y_r is ``value``: until the schedule's next step after
        ``k0``, or for good when ``hold``. Replaces any earlier override."""
        until = None if hold else self.schedule.next_step_after(max(k0, 0))
        self._override = (k0, value, until)
