#!/usr/bin/env bash
# The loop's round trip across hosts, side by side in one run:
#   shm        one host, shared memory only (hil run)
#   loopback   plant + monitor and controller as two hosts on loopback, linked by two bridges
#   veth       the same across two network namespaces joined by a veth pair (198.18.0.0/15)
#   zenoh-lo   bare Zenoh ping-pong of one sensor envelope on loopback (no bridge, no shm)
#   zenoh-veth the same across the veth pair
# Round trip = report.json latency.command_latency_us (sensor published -> its command
# arrived at the plant, both on the plant's clock); the ping-pong's own histogram.
# Usage: bench/multihost.sh [OUT_DIR] [SAMPLES]   (root for the namespaces; demo at x30, 10 ms)
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-target/bench/multihost}
N=${2:-2000}
SCALE=30
rm -rf "$OUT" && mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
cargo build --release --bins --examples -q
BIN=$PWD/target/release
PING=$BIN/examples/zenoh_ping_pong
sed "s/^samples = .*/samples = $N/" scenarios/demo.toml > "$OUT/scenario.toml"
uptime | tee "$OUT/uptime-start"

# Two hosts' launch file: $1 = target endpoint, $2 = sim-pc endpoint.
rig() {
  cat <<EOF
stack = "bm$$"
scenario = "$OUT/scenario.toml"
[hosts.sim-pc]
listen = ["$2"]
[hosts.target]
listen = ["$1"]
[[process]]
name = "plant"
host = "sim-pc"
[[process]]
name = "monitor"
host = "sim-pc"
[[process]]
name = "controller"
host = "target"
EOF
}

# 1. One host, shared memory.
"$BIN/hil" run "$OUT/scenario.toml" --stack "bm$$" --time-scale $SCALE --out "$OUT/shm" > "$OUT/shm.log" 2>&1

# 2. Two hosts on loopback.
rig tcp/127.0.0.1:17461 tcp/127.0.0.1:17462 > "$OUT/lo.toml"
"$BIN/hil" run "$OUT/lo.toml" --host target --time-scale $SCALE --out "$OUT/lo-target" > "$OUT/lo-target.log" 2>&1 &
T=$!
"$BIN/hil" run "$OUT/lo.toml" --host sim-pc --time-scale $SCALE --out "$OUT/lo-simpc" > "$OUT/lo-simpc.log" 2>&1
wait $T

# 3. Bare Zenoh on loopback.
"$PING" pong --listen tcp/127.0.0.1:17463 & P=$!
"$PING" ping --connect tcp/127.0.0.1:17463 --samples "$N" --period-ms 10 > "$OUT/zenoh-lo.json"
kill $P; wait $P 2>/dev/null || true

# 4, 5. Across a veth pair between two namespaces.
NA=bm$$a NB=bm$$b
cleanup() { ip netns del $NA 2>/dev/null || true; ip netns del $NB 2>/dev/null || true; }
trap cleanup EXIT
ip netns add $NA && ip netns add $NB
ip link add bm$$a type veth peer name bm$$b
ip link set bm$$a netns $NA && ip link set bm$$b netns $NB
ip -n $NA addr add 198.18.7.1/30 dev bm$$a && ip -n $NB addr add 198.18.7.2/30 dev bm$$b
for n in $NA $NB; do ip -n $n link set lo up; done
ip -n $NA link set bm$$a up && ip -n $NB link set bm$$b up
rig tcp/198.18.7.1:7447 tcp/198.18.7.2:7447 > "$OUT/veth.toml"
ip netns exec $NA "$BIN/hil" run "$OUT/veth.toml" --host target --time-scale $SCALE --out "$OUT/veth-target" > "$OUT/veth-target.log" 2>&1 &
T=$!
ip netns exec $NB "$BIN/hil" run "$OUT/veth.toml" --host sim-pc --time-scale $SCALE --out "$OUT/veth-simpc" > "$OUT/veth-simpc.log" 2>&1
wait $T
ip netns exec $NA "$PING" pong --listen tcp/198.18.7.1:7448 & P=$!
ip netns exec $NB "$PING" ping --connect tcp/198.18.7.1:7448 --samples "$N" --period-ms 10 > "$OUT/zenoh-veth.json"
kill $P; wait $P 2>/dev/null || true
uptime | tee "$OUT/uptime-end"

python3 - "$OUT" <<'EOF'
import json, sys, os
out = sys.argv[1]
def rep(d): return json.load(open(os.path.join(out, d, "report.json")))
def br(d): return json.load(open(os.path.join(out, d, "bridge.json")))
rows = []
for name, d in [("shm (one host)", "shm"), ("bridge, loopback", "lo-simpc"), ("bridge, veth", "veth-simpc")]:
    r = rep(d); c = r["latency"]["command_latency_us"]
    rows.append((name, c["count"], c["p50"], c["p99"], c["max"], r["lost_samples"], r["deadline_misses"]))
for name, f in [("bare Zenoh, loopback", "zenoh-lo.json"), ("bare Zenoh, veth", "zenoh-veth.json")]:
    z = json.load(open(os.path.join(out, f)))
    rows.append((name, z["count"], z["p50_us"], z["p99_us"], z["max_us"], z["lost"], "-"))
print("| round trip plant -> controller -> plant | count | p50 us | p99 us | max us | lost | misses |")
print("|---|---:|---:|---:|---:|---:|---:|")
for r in rows:
    print("| " + " | ".join(str(x) for x in r) + " |")
shm = rows[0][2]
for (b, z) in [(1, 3), (2, 4)]:
    extra = rows[b][2] - shm
    print(f"{rows[b][0]}: p50 {rows[b][2]:.1f} us = shm {shm:.1f} + {extra:.1f}; bare Zenoh p50 {rows[z][2]:.1f} us; bridge overhead over bare Zenoh {(extra - rows[z][2]) / rows[z][2] * 100:+.0f} %")
for d in ["lo-simpc", "lo-target", "veth-simpc", "veth-target"]:
    c = br(d)["cpu"]
    print(f"{d}: bridge CPU {c['user_s'] + c['system_s']:.2f} s for {c['samples']} samples = {c['us_per_sample']:.1f} us/sample")
for f in ["zenoh-lo.json", "zenoh-veth.json"]:
    z = json.load(open(os.path.join(out, f)))
    print(f"{f}: ping side CPU {z['ping_cpu_us_per_round_trip']:.1f} us per round trip (2 payloads)")
EOF
