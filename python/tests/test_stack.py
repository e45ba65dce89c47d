"""Tests of the iceoryx2 side: a stack's services opened as the Rust processes open them,
the messages of a refused open, and the loop's rules against a scripted plant.

    python -m unittest discover -s python/tests

Each test uses a stack of its own (``pytest_<pid>_<n>``) and removes its domain after.
"""

from __future__ import annotations

import ctypes
import itertools
import math
import os
import shutil
import unittest
from pathlib import Path

import iceoryx2 as iox

from hil.controller import Controller
from hil.errors import TransportError
from hil.loop import ControlLoop
from hil.names import Qos, StackNames
from hil.rt import RtObtained
from hil.samples import ActuatorCommand, CommandFlags, Quality, SensorFlags, SensorSample, Setpoint, SetpointHold, Stats
from hil.scenario import parse
from hil.service_info import parse_details, pubsub_info
from hil.stack import Stack
from hil.tick import Command, Tick

_count = itertools.count()


def fresh_stack() -> StackNames:
    return StackNames.parse(f"pytest_{os.getpid()}_{next(_count)}")


def remove_domain(n: StackNames) -> None:
    for f in Path("/dev/shm").glob(f"{n.iox_prefix}*"):
        f.unlink(missing_ok=True)
    shutil.rmtree(n.iox_root_path, ignore_errors=True)


class Short(ctypes.Structure):
    """`hil::SensorSample` cut to 40 bytes."""

    _fields_ = [(f, ctypes.c_uint64) for f in ("seq", "k", "t_sched_ns", "t_pub_ns", "cmd_arrival_ns")]

    @staticmethod
    def type_name() -> str:
        return "hil::SensorSample"


class Services(unittest.TestCase):
    def setUp(self) -> None:
        self.names = fresh_stack()
        self.stacks: list[Stack] = []
        self.ports: list = []

    def tearDown(self) -> None:
        for p in self.ports:
            p.close()
        for s in self.stacks:
            s.close()
        remove_domain(self.names)

    def stack(self, role: str) -> Stack:
        s = Stack(self.names, role)
        self.stacks.append(s)
        return s

    def test_a_sample_goes_through_with_its_sequence_number_and_the_qos_of_services_rs(self) -> None:
        plant, ctl = self.stack("plant"), self.stack("controller")
        rx = ctl.sensor_receiver()
        tx = plant.sender("sensor", SensorSample, Qos.SENSOR, "sensor_event")
        self.ports += [rx, tx]
        for k in range(3):
            tx.send(SensorSample(k=k, y=0.5 * k))
        self.assertGreater(rx.wait(1_000_000_000), 0)
        got = rx.drain()
        self.assertEqual([(s.seq, s.k, s.y) for s in got], [(0, 0, 0.0), (1, 1, 0.5), (2, 2, 1.0)])
        info = pubsub_info(self.names.sensor, ctl.config)
        assert info is not None
        self.assertEqual(
            (info.iceoryx2_version, info.max_publishers, info.max_subscribers, info.history_size, info.subscriber_max_buffer_size),
            ("0.10.0", 1, 8, 16, 4096),
        )
        self.assertEqual((info.payload.name, info.payload.size, info.payload.alignment), ("hil::SensorSample", 64, 8))  # type: ignore[union-attr]

    def test_the_files_are_in_the_stacks_domain(self) -> None:
        self.ports.append(self.stack("controller").sensor_receiver())
        self.assertTrue(list(Path("/dev/shm").glob(f"{self.names.iox_prefix}*")))
        self.assertTrue(Path(self.names.iox_root_path).is_dir())

    def test_a_wrong_mirror_is_refused_naming_both_types(self) -> None:
        self.ports.append(self.stack("plant").sender("sensor", SensorSample, Qos.SENSOR, None))
        with self.assertRaises(TransportError) as e:
            self.stack("probe").receiver("sensor", Short, Qos.SENSOR, None)
        msg = str(e.exception)
        self.assertIn(f"`{self.names.sensor}`", msg)
        self.assertIn("carries `hil::SensorSample` (64 bytes, alignment 8)", msg)
        self.assertIn("expects `hil::SensorSample` (40 bytes, alignment 8)", msg)

    def test_a_service_with_less_history_is_refused_naming_the_qos(self) -> None:
        self.ports.append(self.stack("plant").sender("sensor", SensorSample, Qos(1, 8, 4, 4096), None))
        with self.assertRaises(TransportError) as e:
            self.stack("controller").sensor_receiver()
        self.assertIn("created with 4 samples of history; this process needs 16", str(e.exception))

    def test_a_second_controller_is_refused(self) -> None:
        self.ports.append(self.stack("controller").command_sender())
        with self.assertRaises(TransportError) as e:
            self.stack("controller").command_sender()
        self.assertEqual(
            str(e.exception),
            f"stack {self.names.stack} already has a controller: {self.names.command} admits 1 publisher",
        )

    def test_the_readiness_mark_lives_while_it_is_held(self) -> None:
        s = self.stack("controller")
        name = iox.ServiceName.new(self.names.ready("controller"))

        def exists() -> bool:
            return iox.Service.does_exist(name, s.config, iox.MessagingPattern.Event, iox.ServiceType.Ipc)

        mark = s.announce_ready()
        self.assertTrue(exists())
        mark.close()
        self.assertFalse(exists())

    def test_details_text_without_a_payload_reads_as_unknown(self) -> None:
        info = parse_details("Ipc(ServiceDetails { nothing })")
        self.assertIsNone(info.payload)
        self.assertIsNone(info.iceoryx2_version)


class Echo(Controller):
    """u = y_r − y, with the hooks recorded."""

    preview_len = 2

    def on_start(self) -> None:
        self.restarts: list[list[tuple[float, float]]] = []
        self.ticks: list[Tick] = []

    def step(self, tick: Tick) -> float | Command:
        self.ticks.append(tick)
        if tick.y > 100:
            return Command(tick.last_u, 0.0, held=True)
        return tick.y_r - tick.y

    def on_restart(self, history: list[tuple[float, float]]) -> None:
        self.restarts.append(history)


class Loop(unittest.TestCase):
    """The loop against a plant scripted in the test, over real services."""

    def setUp(self) -> None:
        self.names = fresh_stack()
        sc = parse('[controller]\nlaw = "pid"\nkp = 1\nki = 1\nkd = 0\n[plant]\nu0 = 0.25\n', "t.toml")
        self.law = Echo(sc, self.names, [])
        self.law.on_start()
        self.ctl = Stack(self.names, "controller")
        self.plant = Stack(self.names, "plant")
        self.sensor_tx = self.plant.sender("sensor", SensorSample, Qos.SENSOR, "sensor_event")
        self.setpoint_tx = self.plant.sender("setpoint", Setpoint, Qos.SETPOINT, None)
        self.ports = [
            self.ctl.sensor_receiver(),
            self.ctl.setpoint_receiver(),
            self.ctl.command_sender(),
            self.ctl.stats_sender(),
        ]
        self.commands = self.plant.receiver("command", ActuatorCommand, Qos.COMMAND, "command_event")
        self.stats = self.plant.receiver("stats", Stats, Qos.STATS, None)
        self.loop = ControlLoop(self.law, *self.ports, stop=lambda: False, rt=RtObtained.current())

    def tearDown(self) -> None:
        for p in (*self.ports, self.sensor_tx, self.setpoint_tx, self.commands, self.stats):
            p.close()
        self.ctl.close()
        self.plant.close()
        remove_domain(self.names)

    def send(self, k: int, y: float, u_applied: float = 0.25, quality: int = Quality.GOOD, flags: int = 0) -> None:
        self.sensor_tx.send(SensorSample(k=k, y=y, u_applied=u_applied, quality=quality, flags=flags))

    def test_every_sample_is_answered_held_flagged_and_counted(self) -> None:
        self.send(0, 0.5)
        self.loop.iteration()
        self.setpoint_tx.send(Setpoint(value=2.0, hold=SetpointHold.FOR_GOOD))
        self.setpoint_tx.send(Setpoint(value=1e9, hold=SetpointHold.FOR_GOOD))  # outside the setpoint range
        self.send(1, 0.5, quality=Quality.BAD_READ)
        self.send(2, math.nan)
        self.send(3, 0.75)
        self.send(4, 1e300)
        self.send(5, 1.0, flags=SensorFlags.END_OF_RUN)
        self.assertTrue(self.loop.iteration())
        self.loop.publish_stats(final=True)
        cmds = self.commands.drain()
        self.assertEqual([c.k for c in cmds], [0, 1, 2, 3, 4, 5])
        self.assertEqual([c.seq for c in cmds], [0, 1, 2, 3, 4, 5])
        self.assertEqual(cmds[0].u, 0.5)  # y_r(0) = 1
        self.assertEqual(cmds[0].du, 0.5 - 0.25)  # Δu from u(−1) = plant.u0
        # The refused setpoint is said on the next command (held: a bad read), once.
        self.assertEqual([c.flags for c in cmds[1:]], [CommandFlags.HELD | CommandFlags.SETPOINT_REFUSED, CommandFlags.HELD, CommandFlags.SETPOINT, CommandFlags.HELD, 0])
        self.assertEqual((cmds[1].u, cmds[1].du, cmds[1].y_r), (0.5, 0.0, 1.0))  # pending: not yet
        self.assertEqual((cmds[3].u, cmds[3].y_r), (2.0 - 0.75, 2.0))
        self.assertEqual(cmds[5].y_r, 2.0)
        st = self.stats.drain()[-1]
        self.assertEqual((st.iterations, st.k, st.rejected_inputs, st.final_sample, st.source), (6, 5, 4, 1, 2))
        self.assertNotEqual(st.rt_policy, 0)
        self.assertEqual(self.law.ticks[-1].preview, (2.0, 2.0))

    def test_a_restart_re_enters_from_the_consecutive_good_tail(self) -> None:
        for k in range(10, 16):
            self.send(k, 0.1 * k, u_applied=0.01 * k, quality=Quality.BAD_READ if k == 11 else Quality.GOOD)
        self.loop.iteration()
        self.assertEqual(self.law.restarts, [[(0.1 * k, 0.01 * k) for k in range(12, 16)]])
        cmds = self.commands.drain()
        self.assertEqual([c.k for c in cmds], [15])
        self.assertEqual(cmds[0].du, cmds[0].u - 0.15)  # from u(k−1) = u_applied(15)

    def test_a_late_first_controller_answers_every_tick_from_0(self) -> None:
        for k in range(4):
            self.send(k, 0.5, flags=SensorFlags.DEADLINE_MISSED if k else 0)
        self.loop.iteration()
        self.assertEqual(self.law.restarts, [])
        self.assertEqual([c.k for c in self.commands.drain()], [0, 1, 2, 3])


if __name__ == "__main__":
    unittest.main()
