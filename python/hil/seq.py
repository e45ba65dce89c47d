"""Lost-sample accounting from publisher sequence numbers (``common/src/seq.rs``).

iceoryx2 delivers one publisher's samples in order and never twice, so for one service:
``seq == last + 1`` is the normal case, ``seq > last + 1`` a gap of ``seq − last − 1`` lost
samples, and ``seq <= last`` a new publisher (it counts from 0 again), not a gap. The
first sample seen may start above 0 (samples sent before it were missed, not lost).
"""

from __future__ import annotations

U64_MAX = (1 << 64) - 1


class SeqTracker:
    """Sequence tracking of one service; the counters saturate at 2^64 − 1 like Rust's."""

    def __init__(self) -> None:
        self._last: int | None = None
        self.received = 0
        """Samples seen."""
        self.lost = 0
        """Samples missing in sequence-number gaps."""
        self.missed_at_start = 0
        """Samples a publisher sent before the first one seen."""
        self.restarts = 0
        """Publisher restarts (the sequence number went back)."""

    def observe(self, seq: int) -> None:
        """Account for the sample numbered ``seq``."""
        self.received = min(self.received + 1, U64_MAX)
        last = self._last
        if last is None:
            self.missed_at_start = min(self.missed_at_start + seq, U64_MAX)
        elif seq == (last + 1) & U64_MAX:
            pass
        elif seq > last:
            self.lost = min(self.lost + (seq - last - 1), U64_MAX)
        else:
            self.restarts = min(self.restarts + 1, U64_MAX)
            self.missed_at_start = min(self.missed_at_start + seq, U64_MAX)
        self._last = seq
