"""Summary of bench/multihost.sh: each round's round trips, the medians over the rounds,
the bridges' overhead over bare Zenoh and their CPU per sample.

Usage: python3 bench/multihost_summary.py OUT_DIR ROUNDS
"""
import json
import os
import statistics
import sys

out, rounds = sys.argv[1], int(sys.argv[2])


def load(*p):
    return json.load(open(os.path.join(out, *p)))


LOOPS = [("shm (one host)", "shm"), ("bridge, loopback", "lo-simpc"),
         ("bridge, loopback (other)", "other-simpc"), ("bridge, loopback (busy)", "busy-simpc"),
         ("bridge, veth", "veth-simpc")]
PINGS = [("bare Zenoh, loopback", "zenoh-lo.json"), ("bare Zenoh, veth", "zenoh-veth.json")]
print("| round | round trip plant -> controller -> plant | count | p50 us | p99 us | max us | lost | misses |")
print("|---|---|---:|---:|---:|---:|---:|---:|")
p50 = {}
for r in range(1, rounds + 1):
    for name, d in LOOPS:
        if not os.path.exists(os.path.join(out, f"r{r}", d, "report.json")):
            continue
        rep = load(f"r{r}", d, "report.json")
        c = rep["latency"]["command_latency_us"]
        p50.setdefault(name, []).append(c["p50"])
        print(f"| {r} | {name} | {c['count']} | {c['p50']:.0f} | {c['p99']:.0f} | {c['max']:.0f} "
              f"| {rep['lost_samples']} | {rep['deadline_misses']} |")
    for name, f in PINGS:
        z = load(f"r{r}", f)
        p50.setdefault(name, []).append(z["p50_us"])
        print(f"| {r} | {name} | {z['count']} | {z['p50_us']:.0f} | {z['p99_us']:.0f} | {z['max_us']:.0f} "
              f"| {z['lost']} | - |")
med = {k: statistics.median(v) for k, v in p50.items()}
print()
print("median p50 over the rounds, us: " + ", ".join(f"{k} {v:.0f}" for k, v in med.items()))
shm = med["shm (one host)"]
for b, z in [("bridge, loopback", "bare Zenoh, loopback"),
             ("bridge, loopback (other)", "bare Zenoh, loopback"),
             ("bridge, loopback (busy)", "bare Zenoh, loopback"),
             ("bridge, veth", "bare Zenoh, veth")]:
    if b not in med:
        continue
    extra = med[b] - shm
    print(f"{b}: median p50 {med[b]:.0f} us = shm {shm:.0f} + {extra:.0f}; bare Zenoh {med[z]:.0f} us; "
          f"overhead over bare Zenoh {(extra - med[z]) / med[z] * 100:+.0f} %")
    per_round = [(p50[b][i] - p50["shm (one host)"][i] - p50[z][i]) / p50[z][i] * 100
                 for i in range(rounds)]
    print("  per round: " + ", ".join(f"{x:+.0f} %" for x in per_round))
for r in range(1, rounds + 1):
    for d in ["lo-simpc", "lo-target", "other-simpc", "other-target", "busy-simpc", "busy-target",
              "veth-simpc", "veth-target"]:
        f = os.path.join(out, f"r{r}", d, "bridge.json")
        if os.path.exists(f):
            c = json.load(open(f))["cpu"]
            print(f"round {r} {d}: bridge CPU {c['user_s'] + c['system_s']:.2f} s for {c['samples']} samples "
                  f"= {c['us_per_sample']:.1f} us/sample")
    for f in ["zenoh-lo.json", "zenoh-veth.json"]:
        z = load(f"r{r}", f)
        print(f"round {r} {f}: ping side CPU {z['ping_cpu_us_per_round_trip']:.1f} us per round trip (2 payloads)")
