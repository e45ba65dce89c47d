"""Python controllers for the HIL control stack, over iceoryx2 0.10.0 shared memory.

A controller is a subclass of :class:`Controller` run by :func:`run`; it exchanges the
stack's samples (:mod:`hil.samples`) with the Rust plant and monitor exactly as the Rust
``hil-controller`` does. See ``python/README.md`` and ``docs/protocol.md``.

Names are loaded on first use, so that ``hil.samples`` and ``python -m hil.layout`` work
without importing iceoryx2; :mod:`hil.stack` (and so :class:`Controller`'s run) refuses
any iceoryx2 but 0.10.0.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

_EXPORTS = {
    "Controller": "hil.controller",
    "run": "hil.controller",
    "ArgumentParser": "hil.controller",
    "Tick": "hil.tick",
    "Command": "hil.tick",
    "Scenario": "hil.scenario",
    "load_scenario": ("hil.scenario", "load"),
    "ReferenceSchedule": "hil.reference",
    "ReferenceSource": "hil.reference",
    "StackNames": "hil.names",
    "Qos": "hil.names",
    "SensorSample": "hil.samples",
    "ActuatorCommand": "hil.samples",
    "Setpoint": "hil.samples",
    "Stats": "hil.samples",
    "Quality": "hil.samples",
    "SensorFlags": "hil.samples",
    "CommandFlags": "hil.samples",
    "SetpointHold": "hil.samples",
    "HilError": "hil.errors",
    "ArgumentError": "hil.errors",
    "ScenarioError": "hil.errors",
    "TransportError": "hil.errors",
    "VersionError": "hil.errors",
}

__all__ = sorted(_EXPORTS)

if TYPE_CHECKING:
    from .controller import ArgumentParser, Controller, run
    from .errors import ArgumentError, HilError, ScenarioError, TransportError, VersionError
    from .names import Qos, StackNames
    from .reference import ReferenceSchedule, ReferenceSource
    from .samples import (
        ActuatorCommand,
        CommandFlags,
        Quality,
        SensorFlags,
        SensorSample,
        Setpoint,
        SetpointHold,
        Stats,
    )
    from .scenario import Scenario
    from .scenario import load as load_scenario
    from .tick import Command, Tick


def __getattr__(name: str) -> Any:
    target = _EXPORTS.get(name)
    if target is None:
        raise AttributeError(f"module 'hil' has no attribute {name!r}")
    module, attr = target if isinstance(target, tuple) else (target, name)
    value = getattr(importlib.import_module(module), attr)
    globals()[name] = value
    return value
