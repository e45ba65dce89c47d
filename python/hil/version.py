"""The one iceoryx2 version the stack runs, checked before iceoryx2 is imported.

The Rust workspace pins ``iceoryx2 = "=0.10.0"``; iceoryx2 refuses to open a service
created by another version (``VersionMismatch``), and the layout of its shared memory
changes between versions. So this package refuses to start on any other version, naming
the installed and the required one, instead of failing later on the first service.
"""

from __future__ import annotations

from importlib import metadata

from .errors import VersionError

REQUIRED_ICEORYX2 = "0.10.0"
"""The iceoryx2 version of the Rust workspace (``Cargo.toml``), exactly."""


def installed_iceoryx2() -> str | None:
    """The version of the installed ``iceoryx2`` distribution, or ``None`` if absent."""
    try:
        return metadata.version("iceoryx2")
    except metadata.PackageNotFoundError:
        return None


def require_iceoryx2() -> None:
    """Raise :class:`VersionError` unless iceoryx2 :data:`REQUIRED_ICEORYX2` is installed."""
    got = installed_iceoryx2()
    if got == REQUIRED_ICEORYX2:
        return
    fix = f"pip install iceoryx2=={REQUIRED_ICEORYX2}"
    if got is None:
        raise VersionError(
            f"iceoryx2 is not installed; the stack runs iceoryx2 {REQUIRED_ICEORYX2}: {fix}"
        )
    raise VersionError(
        f"iceoryx2 {got} is installed, but the stack runs iceoryx2 {REQUIRED_ICEORYX2} and "
        f"both sides must run exactly the same version: {fix}"
    )
