"""A controller that answers late on purpose (a test of tests/tests/it/python_controller.rs):
u = plant.u0 always, but ticks LATE_FROM .. LATE_FROM+3 are answered after sleeping
`--late-periods` periods, so the plant counts them `command_late` and its watchdog trips.

    python late_controller.py --scenario F --stack S --time-scale N [--late-from K]
"""

import argparse
import sys
import time

import hil


class Late(hil.Controller):
    preview_len = 0

    def on_start(self) -> None:
        p = argparse.ArgumentParser()
        p.add_argument("--late-from", type=int, default=100)
        p.add_argument("--late-periods", type=float, default=6.0)
        a = p.parse_args(self.argv)
        self.late_from = a.late_from
        scale = self.time_scale or 1.0
        self.sleep_s = a.late_periods * self.scenario.ts / scale

    def step(self, tick: hil.Tick) -> float:
        if self.late_from <= tick.k < self.late_from + 4:
            time.sleep(self.sleep_s)
        return self.scenario.u0


if __name__ == "__main__":
    sys.exit(hil.run(Late))
