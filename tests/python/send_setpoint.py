"""Publish one live setpoint on a running stack straight onto its `setpoint` service (no
range check of `hil setpoint`'s own) and wait for the controller's answer (a test of
tests/tests/it/setpoints.rs): prints `applied at tick K` or `refused at tick K, y_r = Y` and
exits 0, or exits 1 after `--timeout-s` without an answer.

    python send_setpoint.py --stack NAME --value V [--timeout-s 10]
"""

import argparse
import sys
import time

from hil.names import StackNames
from hil.samples import ActuatorCommand, CommandFlags, Setpoint, SetpointHold
from hil.stack import Qos, Stack


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--stack", required=True)
    p.add_argument("--value", type=float, required=True)
    p.add_argument("--timeout-s", type=float, default=10.0)
    a = p.parse_args()
    stack = Stack(StackNames.parse(a.stack), f"sp-{id(a)}")
    commands = stack.receiver("command", ActuatorCommand, Qos.COMMAND, "command_event")
    setpoints = stack.sender("setpoint", Setpoint, Qos.SETPOINT, None)
    sent = time.clock_gettime_ns(time.CLOCK_MONOTONIC)
    setpoints.send(Setpoint(t_ns=sent, value=a.value, hold=SetpointHold.UNTIL_NEXT_STEP))
    deadline = time.monotonic() + a.timeout_s
    code = 1
    while time.monotonic() < deadline and code == 1:
        commands.wait(100_000_000)
        for c in commands.drain():
            if c.t_recv_ns < sent:
                continue
            if c.flags & CommandFlags.SETPOINT_REFUSED:
                print(f"refused at tick {c.k}, y_r = {c.y_r}")
                code = 0
                break
            if c.y_r == a.value:
                print(f"applied at tick {c.k}")
                code = 0
                break
    # Keep the publisher a moment: the monitor attaches lazily.
    time.sleep(0.3)
    setpoints.close()
    commands.close()
    stack.close()
    if code:
        print("no answer", file=sys.stderr)
    return code


if __name__ == "__main__":
    sys.exit(main())
