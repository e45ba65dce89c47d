"""The scenario's PID as a Python controller, bit for bit the Rust law's.

    python examples/python/pid.py --scenario scenarios/SCENARIO.toml --stack NAME

The scenario's ``[controller]`` table gives ``law = "pid"``, the gains ``kp``
(dimensionless), ``ki`` (1/s), ``kd`` (s), optionally the derivative filter's time constant
``tf`` (s), and the actuator limits. The law is the one of ``controller/src/design/pid.rs``,
run as ``controller/src/rst_runtime.rs`` runs it, with every product and sum in the Rust
order, so that a lockstep run gives the Rust PID's trajectory to the last bit.

The velocity form
-----------------
A positional PID computes u(k) = Kp e(k) + Ki Ts Σ e(j) + Kd (e(k) − e(k−1)) / Ts from the
error e = y_r − y. This one computes the increment Δu(k) = u(k) − u(k−1) instead, which is
the positional law with Δ = 1 − q^-1 applied to both sides:

    Δu(k) = Kp Δe(k) + Ki Ts e(k) + (Kd / Ts) Δ²e(k)

The integral term becomes Ki Ts e(k): the sum is held by u(k−1) itself. So the law carries
no integrator state that could wind up: when the actuator limits clamp Δu, the memory keeps
the increment really applied (anti-windup), and a restarted controller resumes from the
plant's u(k−1) without a bump. With the derivative filter 1 / (1 + Tf s), discretised
backwards with a = Tf / (Tf + Ts), both sides are multiplied by (1 − a q^-1):

    (1 − a q^-1) Δu(k) = [Kp Δ (1 − a q^-1) + Ki Ts (1 − a q^-1) + Kd/(Tf + Ts) Δ²] e(k)

which is the RST form R(q^-1) Δu(k) = T(q^-1) y_r(k) − S(q^-1) y(k) with R = 1 − a q^-1
(R = 1 without a filter) and S = T = the bracket: three coefficients s0, s1, s2 (four with
the filter). Each tick evaluates

    Δu(k) = Σ t_i y_r(k − i) − Σ s_i y(k − i) − Σ_{i≥1} r_i Δu(k − i)      (r0 = 1)

then applies the rate limit |Δu| ≤ du_max and the range [u_min, u_max], and
u(k) = u(k−1) + Δu(k).

Missing gains: the Rust law derives them from a GMV design on the scenario's model; this
example needs all three (``examples/python/rst.py`` runs any designed law, that one too).
Like the Rust law, it starts bumplessly from u(−1) = ``plant.u0`` and y(k<0) = y(0).
"""

from __future__ import annotations

import math
import sys
from collections.abc import Callable, Sequence

import hil
from hil import Command, Tick


class Poly:
    """A polynomial in q^-1, coefficients q^0 first: the arithmetic of
    ``controller/src/poly.rs`` (products and sums in its order, so that the coefficients are
    the same floats)."""

    def __init__(self, coeffs: Sequence[float]) -> None:
        self.c = [float(v) for v in coeffs]

    def coeff(self, i: int) -> float:
        """Coefficient of q^-i (0.0 beyond the stored length)."""
        return self.c[i] if i < len(self.c) else 0.0

    def __mul__(self, o: Poly) -> Poly:
        if not self.c or not o.c:
            return Poly([])
        c = [0.0] * (len(self.c) + len(o.c) - 1)
        for i, a in enumerate(self.c):
            for j, b in enumerate(o.c):
                c[i + j] += a * b
        return Poly(c)

    def __add__(self, o: Poly) -> Poly:
        n = max(len(self.c), len(o.c))
        return Poly([self.coeff(i) + o.coeff(i) for i in range(n)])

    def scaled(self, k: float) -> Poly:
        return Poly([v * k for v in self.c])


def design_pid(kp: float, ki: float, kd: float, tf: float | None, ts: float) -> tuple[Poly, Poly, Poly]:
    """R, S, T of the PID with period ``ts`` (s), exactly as ``design_pid`` computes them."""
    tf0 = 0.0 if tf is None else tf
    a = tf0 / (tf0 + ts)
    filt = Poly([1.0, -a])  # 1 − a q^-1, the derivative filter's denominator
    delta = Poly([1.0, -1.0])  # Δ = 1 − q^-1
    p = (delta * filt).scaled(kp)  # Kp Δ (1 − a q^-1)
    i = filt.scaled(ki * ts)  # Ki Ts (1 − a q^-1)
    dd = (delta * delta).scaled(kd / (tf0 + ts))  # Kd/(Tf + Ts) Δ²
    s = (p + i) + dd
    r = filt if tf is not None else Poly([1.0])
    return r, s, s


class IncrementalRst:
    """``RstRuntime`` of the incremental form, in plain Python: one RST iteration per tick
    with actuator limits, anti-windup, bumpless start, hold, correction to the applied input
    and restore from the plant's history. Units: y and y_r in units of y, u in units of u."""

    def __init__(self, r: Poly, s: Poly, t: Poly, lead: int, limits: hil.scenario.Limits, u0: float) -> None:
        r0 = r.coeff(0)
        self.r = [v / r0 for v in r.c[1:]]  # r_1 … r_nr over r_0
        self.s = [v / r0 for v in s.c]  # s_0 … s_ns over r_0
        self.taps = [(lead - i, v / r0) for i, v in enumerate(t.c)]  # (offset, t_i / r_0)
        self.u_min, self.u_max, self.du_max = limits.u_min, limits.u_max, limits.du_max
        self.y_hist = [0.0] * max(len(self.s) - 1, 0)  # y(k−1), y(k−2), …
        self.w_hist = [0.0] * len(self.r)  # Δu(k−1), Δu(k−2), …
        self.u_prev = u0  # u(k−1)
        self.started = False

    def step(self, k: int, y: float, reference: Callable[[int], float]) -> Command:
        """u(k) from y(k); ``reference(j)`` is y_r(j)."""
        if not self.started:
            self.y_hist = [y] * len(self.y_hist)  # the loop starts at rest on y(0)
            self.started = True
        acc = 0.0
        for o, t in self.taps:
            acc += t * reference(k + o)
        acc -= self.s[0] * y
        for s, yh in zip(self.s[1:], self.y_hist):
            acc -= s * yh
        for r, w in zip(self.r, self.w_hist):
            acc -= r * w
        u, du, saturated = self.limit(self.u_prev + acc, acc)
        if not (math.isfinite(u) and math.isfinite(du)):
            # Never a NaN out of the law: hold u(k−1) and start the memory again.
            self.w_hist = [0.0] * len(self.w_hist)
            self.started = False
            return Command(self.within_limits(self.u_prev), 0.0, held=True)
        shift_in(self.w_hist, du)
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
        """u(k) = u(k−1) for a sample that must not be used; the memory advances with Δu = 0
        and the last good y, so the law re-enters without a kick."""
        shift_in(self.w_hist, 0.0)
        if self.started and self.y_hist:
            shift_in(self.y_hist, self.y_hist[0])
        return self.within_limits(self.u_prev)

    def note_applied(self, u_applied: float) -> None:
        """The plant applied ``u_applied`` over the last period (``Controller::note_applied``):
        when it differs from u(k−1), the memory takes the applied value."""
        if not math.isfinite(u_applied) or u_applied == self.u_prev:
            return
        u = self.u_prev + (u_applied - self.u_prev)
        w = u - (self.u_prev - self.w_hist[0]) if self.w_hist else None
        if not math.isfinite(u) or (w is not None and not math.isfinite(w)):
            return
        if w is not None:
            self.w_hist[0] = w
        self.u_prev = u

    def resume(self, history: list[tuple[float, float]]) -> None:
        """Bumpless re-entry from the plant's (y(j), u_applied(j)), oldest first, ending with
        the sample about to be answered (``Controller::resume`` and ``RstRuntime::restore``)."""
        n = 0
        for y, u in reversed(history):
            if not (math.isfinite(y) and math.isfinite(u)):
                break
            n += 1
        tail = history[len(history) - n :]
        if not tail:
            return
        y_past = [y for y, _ in reversed(tail)][1:]  # y(k−1), y(k−2), …
        u_past = [u for _, u in reversed(tail)]  # u(k−1), u(k−2), …
        for i in range(len(self.y_hist)):
            self.y_hist[i] = y_past[min(i, len(y_past) - 1)] if y_past else math.nan
        for i in range(len(self.w_hist)):
            self.w_hist[i] = u_past[i] - u_past[i + 1] if i + 1 < len(u_past) else 0.0
        self.u_prev = u_past[0]
        self.started = bool(y_past)


def shift_in(hist: list[float], v: float) -> None:
    """Newest first: ``v`` becomes element 0, the oldest falls out."""
    if hist:
        hist.insert(0, v)
        hist.pop()


class Pid(hil.Controller):
    """The scenario's PID."""

    preview_len = 0  # the PID reads y_r(k), y_r(k−1), … only

    def on_start(self) -> None:
        sc = self.scenario
        if sc.law != "pid":
            raise hil.ScenarioError(f"{sc.path}: field `controller.law` = \"{sc.law}\": this example runs law = \"pid\"")
        missing = [g for g in ("kp", "ki", "kd") if getattr(sc, g) is None]
        if missing:
            raise hil.ScenarioError(
                f"{sc.path}: field `controller.{missing[0]}` = (missing): pid.py needs kp, ki and kd "
                "(the Rust law derives missing gains from a GMV design: run examples/python/rst.py)"
            )
        r, s, t = design_pid(sc.kp, sc.ki, sc.kd, sc.tf, sc.ts)
        self.law = IncrementalRst(r, s, t, lead=0, limits=sc.limits, u0=sc.u0)
        self.log(f"PID kp = {sc.kp} ki = {sc.ki} kd = {sc.kd} tf = {sc.tf}: R = {r.c}, S = T = {s.c}")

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
    sys.exit(hil.run(Pid))
