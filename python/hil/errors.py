"""What ends a Python controller before or outside its loop with exit code 2.

Each error carries one line for the process log: :func:`hil.controller.run` prints it as
``hil-controller (python): <message>`` on stderr and exits with code 2, as the Rust
``hil-controller`` does on bad arguments, a bad scenario or a transport failure.
"""

from __future__ import annotations


class HilError(Exception):
    """Base class: a one-line message, exit code 2."""

    exit_code: int = 2


class ArgumentError(HilError):
    """A command-line argument that cannot be used (e.g. a bad stack name)."""


class ScenarioError(HilError):
    """A scenario file that cannot be read or holds a value that cannot be used; the
    message names the file, the field and the value, as the Rust ``ConfigError`` does."""


class TransportError(HilError):
    """The stack's iceoryx2 services could not be opened, sent on or received from."""


class VersionError(HilError):
    """The installed iceoryx2 is not the version the stack runs (both sides must match)."""
