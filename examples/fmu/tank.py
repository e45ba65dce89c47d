"""A heated tank as an FMI 2.0 co-simulation FMU (pythonfmu 0.7.0).

The tank is a first-order-plus-dead-time (FOPDT) process:

    tau * dy/dt = K * u(t - theta) - y(t)

    u      input      heater power                                   [kW]
    y      output     temperature of the contents above ambient      [K]
    K      parameter  static gain (steady-state rise per unit power)  [K/kW]
    tau    parameter  time constant                                   [s]
    theta  parameter  dead time (transport delay of the heat)         [s]
    y0     parameter  temperature rise at the start time              [K]

Value references follow the registration order: u 0, y 1, K 2, tau 3, theta 4, y0 5.

Integration is exact for an input held over each communication step (zero-order
hold, which is what a co-simulation master does between steps):

    y[k+1] = y[k] + (K * u_delayed[k] - y[k]) * (1 - exp(-h / tau))

where h is the step size and u_delayed[k] the input applied round(theta / h) steps
earlier, kept in a FIFO of past inputs. The dead time is therefore quantised to a
whole number of steps (exact when theta is a multiple of h, as with the defaults and
the stack's 0.3 s period). Before the start time the tank is taken to have been at
rest at y0: the FIFO starts filled with the input that holds y0 in steady state,
y0 / K (0 when K = 0). Should the master change h so that round(theta / h) changes,
the FIFO is resized keeping its newest inputs (an approximation of the dead time only
while the inputs of the old step size pass through it).

Build it with `pythonfmu build -f examples/fmu/tank.py -d DIR` (DIR/Tank.fmu).
"""

import math
from collections import deque
from xml.etree.ElementTree import SubElement

from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real
from pythonfmu.default_experiment import DefaultExperiment


class Tank(Fmi2Slave):
    """The heated tank: heater power u [kW] in, temperature rise y [K] out."""

    author = "hil"
    description = (
        "Heated tank, first order plus dead time: tau dy/dt = K u(t - theta) - y; "
        "u heater power [kW], y temperature above ambient [K]"
    )
    default_experiment = DefaultExperiment(start_time=0.0, stop_time=30.0, step_size=0.3)

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        self.u = 0.0
        self.y = 0.0
        self.K = 2.0
        self.tau = 5.0
        self.theta = 0.9
        self.y0 = 0.0
        self._fifo = None
        self._n = 0
        self.register_variable(
            Real("u", causality=Fmi2Causality.input, description="heater power [kW]")
        )
        self.register_variable(
            Real(
                "y",
                causality=Fmi2Causality.output,
                description="temperature of the contents above ambient [K]",
            )
        )
        for name, text in (
            ("K", "static gain [K/kW]"),
            ("tau", "time constant [s], > 0"),
            ("theta", "dead time [s], >= 0"),
            ("y0", "temperature above ambient at the start time [K]"),
        ):
            self.register_variable(
                Real(
                    name,
                    causality=Fmi2Causality.parameter,
                    variability=Fmi2Variability.fixed,
                    description=text,
                )
            )

    def to_xml(self, model_options=dict()):
        """pythonfmu's description plus the InitialUnknowns it leaves out.

        y is an output with initial="calculated" (y = y0 at initialization), which FMI 2.0
        requires under ModelStructure/InitialUnknowns; pythonfmu 0.7.0 lists Outputs only,
        and fmpy.validate_fmu rejects the FMU without it.
        """
        root = super().to_xml(model_options)
        index = {v.name: i + 1 for i, v in enumerate(self.vars.values())}
        unknowns = SubElement(root.find("ModelStructure"), "InitialUnknowns")
        SubElement(unknowns, "Unknown", index=str(index["y"]), dependencies=str(index["y0"]))
        return root

    def exit_initialization_mode(self):
        """Start at rest at y0; the dead-time FIFO is sized at the first step."""
        if not self.tau > 0.0:
            raise ValueError(f"tau must be > 0 s, got {self.tau}")
        if not self.theta >= 0.0:
            raise ValueError(f"theta must be >= 0 s, got {self.theta}")
        self.y = self.y0
        self._fifo = None

    def _resize(self, h):
        """Size the FIFO for step size h: round(theta / h) past inputs, newest last.

        At the first step it is filled with the steady-state input of y0. Later (a master
        that changed h) the newest inputs are kept: a longer FIFO repeats the oldest one
        at its front, a shorter one drops the oldest.
        """
        n = int(round(self.theta / h))
        if self._fifo is None:
            fill = self.y0 / self.K if self.K != 0.0 else 0.0
            self._fifo = deque([fill] * n)
        else:
            oldest = self._fifo[0] if self._fifo else self.u
            while len(self._fifo) < n:
                self._fifo.appendleft(oldest)
            while len(self._fifo) > n:
                self._fifo.popleft()
        self._n = n

    def do_step(self, current_time, step_size):
        """Advance from current_time by step_size [s], u held over the step."""
        h = float(step_size)
        if h <= 0.0:
            return False
        # A master computes h as t_next - t, which differs from step to step in the last
        # bits (0.3 vs 0.30000000000000004): only a changed FIFO length resizes it.
        if self._fifo is None or int(round(self.theta / h)) != self._n:
            self._resize(h)
        self._fifo.append(self.u)
        u_delayed = self._fifo.popleft()
        self.y += (self.K * u_delayed - self.y) * (1.0 - math.exp(-h / self.tau))
        return True
