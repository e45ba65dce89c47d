"""Open a running stack's `sensor` service with a mirror of the wrong size (a test of
tests/tests/it/python_controller.rs): the package must refuse it, naming the service, the
offered and the expected type and size, and exit 2.

    python wrong_mirror.py --stack NAME
"""

import argparse
import ctypes
import sys

from hil.errors import HilError
from hil.names import Qos, StackNames
from hil.stack import Stack


class ShortSensorSample(ctypes.Structure):
    """`hil::SensorSample` without its last four fields: 40 bytes instead of 64."""

    _fields_ = [
        ("seq", ctypes.c_uint64),
        ("k", ctypes.c_uint64),
        ("t_sched_ns", ctypes.c_uint64),
        ("t_pub_ns", ctypes.c_uint64),
        ("cmd_arrival_ns", ctypes.c_uint64),
    ]

    @staticmethod
    def type_name() -> str:
        return "hil::SensorSample"


def main() -> int:
    p = argparse.ArgumentParser()
    p.add_argument("--stack", required=True)
    a = p.parse_args()
    stack = Stack(StackNames.parse(a.stack), "probe")
    try:
        stack.receiver("sensor", ShortSensorSample, Qos.SENSOR, None)
    except HilError as e:
        print(e, file=sys.stderr)
        return 2
    finally:
        stack.close()
    print("opened: the wrong mirror was not refused")
    return 0


if __name__ == "__main__":
    sys.exit(main())
