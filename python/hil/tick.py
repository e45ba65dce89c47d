"""What a controller's ``step`` is given (:class:`Tick`) and may return (:class:`Command`)."""

from __future__ import annotations

from dataclasses import dataclass

from .reference import ReferenceSource
from .samples import SensorFlags, SensorSample


@dataclass(frozen=True)
class Command:
    """A controller's answer to tick k, units of u.

    ``du`` defaults to u − the last u sent (or ``plant.u0`` before the first command, the
    plant's u_applied after a re-entry); ``saturated`` sets ``SATURATED`` (the law clamped
    its output); ``held`` sets ``HELD`` and counts the sample as rejected (the law could
    not use a sample it was given, like the Rust law's overflow hold).
    """

    u: float
    du: float | None = None
    saturated: bool = False
    held: bool = False


class Tick:
    """Sensor sample k as the law sees it, with the reference around it.

    ``k``: tick; ``y``: y(k), units of y; ``u_applied``: u(k−1) the plant really applied,
    units of u; ``quality``, ``flags``: the sample's bits (:class:`~hil.samples.Quality`,
    :class:`~hil.samples.SensorFlags`); ``seq``, ``t_sched_ns``, ``t_pub_ns``: the sample's
    sequence number and times (ns); ``y_r``: y_r(k), live setpoint applied; ``last_u``: the
    last u this process sent (``plant.u0`` before its first, the plant's u_applied after a
    re-entry), units of u; ``answered``: samples this process answered before this one
    (0 at its first answer, also after a restart); ``setpoint_applied``: a live setpoint
    took effect at this tick (its command is flagged ``SETPOINT``).
    """

    __slots__ = (
        "k", "y", "u_applied", "quality", "flags", "seq", "t_sched_ns", "t_pub_ns",
        "y_r", "last_u", "answered", "setpoint_applied", "_source", "_preview_len", "_preview",
    )

    def __init__(
        self,
        s: SensorSample,
        source: ReferenceSource,
        preview_len: int,
        last_u: float,
        answered: int,
        setpoint_applied: bool,
    ) -> None:
        self.k: int = s.k
        self.y: float = s.y
        self.u_applied: float = s.u_applied
        self.quality: int = s.quality
        self.flags: int = s.flags
        self.seq: int = s.seq
        self.t_sched_ns: int = s.t_sched_ns
        self.t_pub_ns: int = s.t_pub_ns
        self.y_r: float = source.at(s.k)
        self.last_u = last_u
        self.answered = answered
        self.setpoint_applied = setpoint_applied
        self._source = source
        self._preview_len = preview_len
        self._preview: tuple[float, ...] | None = None

    def reference(self, j: int) -> float:
        """y_r(j) at any tick j (j < 0 gives y_r(0)), units of y: the scenario's schedule
        with the live setpoint applied exactly as the Rust ``ReferenceSource`` applies it."""
        return self._source.at(j)

    @property
    def preview(self) -> tuple[float, ...]:
        """(y_r(k+1), ..., y_r(k+N)), N = the controller's ``preview_len``; computed on
        first access."""
        if self._preview is None:
            at, k = self._source.at, self.k
            self._preview = tuple(at(k + i) for i in range(1, self._preview_len + 1))
        return self._preview

    @property
    def end_of_run(self) -> bool:
        """The last sample of the scenario: the controller finishes after answering it."""
        return bool(self.flags & SensorFlags.END_OF_RUN)

    def __repr__(self) -> str:
        return f"Tick(k={self.k}, y={self.y!r}, u_applied={self.u_applied!r}, y_r={self.y_r!r})"
