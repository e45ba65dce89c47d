"""Unit tests of the parts of the package that need no iceoryx2: layouts, names, the
reference, the scenario reader, sequence accounting, number formatting, real-time flags.

    python -m unittest discover -s python/tests
"""

from __future__ import annotations

import argparse
import ctypes
import json
import math
import subprocess
import sys
import tempfile
import unittest
from pathlib import Path

from hil import layout, rt
from hil.errors import ArgumentError, ScenarioError
from hil.log import f64_text
from hil.names import Qos, StackNames
from hil.reference import ReferenceSchedule, ReferenceSource, sample_time, tick_of
from hil.samples import ActuatorCommand, SensorSample, Setpoint, Stats
from hil.scenario import DEFAULT_REFERENCE, parse
from hil.seq import SeqTracker

HEAD = '[controller]\nlaw = "uhpc"\nny = 18\nlambda = 10\n'


class Layouts(unittest.TestCase):
    def test_sizes_and_names_are_the_rust_ones(self) -> None:
        for cls, name, size in (
            (SensorSample, "hil::SensorSample", 64),
            (ActuatorCommand, "hil::ActuatorCommand", 72),
            (Setpoint, "hil::Setpoint", 32),
            (Stats, "hil::Stats", 208),
        ):
            self.assertEqual(cls.type_name(), name)
            self.assertEqual(ctypes.sizeof(cls), size)
            self.assertEqual(ctypes.alignment(cls), 8)

    def test_layout_json_has_every_field_with_its_offset(self) -> None:
        out = subprocess.run([sys.executable, "-m", "hil.layout"], capture_output=True, text=True, check=True)
        d = json.loads(out.stdout)
        self.assertEqual(d, layout.layouts())
        s = d["hil::SensorSample"]
        self.assertEqual(s["fields"]["seq"], {"offset": 0, "type": "u64"})
        self.assertEqual(s["fields"]["y"], {"offset": 40, "type": "f64"})
        self.assertEqual(s["fields"]["flags"], {"offset": 60, "type": "u32"})
        self.assertEqual(d["hil::Stats"]["fields"]["rt_cpus_mask"], {"offset": 176, "type": "u64"})
        # No implicit padding: the fields tile each struct.
        sizes = {"u64": 8, "u32": 4, "f64": 8}
        for name, v in d.items():
            end = 0
            for f in sorted(v["fields"].values(), key=lambda f: f["offset"]):
                self.assertEqual(f["offset"], end, name)
                end += sizes[f["type"]]
            self.assertEqual(end, v["size"], name)


class Names(unittest.TestCase):
    def test_a_stack_and_a_hosts_part(self) -> None:
        n = StackNames.parse("demo")
        self.assertEqual((n.sensor, n.command_event, n.ready("plant")), ("hil/demo/sensor", "hil/demo/command_event", "hil/demo/ready/plant"))
        self.assertEqual((n.iox_prefix, n.iox_root_path), ("hil_demo_", "/tmp/hil-iox/demo/"))
        h = StackNames.parse("rig1@sim-pc")
        self.assertEqual((h.stack, h.host, h.arg), ("rig1", "sim-pc", "rig1@sim-pc"))
        self.assertEqual(h.sensor, "hil/rig1/sensor")
        self.assertEqual((h.iox_prefix, h.iox_root_path), ("hil_rig1@sim-pc_", "/tmp/hil-iox/rig1@sim-pc/"))

    def test_bad_names_are_named(self) -> None:
        for arg, needle in (("", "is empty"), ("a/b", "contains `/`"), ("x" * 49, "49 characters"), ("a@b@c", "`@`"), ("a@", "is empty")):
            with self.assertRaises(ArgumentError) as e:
                StackNames.parse(arg)
            self.assertIn(needle, str(e.exception))

    def test_qos_is_that_of_services_rs(self) -> None:
        self.assertEqual(Qos.SENSOR, Qos(1, 8, 16, 4096))
        self.assertEqual(Qos.COMMAND, Qos(1, 8, 0, 4096))
        self.assertEqual(Qos.SETPOINT, Qos(4, 4, 0, 64))
        self.assertEqual(Qos.STATS, Qos(4, 8, 0, 256))


class Reference(unittest.TestCase):
    def test_ticks_of_event_times(self) -> None:
        self.assertEqual([tick_of(t, 0.3) for t in (150.0, 244.0, 400.0, 0.0, 0.3, 0.31, -1.0)], [500, 814, 1334, 0, 1, 2, 0])
        self.assertEqual(sample_time(814, 0.3), 244.2)

    def test_schedule_holds_before_and_after(self) -> None:
        r = ReferenceSchedule(DEFAULT_REFERENCE, 0.3)
        self.assertEqual([r.at(k) for k in (-5, 0, 499, 500, 1333, 1334, 10**6)], [1.0, 1.0, 1.0, 3.0, 3.0, 5.0, 5.0])
        self.assertEqual([r.next_step_after(k) for k in (0, 500, 1334)], [500, 1334, None])
        # Steps on one tick keep the later value; the first applies from 0 whatever its t.
        r = ReferenceSchedule([(7.0, 1.0), (0.3, 2.0), (0.31, 3.0), (0.5, 4.0)], 0.3)
        self.assertEqual(r.steps, [(0, 1.0), (1, 2.0), (2, 4.0)])

    def test_a_live_setpoint_until_the_next_step_or_for_good(self) -> None:
        src = ReferenceSource(ReferenceSchedule(DEFAULT_REFERENCE, 0.3))
        src.set_from(300, 2.5, hold=False)
        self.assertEqual([src.at(k) for k in (299, 300, 499, 500, 1334)], [1.0, 2.5, 2.5, 3.0, 5.0])
        src.set_from(900, 4.0, hold=True)
        self.assertEqual([src.at(k) for k in (899, 900, 1334, 10**6)], [3.0, 4.0, 4.0, 4.0])
        src.set_from(1400, 0.5, hold=False)  # after the last step: holds for good as well
        self.assertEqual(src.at(10**6), 0.5)


class Scenarios(unittest.TestCase):
    def test_defaults_are_the_rust_ones(self) -> None:
        sc = parse(HEAD, "x.toml")
        self.assertEqual((sc.ts, sc.samples, sc.model.d, sc.u0, sc.x2_range, sc.law, sc.ny, sc.lambda_), (0.3, 2000, 1, 0.0, (-50.0, 50.0), "uhpc", 18, 10.0))
        self.assertEqual(sc.model.a, (1.0, -1.8419, 0.8422))
        self.assertEqual(sc.reference_steps, DEFAULT_REFERENCE)
        self.assertEqual(sc.horizon, 18)
        self.assertFalse(sc.has_excitation)
        self.assertEqual(sc.controller["ny"], 18)

    def test_integers_are_numbers_and_the_schedule_is_in_ticks(self) -> None:
        sc = parse(HEAD + "[plant]\nu0 = 1\nx2_range = [-2, 9]\n[reference]\nsteps = [{ t = 0, value = 2 }, { t = 30, value = 4 }]\n", "x.toml")
        self.assertEqual((sc.u0, sc.x2_range), (1.0, (-2.0, 9.0)))
        self.assertEqual(sc.reference_schedule().steps, [(0, 2.0), (100, 4.0)])
        # The built-in CSTR's setpoint range is [0, 6] whatever x2_range (CSTR_SETPOINT_RANGE) ...
        self.assertEqual(sc.setpoint_range, (0.0, 6.0))
        self.assertTrue(sc.accepts_setpoint(6.0))
        self.assertFalse(sc.accepts_setpoint(6.5))
        self.assertFalse(sc.accepts_setpoint(math.nan))
        # ... unless the scenario gives one; another plant kind defaults to x2_range.
        sc = parse(HEAD + "[plant]\nsetpoint_range = [-2, 9]\n", "x.toml")
        self.assertTrue(sc.accepts_setpoint(9.0))
        self.assertFalse(sc.accepts_setpoint(9.5))
        sc = parse(HEAD + "[plant]\nkind = \"modbus\"\nx2_range = [-1, 8]\n", "x.toml")
        self.assertEqual(sc.setpoint_range, (-1.0, 8.0))

    def test_errors_name_file_field_and_value(self) -> None:
        for extra, needle in (
            ("ts = -1\n", "x.toml: field `ts` = -1: must be a positive number of seconds"),
            ("[controller.limits]\ndu_max = 0\n", "field `controller.limits.du_max` = 0: must be > 0"),
            ("[controller.limits]\nu_min = 2\nu_max = 1\n", "field `controller.limits.u_min` = 2: must be <= u_max = 1"),
            ("[plant]\nx2_range = [1, 1]\n", "field `plant.x2_range` = [1, 1]: must be [low, high] with low < high"),
            ("[reference]\nsteps = [{ t = 5, value = 1 }, { t = 2, value = 2 }]\n", "field `reference.steps[1].t` = 2"),
            ("[model]\na = [2.0]\nb = [1.0]\n", "field `model.a[0]` = 2: must be 1"),
            ("[model]\na = [1.0]\nb = [1.0]\nd = 0\n", "field `model.d` = 0"),
        ):
            with self.assertRaises(ScenarioError) as e:
                parse(HEAD.replace("[controller]", extra + "[controller]") if extra.startswith("ts") else HEAD + extra, "x.toml")
            self.assertIn(needle, str(e.exception))
        with self.assertRaises(ScenarioError) as e:
            parse('[controller]\nlaw = "fuzzy"\n', "x.toml")
        self.assertIn('`controller.law` = "fuzzy"', str(e.exception))
        with self.assertRaises(ScenarioError) as e:
            parse("samples = 3\n", "x.toml")
        self.assertIn("missing field `controller`", str(e.exception))
        with self.assertRaises(ScenarioError) as e:
            parse("[controller\n", "x.toml")
        self.assertIn("x.toml:", str(e.exception))

    def test_a_file_that_cannot_be_read_is_named(self) -> None:
        from hil.scenario import load

        with tempfile.TemporaryDirectory() as d:
            with self.assertRaises(ScenarioError) as e:
                load(Path(d) / "nope.toml")
            self.assertIn("nope.toml: cannot read", str(e.exception))


class Sequences(unittest.TestCase):
    def test_gaps_restarts_and_a_late_start(self) -> None:
        t = SeqTracker()
        for s in (7, 8, 11, 12, 0, 1):
            t.observe(s)
        self.assertEqual((t.received, t.lost, t.missed_at_start, t.restarts), (6, 2, 7, 1))


class Formatting(unittest.TestCase):
    def test_floats_read_as_rust_displays_them(self) -> None:
        cases = {1.0: "1", 0.1: "0.1", -0.0: "-0", 1e-7: "0.0000001", 1e21: "1000000000000000000000", 0.06659999999999999: "0.06659999999999999", math.nan: "NaN", math.inf: "inf", -math.inf: "-inf", 2.5e-5: "0.000025"}
        for x, want in cases.items():
            self.assertEqual(f64_text(x), want, repr(x))


class RealTimeFlags(unittest.TestCase):
    def parse(self, *args: str) -> rt.RtSettings:
        p = argparse.ArgumentParser()
        rt.add_arguments(p)
        return rt.settings(p.parse_args(list(args)))

    def test_flags_give_settings(self) -> None:
        s = self.parse("--rt", "fifo:50", "--cpus", "0", "--lock-memory", "--timer-slack-ns", "1000", "--rt-required")
        self.assertEqual(s, rt.RtSettings("fifo", 50, (0,), True, 1000, True))
        self.assertEqual(self.parse(), rt.RtSettings())
        self.assertEqual(self.parse("--rt", "other").policy, "other")

    def test_bad_flags_are_refused(self) -> None:
        for args, needle in (
            (("--rt", "fifo:0"), "1..=99"),
            (("--rt", "other:5"), "takes no priority"),
            (("--rt", "fifo"), "needs a priority"),
            (("--rt", "deadline:5"), "unknown policy"),
            (("--timer-slack-ns", "0"), "1..=1000000000"),
            (("--cpus", "a"), "invalid value"),
            (("--cpus", "4096"), "CPU 4096"),
        ):
            with self.assertRaises(ArgumentError) as e:
                self.parse(*args)
            self.assertIn(needle, str(e.exception), args)

    def test_what_the_process_runs_with_goes_into_stats(self) -> None:
        o = rt.RtObtained("fifo", 10, [0, 3, 63, 64], True, 0)
        s = Stats()
        o.write_stats(s)
        self.assertEqual((s.rt_policy, s.rt_priority, s.rt_cpus_mask, s.rt_memory_locked, s.rt_timer_slack_ns), (2, 10, (1 << 0) | (1 << 3) | (1 << 63), 1, 0))
        self.assertEqual(str(o), "fifo:10, cpus 0,3,63-64, memory locked, timer slack 0 ns")
        now = rt.RtObtained.current()
        self.assertTrue(now.cpus)
        self.assertIn(now.policy, ("other", "fifo", "rr"))


if __name__ == "__main__":
    unittest.main()
