"""What a controller needs from a scenario file (``common/src/config/scenario/``).

A scenario is TOML (read with :mod:`tomllib`). This module reads the parts a controller
uses, with the Rust defaults where a key is absent, and checks each value it reads the way
the Rust ``Scenario::validate`` does (errors name file, field and value). The full check of
every table is the Rust one's: ``hil run`` validates the scenario before it starts any
process.

Read here: ``ts`` (s), ``samples``, ``[model]`` (``a``, ``b``, ``c``, ``d``,
``incremental``; the paper's CSTR model when the table is absent), ``[controller]``
(``law``, ``ny``, ``nu``, ``lambda``, the PID gains, ``[controller.limits]``; the raw table
too, for a law's own keys), ``[plant]`` (``u0``, ``x2_range``, ``u_range``), ``[reference]``
(the schedule, see :mod:`hil.reference`) and whether an ``[excitation]`` table is present.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .errors import ScenarioError
from .log import f64_text
from .reference import ReferenceSchedule

LAWS = ("uhpc", "gpc", "gmv", "mv", "pid")
"""The laws a scenario's ``controller.law`` may name."""

PAPER_TS = 0.3
"""Default sampling period, s (the paper's CSTR design model)."""

MAX_DELAY = 100
"""Largest model delay d, samples (``MAX_DELAY`` of the Rust limits)."""

MAX_MODEL_ORDER = 20
"""Largest order of each model polynomial (``MAX_MODEL_ORDER``)."""

MAX_NY = 1_000_000
"""Largest horizon Ny, samples (``MAX_NY``)."""

DEFAULT_REFERENCE: tuple[tuple[float, float], ...] = ((0.0, 1.0), (150.0, 3.0), (400.0, 5.0))
"""The project's standard reference: 1.0 on [0, 150) s, 3.0 on [150, 400) s, 5.0 after."""


CSTR_SETPOINT_RANGE = (0.0, 6.0)
"""The built-in CSTR's default setpoint range, units of y (``CSTR_SETPOINT_RANGE`` of
``common/src/config/scenario/plant.rs``)."""


@dataclass(frozen=True)
class Model:
    """CARMA/CARIMA design model A y = q^-d B u + C ξ: coefficients in powers of q^-1,
    q^0 first; ``d``: delay, samples; ``incremental``: the law computes Δu."""

    a: tuple[float, ...] = (1.0, -1.8419, 0.8422)
    b: tuple[float, ...] = (0.0900, -0.0888)
    c: tuple[float, ...] = (1.0, -0.0681, -0.0401)
    d: int = 1
    incremental: bool = True


@dataclass(frozen=True)
class Limits:
    """Actuator limits in units of u (``None``: unlimited): lowest and highest u, largest
    |Δu| per sample."""

    u_min: float | None = None
    u_max: float | None = None
    du_max: float | None = None


@dataclass(frozen=True)
class Scenario:
    """The controller's view of one scenario file.

    Units: ``ts`` seconds; ``u0``, ``u_range`` and the limits in units of u; ``x2_range``
    and the reference values in units of y; reference step times in seconds.
    """

    path: Path
    name: str
    ts: float
    samples: int
    model: Model
    law: str
    ny: int | None
    nu: int | None
    lambda_: float
    kp: float | None
    ki: float | None
    kd: float | None
    tf: float | None
    limits: Limits
    u0: float
    x2_range: tuple[float, float]
    setpoint_range: tuple[float, float]
    u_range: tuple[float, float] | None
    reference_steps: tuple[tuple[float, float], ...]
    has_excitation: bool
    controller: dict[str, Any] = field(repr=False)
    raw: dict[str, Any] = field(repr=False)

    @property
    def d(self) -> int:
        """The model delay d, samples."""
        return self.model.d

    @property
    def horizon(self) -> int:
        """max(Ny, d): the preview a predictive law of this scenario reads (d without Ny)."""
        return max(self.ny if self.ny is not None else self.model.d, self.model.d)

    def reference_schedule(self) -> ReferenceSchedule:
        """The reference in ticks, exactly as the Rust ``Scenario::reference_schedule``."""
        return ReferenceSchedule(self.reference_steps, self.ts)

    def accepts_setpoint(self, value: float) -> bool:
        """A live setpoint the law may track: finite and within the plant's setpoint range
        (``plant.setpoint_range``; ``PlantSpec::setpoint_range`` on the Rust side)."""
        return math.isfinite(value) and self.setpoint_range[0] <= value <= self.setpoint_range[1]


def load(path: str | Path) -> Scenario:
    """Read and check the scenario file ``path``; :class:`ScenarioError` names the file,
    the field and the value of the first problem."""
    origin = str(path)
    try:
        text = Path(path).read_text(encoding="utf-8")
    except OSError as e:
        raise ScenarioError(f"{origin}: cannot read: {e.strerror or e}") from None
    return parse(text, origin, Path(path))


def parse(text: str, origin: str, path: Path | None = None) -> Scenario:
    """Parse and check scenario TOML ``text``; ``origin`` names the file in errors."""
    try:
        raw = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise ScenarioError(f"{origin}: {e}") from None
    r = _Reader(origin)
    ts = r.number(raw, "ts", "ts", PAPER_TS)
    if not (math.isfinite(ts) and ts > 0.0):
        r.invalid("ts", f64_text(ts), "must be a positive number of seconds")
    samples = r.integer(raw, "samples", "samples", 2000)
    if samples == 0:
        r.invalid("samples", "0", "must be at least 1")

    model = _model(r, raw)
    ctl = r.table(raw, "controller", "controller", required=True)
    law = ctl.get("law")
    if law not in LAWS:
        shown = f'"{law}"' if isinstance(law, str) else ("(missing)" if law is None else repr(law))
        r.invalid("controller.law", shown, "unknown law (expected uhpc, gpc, gmv, mv or pid)")
    ny = r.optional_integer(ctl, "ny", "controller.ny")
    nu = r.optional_integer(ctl, "nu", "controller.nu")
    lam = r.number(ctl, "lambda", "controller.lambda", 0.0)
    if not (math.isfinite(lam) and lam >= 0.0):
        r.invalid("controller.lambda", f64_text(lam), "must be a finite number >= 0")
    if ny is not None:
        if ny > MAX_NY:
            r.invalid("controller.ny", str(ny), f"at most {MAX_NY} (MAX_NY)")
        if ny < model.d:
            r.invalid("controller.ny", str(ny), f"must be >= the delay d = {model.d}")
    if nu is not None:
        if nu == 0:
            r.invalid("controller.nu", "0", "must be >= 1")
        if ny is not None and nu > ny:
            r.invalid("controller.nu", str(nu), f"must be <= ny = {ny}")
    gains = {}
    for g in ("kp", "ki", "kd"):
        v = r.optional_number(ctl, g, f"controller.{g}")
        if v is not None and not math.isfinite(v):
            r.invalid(f"controller.{g}", f64_text(v), "must be finite")
        gains[g] = v
    tf = r.optional_number(ctl, "tf", "controller.tf")
    if tf is not None and not (math.isfinite(tf) and tf > 0.0):
        r.invalid("controller.tf", f64_text(tf), "must be > 0 seconds")
    limits = _limits(r, ctl)

    plant = r.table(raw, "plant", "plant")
    u0 = r.number(plant, "u0", "plant.u0", 0.0)
    if not math.isfinite(u0):
        r.invalid("plant.u0", f64_text(u0), "must be finite")
    x2_range = r.pair(plant, "x2_range", "plant.x2_range", (-50.0, 50.0))
    if not x2_range[0] < x2_range[1]:
        r.invalid("plant.x2_range", _pair_text(x2_range), "must be [low, high] with low < high")
    # The default of PlantSpec::setpoint_range: CSTR_SETPOINT_RANGE for the built-in CSTR,
    # x2_range for the other kinds.
    kind = plant.get("kind", "cstr")
    default_sp = CSTR_SETPOINT_RANGE if kind in ("cstr", "cstr-rk4") else x2_range
    setpoint_range = r.pair(plant, "setpoint_range", "plant.setpoint_range", default_sp)
    if not (math.isfinite(setpoint_range[0]) and math.isfinite(setpoint_range[1])
            and setpoint_range[0] < setpoint_range[1]):
        r.invalid("plant.setpoint_range", _pair_text(setpoint_range),
                  "must be [low, high] of finite numbers with low < high")
    u_range = None
    if "u_range" in plant:
        u_range = r.pair(plant, "u_range", "plant.u_range", (0.0, 0.0))
        if not (math.isfinite(u_range[0]) and math.isfinite(u_range[1])) or u_range[0] > u_range[1]:
            r.invalid("plant.u_range", _pair_text(u_range), "must be finite [low, high] with low <= high")

    steps = _reference(r, raw)
    r.table(raw, "excitation", "excitation")
    name = raw.get("name", "unnamed")
    if not isinstance(name, str):
        r.invalid("name", repr(name), "must be a string")
    return Scenario(
        path=path if path is not None else Path(origin),
        name=name,
        ts=ts,
        samples=samples,
        model=model,
        law=law,
        ny=ny,
        nu=nu,
        lambda_=lam,
        kp=gains["kp"],
        ki=gains["ki"],
        kd=gains["kd"],
        tf=tf,
        limits=limits,
        u0=u0,
        x2_range=x2_range,
        setpoint_range=setpoint_range,
        u_range=u_range,
        reference_steps=steps,
        has_excitation="excitation" in raw,
        controller=ctl,
        raw=raw,
    )


def _pair_text(p: tuple[float, float]) -> str:
    return f"[{f64_text(p[0])}, {f64_text(p[1])}]"


def _model(r: _Reader, raw: dict[str, Any]) -> Model:
    if "model" not in raw:
        return Model()
    m = r.table(raw, "model", "model")
    a = r.numbers(m, "a", "model.a", None)
    b = r.numbers(m, "b", "model.b", None)
    c = r.numbers(m, "c", "model.c", (1.0,))
    d = r.integer(m, "d", "model.d", 1)
    incremental = r.boolean(m, "incremental", "model.incremental", True)
    for name, p in (("model.a", a), ("model.b", b), ("model.c", c)):
        if len(p) - 1 > MAX_MODEL_ORDER:
            r.invalid(name, f"order {len(p) - 1} ({len(p)} coefficients)", f"at most order {MAX_MODEL_ORDER}")
        if not p:
            r.invalid(name, "[]", "needs at least one coefficient")
        bad = [v for v in p if not math.isfinite(v)]
        if bad:
            r.invalid(name, f64_text(bad[0]), "coefficients must be finite")
    for name, p in (("model.a", a), ("model.c", c)):
        if abs(p[0] - 1.0) > 1e-12:
            r.invalid(f"{name}[0]", f64_text(p[0]), "must be 1 (monic polynomial in q^-1)")
    if all(v == 0.0 for v in b):
        r.invalid("model.b", "[" + ", ".join(f64_text(v) for v in b) + "]", "must not be all zero")
    if d > MAX_DELAY:
        r.invalid("model.d", str(d), f"at most {MAX_DELAY} (MAX_DELAY)")
    if d == 0:
        r.invalid("model.d", "0", "the delay must be >= 1 sample")
    return Model(a=a, b=b, c=c, d=d, incremental=incremental)


def _limits(r: _Reader, ctl: dict[str, Any]) -> Limits:
    t = r.table(ctl, "limits", "controller.limits")
    lo = r.optional_number(t, "u_min", "controller.limits.u_min")
    hi = r.optional_number(t, "u_max", "controller.limits.u_max")
    du = r.optional_number(t, "du_max", "controller.limits.du_max")
    for name, v in (("u_min", lo), ("u_max", hi), ("du_max", du)):
        if v is not None and math.isnan(v):
            r.invalid(f"controller.limits.{name}", "NaN", "must be a number")
    if lo is not None and hi is not None and lo > hi:
        r.invalid("controller.limits.u_min", f64_text(lo), f"must be <= u_max = {f64_text(hi)}")
    if du is not None and du <= 0.0:
        r.invalid("controller.limits.du_max", f64_text(du), "must be > 0")
    return Limits(u_min=lo, u_max=hi, du_max=du)


def _reference(r: _Reader, raw: dict[str, Any]) -> tuple[tuple[float, float], ...]:
    if "reference" not in raw:
        return DEFAULT_REFERENCE
    t = r.table(raw, "reference", "reference")
    if "steps" not in t:
        r.missing("reference.steps")
    steps_raw = t["steps"]
    if not isinstance(steps_raw, list):
        r.invalid("reference.steps", repr(steps_raw), "must be an array of { t, value } tables")
    if not steps_raw:
        r.invalid("reference.steps", "[]", "needs at least one step")
    steps: list[tuple[float, float]] = []
    last_t = -math.inf
    for i, s in enumerate(steps_raw):
        at = f"reference.steps[{i}]"
        if not isinstance(s, dict):
            r.invalid(at, repr(s), "must be a table { t, value }")
        if "t" not in s:
            r.missing(f"{at}.t")
        if "value" not in s:
            r.missing(f"{at}.value")
        tt = r.number(s, "t", f"{at}.t", 0.0)
        v = r.number(s, "value", f"{at}.value", 0.0)
        if not math.isfinite(v):
            r.invalid(f"{at}.value", f64_text(v), "must be finite")
        if not math.isfinite(tt) or tt < last_t or tt < 0.0:
            r.invalid(f"{at}.t", f64_text(tt), "times must be finite, >= 0 and non-decreasing")
        last_t = tt
        steps.append((tt, v))
    return tuple(steps)


class _Reader:
    """Typed reads from TOML tables; every failure is a :class:`ScenarioError` naming the
    file and the dotted field, as ``{file}: field `{field}` = {value}: {reason}``."""

    def __init__(self, origin: str) -> None:
        self.origin = origin

    def invalid(self, field_: str, value: str, reason: str) -> None:
        raise ScenarioError(f"{self.origin}: field `{field_}` = {value}: {reason}")

    def missing(self, field_: str) -> None:
        raise ScenarioError(f"{self.origin}: field `{field_}` = (missing): required")

    def table(self, t: dict[str, Any], key: str, at: str, required: bool = False) -> dict[str, Any]:
        if key not in t:
            if required:
                raise ScenarioError(f"{self.origin}: missing field `{at}`")
            return {}
        v = t[key]
        if not isinstance(v, dict):
            self.invalid(at, repr(v), "must be a table")
        return v

    def number(self, t: dict[str, Any], key: str, at: str, default: float) -> float:
        v = t.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            self.invalid(at, repr(v), "must be a number")
        return float(v)

    def optional_number(self, t: dict[str, Any], key: str, at: str) -> float | None:
        return None if key not in t else self.number(t, key, at, 0.0)

    def integer(self, t: dict[str, Any], key: str, at: str, default: int) -> int:
        v = t.get(key, default)
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            self.invalid(at, repr(v), "must be a whole number >= 0")
        return v

    def optional_integer(self, t: dict[str, Any], key: str, at: str) -> int | None:
        return None if key not in t else self.integer(t, key, at, 0)

    def boolean(self, t: dict[str, Any], key: str, at: str, default: bool) -> bool:
        v = t.get(key, default)
        if not isinstance(v, bool):
            self.invalid(at, repr(v), "must be true or false")
        return v

    def numbers(self, t: dict[str, Any], key: str, at: str, default: tuple[float, ...] | None) -> tuple[float, ...]:
        if key not in t:
            if default is None:
                self.missing(at)
            return default  # type: ignore[return-value]
        v = t[key]
        if not isinstance(v, list) or any(isinstance(x, bool) or not isinstance(x, (int, float)) for x in v):
            self.invalid(at, repr(v), "must be an array of numbers")
        return tuple(float(x) for x in v)

    def pair(self, t: dict[str, Any], key: str, at: str, default: tuple[float, float]) -> tuple[float, float]:
        if key not in t:
            return default
        v = self.numbers(t, key, at, None)
        if len(v) != 2:
            self.invalid(at, repr(t[key]), "must be [low, high]")
        return (v[0], v[1])
