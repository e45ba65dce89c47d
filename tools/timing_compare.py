#!/usr/bin/env python3
"""Side-by-side timing of the live stack under different real-time settings, in one run.

For each setting (default: the normal scheduler, then SCHED_FIFO 50 with locked memory),
runs `hil run SCENARIO --time-scale S --floor F` (the host's timer floor measured right
before, with the same settings) and prints one table: the floor, the plant's tick lateness
and its ratio to the floor, sensor→command, misses by cause and host stalls.

    python3 tools/timing_compare.py [--scenario scenarios/fig4.toml] [--time-scale 300]
                                    [--floor 10s] [--rounds 2] [--hil target/release/hil]

Rounds alternate the settings (A B A B ...) so that a change of background load falls on
both alike; the table shows every round.
"""
import argparse
import json
import os
import subprocess
import sys
import tempfile

SETTINGS = [("other", []), ("fifo:50 + lock", ["--rt", "fifo:50", "--lock-memory"])]


def run(hil, scenario, scale, floor, flags, out, stack):
    cmd = [hil, "run", scenario, "--time-scale", str(scale), "--floor", floor,
           "--stack", stack, "--out", out] + flags
    p = subprocess.run(cmd, capture_output=True, text=True)
    if not os.path.exists(os.path.join(out, "report.json")):
        sys.exit(f"{' '.join(cmd)} wrote no report:\n{p.stdout}{p.stderr}")
    with open(os.path.join(out, "report.json")) as f:
        return json.load(f)


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--scenario", default="scenarios/fig4.toml")
    ap.add_argument("--time-scale", type=float, default=300)
    ap.add_argument("--floor", default="10s")
    ap.add_argument("--rounds", type=int, default=2)
    ap.add_argument("--hil", default="target/release/hil")
    a = ap.parse_args()
    rows = []
    with tempfile.TemporaryDirectory(prefix="hil-timing-") as tmp:
        for r in range(a.rounds):
            for i, (name, flags) in enumerate(SETTINGS):
                out = os.path.join(tmp, f"r{r}s{i}")
                rep = run(a.hil, a.scenario, a.time_scale, a.floor, flags, out, f"tc{os.getpid()}_{r}_{i}")
                rows.append((r, name, rep))
    print(f"| round | settings | floor p50 | floor p99 | tick lateness p50 | p99 | ×floor p50 | ×floor p99 "
          f"| s→c p50 | s→c p99 | misses (plant/command late) | stalls (longest µs) |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---|---|")
    for r, name, rep in rows:
        fl = rep["host_floor_us"]
        tl = rep["latency"]["tick_lateness_us"]
        sc = rep["latency"]["sensor_to_command_us"]
        m = rep["deadline_misses_by_cause"]
        st = rep["host_stalls"]
        print(f"| {r} | {name} | {fl['p50']:.1f} | {fl['p99']:.1f} | {tl['p50']:.1f} | {tl['p99']:.1f} "
              f"| {tl['p50'] / fl['p50']:.2f} | {tl['p99'] / fl['p99']:.2f} | {sc['p50']:.1f} | {sc['p99']:.1f} "
              f"| {rep['deadline_misses']} ({m['plant_late']}/{m['command_late']}) "
              f"| {st['count']} ({st['longest_us']:.0f}) |")


if __name__ == "__main__":
    main()
