"""The process log of a Python controller: one line per event, prefixed with its name.

Lines go to stdout (``hil run`` keeps each process's stdout and stderr in its log file),
warnings and fatal errors to stderr. Numbers are written the way Rust's ``Display`` writes
an ``f64`` (:func:`f64_text`), so that a line reads the same as the Rust controller's.
"""

from __future__ import annotations

import math
import sys
from decimal import Decimal

PREFIX = "hil-controller (python)"
"""What every line of this process starts with."""


def say(line: str) -> None:
    """One line on stdout: ``hil-controller (python): <line>``."""
    sys.stdout.write(f"{PREFIX}: {line}\n")
    sys.stdout.flush()


def warn(line: str) -> None:
    """One warning line on stderr: ``hil-controller (python): warning: <line>``."""
    sys.stderr.write(f"{PREFIX}: warning: {line}\n")
    sys.stderr.flush()


def fail(line: str) -> None:
    """The line a process ends with on stderr: ``hil-controller (python): <line>``."""
    sys.stderr.write(f"{PREFIX}: {line}\n")
    sys.stderr.flush()


def f64_text(x: float) -> str:
    """``x`` as Rust's ``Display`` for ``f64`` writes it: the shortest digits that read
    back to ``x``, never an exponent (``1`` for 1.0, ``0.0000001`` for 1e-7, ``-0`` for
    −0.0, ``NaN``, ``inf``, ``-inf``)."""
    if math.isnan(x):
        return "NaN"
    if math.isinf(x):
        return "inf" if x > 0 else "-inf"
    text = format(Decimal(repr(x)), "f")
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return text
