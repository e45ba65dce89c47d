"""Any RST law the stack designs (UHPC, GPC, GMV, MV, PID) as a Python controller with numpy.

    python examples/python/rst.py --scenario scenarios/fig4.toml --stack NAME \
        [--design DESIGN.json] [--hil PATH/TO/hil]

The law's polynomials come from ``hil design --json`` on the scenario's ``[model]`` and
``[controller]`` table (run here with the scenario's tuning, unless ``--design`` names a
file holding that JSON): ``r`` (R as applied), ``s``, ``t``, ``d`` and ``law``. The rest of
the law's form is fixed by the law (``controller/src/design/``):

- UHPC, GMV, MV: T filters the reference with a lead of d samples,
  Σ_i t_i y_r(k + d − i); incremental (Δu) when the model is (``model.incremental``);
- GPC: T holds the preview gains, Σ_{j=1..Ny} t_{j−1} y_r(k + j); incremental;
- PID: Σ_i t_i y_r(k − i) (lead 0); incremental.

Each tick runs the iteration of ``controller/src/rst_runtime.rs``:

    v = ( Σ_i t_i y_r(k + o_i) − Σ_i s_i y(k−i) − Σ_{i≥1} r_i w(k−i) ) / r_0

with w = Δu (incremental) or u (positional), then the rate limit |Δu| ≤ du_max and the range
[u_min, u_max]; the memory keeps what was applied after the limits (anti-windup). The sum is
taken in the Rust order, one term after the other (``np.add.accumulate``, which adds
sequentially, not numpy's pairwise ``sum``), so that the trajectory is the Rust law's bit
for bit. A sample that must not be used holds u(k−1); an input the plant applied other than
the one sent (its clamp, a missed command) is taken into the memory
(``Controller::note_applied``); a restarted process rebuilds the memory from the plant's
history (``Controller::resume``).

Like the Rust controller it refuses a design whose closed loop is unstable on its design
model unless ``controller.allow_unstable = true``. It does not apply an ``[excitation]``.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import hil
from hil import Command, Tick
from hil.scenario import Limits, Scenario


def design_args(sc: Scenario) -> list[str]:
    """The ``hil design`` arguments of the scenario's law (the flags its law takes)."""
    a = ["design", "--law", sc.law, "--model", str(sc.path), "--ts", repr(sc.ts), "--json"]
    if sc.law in ("uhpc", "gpc") and sc.ny is not None:
        a += ["--ny", str(sc.ny)]
    if sc.law == "gpc" and sc.nu is not None:
        a += ["--nu", str(sc.nu)]
    if sc.law in ("uhpc", "gpc", "gmv") or (sc.law == "pid" and sc.lambda_ > 0.0):
        a += ["--lambda", repr(sc.lambda_)]
    if sc.law == "pid":
        for name in ("kp", "ki", "kd", "tf"):
            v = getattr(sc, name)
            if v is not None:
                a += [f"--{name}", repr(v)]
    return a


def find_hil(given: str | None) -> str:
    """The ``hil`` executable: ``--hil``, else ``$HIL_BIN``, else ``hil`` on PATH, else the
    workspace's ``target/release/hil`` (this file is in ``examples/python/``)."""
    for candidate in (given, os.environ.get("HIL_BIN"), shutil.which("hil")):
        if candidate:
            return candidate
    here = Path(__file__).resolve().parents[2] / "target" / "release" / "hil"
    if here.exists():
        return str(here)
    raise hil.ArgumentError("cannot find the hil executable: give --hil PATH or set HIL_BIN")


def run_design(sc: Scenario, hil_bin: str) -> dict[str, Any]:
    """The JSON of ``hil design`` for the scenario's law."""
    cmd = [hil_bin, *design_args(sc)]
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, check=False)
    except OSError as e:
        raise hil.ArgumentError(f"cannot run {hil_bin}: {e.strerror}") from None
    if p.returncode != 0:
        last = (p.stderr.strip().splitlines() or ["(no message)"])[-1]
        raise hil.ScenarioError(f"{sc.path}: hil design failed: {last}")
    return json.loads(p.stdout)


class RstRuntime:
    """``RstRuntime`` with numpy arrays: coefficients over r_0, memory newest first.
    Units: y and y_r in units of y, u in units of u."""

    def __init__(self, r: list[float], s: list[float], taps: list[tuple[int, float]],
                 incremental: bool, limits: Limits, u0: float) -> None:
        r0 = r[0]
        self.incremental = incremental
        self.r = np.array(r[1:], dtype=np.float64) / r0  # r_1 … r_nr over r_0
        self.s = np.array(s, dtype=np.float64) / r0  # s_0 … s_ns over r_0
        self.tap_offsets = np.array([o for o, _ in taps], dtype=np.int64)
        self.tap_gains = np.array([t for _, t in taps], dtype=np.float64) / r0
        self.u_min, self.u_max, self.du_max = limits.u_min, limits.u_max, limits.du_max
        self.y_hist = np.zeros(max(len(self.s) - 1, 0))  # y(k−1), y(k−2), …
        self.w_hist = np.full(len(self.r), 0.0 if incremental else u0)  # w(k−1), …
        self.u_prev = u0  # u(k−1)
        self.started = False

    def step(self, k: int, y: float, reference: Callable[[int], float]) -> Command:
        """u(k) from y(k); ``reference(j)`` is y_r(j)."""
        if not self.started:
            self.y_hist[:] = y
            self.started = True
        refs = np.fromiter((reference(k + int(o)) for o in self.tap_offsets), np.float64, len(self.tap_offsets))
        # acc = 0; acc += t_i y_r(k + o_i) …; acc −= s_0 y(k); acc −= s_i y(k−i) …; acc −= r_i w(k−i) …
        terms = np.concatenate(([0.0], self.tap_gains * refs, [-(self.s[0] * y)],
                                -(self.s[1:] * self.y_hist), -(self.r * self.w_hist)))
        acc = float(np.add.accumulate(terms)[-1])
        if self.incremental:
            u, du, saturated = self.limit(self.u_prev + acc, acc)
        else:
            u, du, saturated = self.limit(acc, acc - self.u_prev)
        if not (math.isfinite(u) and math.isfinite(du)):
            # Never a NaN out of the law: hold u(k−1), start the memory again.
            self.w_hist[:] = 0.0 if self.incremental else self.u_prev
            self.started = False
            return Command(self.within_limits(self.u_prev), 0.0, held=True)
        shift_in(self.w_hist, du if self.incremental else u)
        shift_in(self.y_hist, y)
        self.u_prev = u
        return Command(u, du, saturated=saturated)

    def limit(self, u_law: float, du_law: float) -> tuple[float, float, bool]:
        """The rate limit, then the range limit, applied to the law's (u, Δu)."""
        u, du, sat = u_law, du_law, False
        if self.du_max is not None and abs(du) > self.du_max:
            du = math.copysign(1.0, du) * self.du_max
            u = self.u_prev + du
            sat = True
        if self.u_max is not None and u > self.u_max:
            u, sat = self.u_max, True
        if self.u_min is not None and u < self.u_min:
            u, sat = self.u_min, True
        if sat:
            du = u - self.u_prev
        return u, du, sat

    def within_limits(self, u: float) -> float:
        """``u`` clamped to [u_min, u_max] (Rust's ``f64::min``/``max``)."""
        if self.u_max is not None:
            u = self.u_max if math.isnan(u) else min(u, self.u_max)
        if self.u_min is not None:
            u = self.u_min if math.isnan(u) else max(u, self.u_min)
        return u

    def hold(self) -> float:
        """u(k) = u(k−1); the memory advances with the held values and the last good y."""
        shift_in(self.w_hist, 0.0 if self.incremental else self.u_prev)
        if self.started and len(self.y_hist):
            shift_in(self.y_hist, float(self.y_hist[0]))
        return self.within_limits(self.u_prev)

    def note_applied(self, u_applied: float) -> None:
        """The plant applied ``u_applied`` over the last period: when it differs from
        u(k−1), the memory takes it (``note_applied`` then ``correct_last_u``)."""
        if not math.isfinite(u_applied) or u_applied == self.u_prev:
            return
        u = self.u_prev + (u_applied - self.u_prev)
        w = None
        if len(self.w_hist):
            w = u - (self.u_prev - float(self.w_hist[0])) if self.incremental else u
        if not math.isfinite(u) or (w is not None and not math.isfinite(w)):
            return
        if w is not None:
            self.w_hist[0] = w
        self.u_prev = u

    def resume(self, history: list[tuple[float, float]]) -> None:
        """Bumpless re-entry from the plant's (y(j), u_applied(j)), oldest first, ending with
        the sample about to be answered (``Controller::resume``, ``RstRuntime::restore``)."""
        n = 0
        for y, u in reversed(history):
            if not (math.isfinite(y) and math.isfinite(u)):
                break
            n += 1
        tail = history[len(history) - n:]
        if not tail:
            return
        y_past = [y for y, _ in reversed(tail)][1:]  # y(k−1), y(k−2), …
        u_past = [u for _, u in reversed(tail)]  # u(k−1), u(k−2), …
        for i in range(len(self.y_hist)):
            self.y_hist[i] = y_past[min(i, len(y_past) - 1)] if y_past else math.nan
        for i in range(len(self.w_hist)):
            if self.incremental:
                self.w_hist[i] = u_past[i] - u_past[i + 1] if i + 1 < len(u_past) else 0.0
            else:
                self.w_hist[i] = u_past[min(i, len(u_past) - 1)]
        self.u_prev = u_past[0]
        self.started = bool(y_past)


def shift_in(hist: np.ndarray, v: float) -> None:
    """Newest first: ``v`` becomes element 0, the oldest falls out."""
    if len(hist):
        hist[1:] = hist[:-1].copy()
        hist[0] = v


def reference_taps(design: dict[str, Any], incremental_model: bool) -> tuple[list[tuple[int, float]], bool]:
    """(offset, t) taps on y_r(k + offset) and the incremental flag of a designed law: as
    ``hil design --json`` gives them (``reference_taps``, ``incremental``), or, from a JSON
    written before those keys existed, derived from the law as ``design/mod.rs`` does."""
    if "reference_taps" in design and "incremental" in design:
        return [(int(o), float(c)) for o, c in design["reference_taps"]], bool(design["incremental"])
    t = [float(v) for v in design["t"]]
    law = design["law"]
    if law == "gpc":
        return [(j + 1, c) for j, c in enumerate(t)], True
    if law == "pid":
        return [(-i, c) for i, c in enumerate(t)], True
    d = int(design["d"])
    return [(d - i, c) for i, c in enumerate(t)], incremental_model


class Rst(hil.Controller):
    """The scenario's law, designed by ``hil design``, run with numpy."""

    preview_len = 0  # the law reads its references through tick.reference(j)

    def on_start(self) -> None:
        p = hil.ArgumentParser(prog="rst.py")
        p.add_argument("--design", help="the JSON of `hil design ... --json` for this scenario")
        p.add_argument("--hil", help="the hil executable (default: $HIL_BIN, PATH, target/release/hil)")
        opts = p.parse_args(self.argv)
        sc = self.scenario
        if opts.design:
            try:
                design = json.loads(Path(opts.design).read_text(encoding="utf-8"))
            except (OSError, ValueError) as e:
                raise hil.ArgumentError(f"--design {opts.design}: {e}") from None
        else:
            design = run_design(sc, find_hil(opts.hil))
        if design["law"] != sc.law or int(design["d"]) != sc.d:
            raise hil.ScenarioError(
                f"{sc.path}: the design is law {design['law']} with d = {design['d']}, the scenario "
                f"law {sc.law} with d = {sc.d}"
            )
        if not design.get("stable", True) and not sc.controller.get("allow_unstable", False):
            raise hil.ScenarioError(
                f"{sc.path}: field `controller` = {sc.law}: the design predicts an unstable closed "
                "loop; change the tuning, or set controller.allow_unstable = true to run it anyway"
            )
        taps, incremental = reference_taps(design, sc.model.incremental)
        self.law = RstRuntime([float(v) for v in design["r"]], [float(v) for v in design["s"]],
                              taps, incremental, sc.limits, sc.u0)
        self.log(f"RST {design['law']} Ny = {design['ny']} λ = {design['lambda']}: "
                 f"{len(design['r'])} + {len(design['s'])} + {len(design['t'])} coefficients, "
                 f"{'incremental' if incremental else 'positional'}")

    def step(self, tick: Tick) -> Command:
        if tick.answered > 0:
            self.law.note_applied(tick.u_applied)
        return self.law.step(tick.k, tick.y, tick.reference)

    def on_hold(self, tick: Tick) -> Command:
        if tick.answered > 0:
            self.law.note_applied(tick.u_applied)
        return Command(self.law.hold(), 0.0)

    def on_restart(self, history: list[tuple[float, float]]) -> None:
        self.law.resume(history)


if __name__ == "__main__":
    sys.exit(hil.run(Rst))
