#!/usr/bin/env python3
"""A Modbus TCP device that *is* the CSTR of the paper's eq (37), for tests and demos.

An independent implementation (pymodbus, not the bridge's tokio-modbus): a server on
127.0.0.1:PORT that integrates the reactor on its own clock, one period per step, with the
cooling command read from its holding registers.

    python3 tools/cstr_device.py PORT [--period S] [--substeps N] [--log FILE] [--state FILE] [--frames]

Register map (0-based protocol addresses, unit id 1):
    input   0..=1  y  = x2, reactor temperature, f32, big-endian word order (high word first)
    input   2      heartbeat changes seen (u16, wrapping)
    holding 0..=1  u, cooling-jacket command, f32, big-endian word order
    holding 10     heartbeat, written by the bridge (u16)

Each step integrates eq (37)'s right-hand side over Ts = 0.3 (model time) with N explicit
Euler sub-steps of Ts/N: N = 1 is eq (37) exactly; a larger N is the continuous reactor
that eq (37) discretises (a real plant integrates its input continuously). Every written
u is appended to --log as `t_s,u` (CLOCK_MONOTONIC seconds), flushed per line. With
--state FILE the state is saved every step and a restarted device resumes from it, having
integrated the time it was down with the last command held (a PLC reboots, the reactor
does not). Stop it with SIGTERM or SIGKILL.

Needs pymodbus 3.16.1 (`python3 -m pip install pymodbus==3.16.1`); without it, or with a
release that lacks its simulator API, it says so and exits 2 before it listens.
"""

import argparse
import asyncio
import json
import logging
import math
import os
import struct
import sys
import time

# The pymodbus release this device is written against (its simulator API changes between
# releases); tests/src/device.rs installs the same one.
PYMODBUS = "3.16.1"

try:
    from pymodbus.server import ModbusTcpServer
    from pymodbus.simulator import DataType, SimData, SimDevice
except ImportError as e:  # not installed, or a release without this API
    try:
        import pymodbus

        found = f"pymodbus {getattr(pymodbus, '__version__', '(unknown version)')} is installed"
    except ImportError:
        found = "pymodbus is not installed"
    print(
        f"cstr_device.py: needs pymodbus {PYMODBUS} ({found}: {e}); "
        f"install it with: python3 -m pip install pymodbus=={PYMODBUS}",
        file=sys.stderr,
    )
    sys.exit(2)

DA, PHI, B, BETA, TS = 0.072, 20.0, 8.0, 0.3, 0.3  # paper section 5, Ts in model time
Y_REG, HB_SEEN_REG, U_REG, HB_REG = 0, 2, 0, 10
UNIT_ID = 1


def f32_words(v):
    return list(struct.unpack(">HH", struct.pack(">f", v)))


def words_f32(hi, lo):
    return struct.unpack(">f", struct.pack(">HH", hi, lo))[0]


class Reactor:
    def __init__(self, args):
        self.args = args
        self.x1, self.x2, self.u = 0.0, 0.0, 0.0
        self.holding = [0] * 16
        self.heartbeat, self.heartbeats_seen = None, 0
        self.log = open(args.log, "a", buffering=1) if args.log else None
        if args.state and os.path.exists(args.state):
            with open(args.state) as fh:
                s = json.load(fh)
            self.x1, self.x2, self.u = s["x1"], s["x2"], s["u"]
            down = max(0.0, time.time() - s["wall_s"])
            for _ in range(min(int(down / args.period), 100_000)):
                self.step()
        self.holding[U_REG : U_REG + 2] = f32_words(self.u)

    def step(self):
        h = TS / self.args.substeps
        for _ in range(self.args.substeps):
            r = DA * (1.0 - self.x1) * math.exp(self.x2 / (1.0 + self.x2 / PHI))
            self.x1, self.x2 = (
                self.x1 - h * self.x1 + h * r,
                self.x2 - h * self.x2 * (1.0 + BETA) + h * BETA * self.u + h * B * r,
            )

    def save(self):
        if self.args.state:
            tmp = self.args.state + ".tmp"
            with open(tmp, "w") as fh:
                json.dump({"x1": self.x1, "x2": self.x2, "u": self.u, "wall_s": time.time()}, fh)
            os.replace(tmp, self.args.state)

    async def action(self, fc, start, address, count, registers, values):
        """pymodbus calls this on every request, before it applies a write."""
        if fc == 4:  # read input registers: serve the current state
            regs = f32_words(self.x2) + [self.heartbeats_seen & 0xFFFF]
            registers[Y_REG - start : Y_REG - start + len(regs)] = regs
        elif values is not None and fc in (6, 16):
            self.holding[address : address + len(values)] = list(values)
            if address <= U_REG + 1 and address + len(values) > U_REG:
                self.u = words_f32(*self.holding[U_REG : U_REG + 2])
                if self.log:
                    self.log.write(f"{time.monotonic():.6f},{self.u!r}\n")
            if address <= HB_REG < address + len(values):
                hb = self.holding[HB_REG]
                if hb != self.heartbeat:
                    self.heartbeats_seen += 1
                self.heartbeat = hb
        return None

    async def integrate(self):
        t0 = time.monotonic()
        j = 0
        while True:
            j += 1
            await asyncio.sleep(max(0.0, t0 + j * self.args.period - time.monotonic()))
            self.step()
            self.save()


def one_line(record):
    """Keep a pymodbus message's first part: a client that disconnects (every reconnect of
    the bridge) would otherwise print the last 20 raw frames each time."""
    msg = record.getMessage()
    if "\n>>>>>" in msg:
        record.msg, record.args = msg.split("\n>>>>>", 1)[0], ()
    return True


async def main():
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("port", type=int)
    p.add_argument("--period", type=float, default=0.3, help="wall-clock seconds per step")
    p.add_argument("--substeps", type=int, default=1, help="Euler sub-steps per step")
    p.add_argument("--log", help="append every written u here")
    p.add_argument("--state", help="save/resume the reactor state here")
    p.add_argument(
        "--frames",
        action="store_true",
        help="keep pymodbus's frame dumps (>>>>> recv: ...) in its error messages",
    )
    args = p.parse_args()
    if not args.frames:
        logging.getLogger("pymodbus.logging").addFilter(one_line)
    if not (args.period > 0 and args.substeps >= 1):
        sys.exit("--period must be > 0 and --substeps >= 1")
    reactor = Reactor(args)
    blocks = (
        [SimData(0, count=16, values=False, datatype=DataType.BITS)],
        [SimData(0, count=16, values=False, datatype=DataType.BITS)],
        [SimData(0, count=16, values=0, datatype=DataType.REGISTERS)],
        [SimData(0, count=16, values=0, datatype=DataType.REGISTERS)],
    )
    device = SimDevice(UNIT_ID, simdata=blocks, action=reactor.action)
    server = ModbusTcpServer(device, address=("127.0.0.1", args.port))
    task = asyncio.create_task(reactor.integrate())
    print(f"cstr_device: 127.0.0.1:{args.port} period {args.period} s, {args.substeps} substeps", flush=True)
    try:
        await server.serve_forever()
    finally:
        task.cancel()


if __name__ == "__main__":
    asyncio.run(main())
