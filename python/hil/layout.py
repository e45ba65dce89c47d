"""The memory layout of the sample mirrors, as JSON, for a Rust test to compare.

``python -m hil.layout`` prints one JSON object::

    {"hil::SensorSample": {"size": 64, "align": 8,
                           "fields": {"seq": {"offset": 0, "type": "u64"}, ...}}, ...}

with every field of every mirror of :mod:`hil.samples` (padding fields included, as they
are fields of the Rust structs too): offsets, sizes and alignments in bytes, types
``"u64"``, ``"u32"`` or ``"f64"``. A Rust test compares them with ``offset_of!``,
``size_of`` and ``align_of``. This module imports ctypes only, not iceoryx2.
"""

from __future__ import annotations

import ctypes
import json
import sys
from typing import Any

from .samples import ALL_SAMPLES

_TYPE_NAMES: dict[Any, str] = {
    ctypes.c_uint64: "u64",
    ctypes.c_uint32: "u32",
    ctypes.c_double: "f64",
}


def layout_of(cls: type[ctypes.Structure]) -> dict[str, Any]:
    """``{"size", "align", "fields": {name: {"offset", "type"}}}`` of one mirror, bytes."""
    fields: dict[str, dict[str, Any]] = {}
    for name, ctype in cls._fields_:  # type: ignore[misc]
        type_name = _TYPE_NAMES.get(ctype)
        if type_name is None:
            raise TypeError(f"{cls.__name__}.{name}: a field of type {ctype!r} has no Rust name")
        fields[name] = {"offset": getattr(cls, name).offset, "type": type_name}
    return {"size": ctypes.sizeof(cls), "align": ctypes.alignment(cls), "fields": fields}


def layouts() -> dict[str, dict[str, Any]]:
    """The layout of every mirror, keyed by its pinned Rust type name."""
    return {cls.type_name(): layout_of(cls) for cls in ALL_SAMPLES}  # type: ignore[attr-defined]


def main() -> int:
    """Print :func:`layouts` as one JSON object on stdout; returns the exit code 0."""
    json.dump(layouts(), sys.stdout)
    sys.stdout.write("\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
