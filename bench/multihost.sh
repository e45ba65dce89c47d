#!/usr/bin/env bash
# The loop's round trip across hosts, side by side in one run:
#   shm        one host, shared memory only (hil run)
#   loopback   plant + monitor and controller as two hosts on loopback, linked by two bridges
#   veth       the same across two network namespaces joined by a veth pair (198.18.0.0/15)
#   zenoh-lo   bare Zenoh ping-pong of one sensor envelope on loopback (no bridge, no shm)
#   zenoh-veth the same across the veth pair
# Round trip = report.json latency.command_latency_us (sensor published -> its command
# arrived at the plant, both on the plant's clock); the ping-pong's own histogram.
# Usage: bench/multihost.sh [OUT_DIR] [SAMPLES] [ROUNDS] [OTHER_BIN_DIR]
#   (root for the namespaces; demo at x30, 10 ms). ROUNDS > 1 repeats the set-ups in turn
#   (shm, loopback, [other], bare Zenoh, veth, bare Zenoh veth; round after round) so that
#   a host whose noise changes over minutes weighs on every set-up alike; the summary gives
#   each round and the median of the rounds. OTHER_BIN_DIR, a directory with another
#   build's hil, hil-plant, hil-controller, hil-monitor and hil-bridge, adds "bridge,
#   loopback (other)" in each round: two bridge builds side by side. BUSY=1 adds "bridge,
#   loopback (busy)": both bridges with bridge_wake = "busy".
set -euo pipefail
cd "$(dirname "$0")/.."
OUT=${1:-target/bench/multihost}
N=${2:-2000}
ROUNDS=${3:-1}
OTHER=${4:-}
SCALE=30
rm -rf "$OUT" && mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)
cargo build --release --bins --examples -q
BIN=$PWD/target/release
PING=$BIN/examples/zenoh_ping_pong
sed "s/^samples = .*/samples = $N/" scenarios/demo.toml > "$OUT/scenario.toml"
uptime | tee "$OUT/uptime-start"

# Two hosts' launch file: $1 = target endpoint, $2 = sim-pc endpoint, $3 = bridge_wake
# (none: the default, and a file that a build older than the key still reads).
rig() {
  local wake=""
  if [ -n "${3:-}" ]; then wake="bridge_wake = \"$3\""; fi
  cat <<EOF
stack = "bm$$"
scenario = "$OUT/scenario.toml"
[hosts.sim-pc]
listen = ["$2"]
$wake
[hosts.target]
listen = ["$1"]
$wake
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

# Two hosts on loopback with the binaries of $1, into $R/$2-{target,simpc}; $3: bridge_wake.
loopback() {
  rig tcp/127.0.0.1:17461 tcp/127.0.0.1:17462 "${3:-}" > "$OUT/lo.toml"
  "$1/hil" run "$OUT/lo.toml" --host target --time-scale $SCALE --out "$R/$2-target" > "$R/$2-target.log" 2>&1 &
  local t=$!
  "$1/hil" run "$OUT/lo.toml" --host sim-pc --time-scale $SCALE --out "$R/$2-simpc" > "$R/$2-simpc.log" 2>&1
  wait $t
}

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

for r in $(seq 1 "$ROUNDS"); do
  R="$OUT/r$r" && mkdir -p "$R"
  # 1. One host, shared memory.
  "$BIN/hil" run "$OUT/scenario.toml" --stack "bm$$" --time-scale $SCALE --out "$R/shm" > "$R/shm.log" 2>&1
  # 2. Two hosts on loopback (and the other build's bridges).
  loopback "$BIN" lo
  if [ -n "$OTHER" ]; then loopback "$OTHER" other; fi
  if [ -n "${BUSY:-}" ]; then loopback "$BIN" busy busy; fi
  # 3. Bare Zenoh on loopback.
  "$PING" pong --listen tcp/127.0.0.1:17463 & P=$!
  "$PING" ping --connect tcp/127.0.0.1:17463 --samples "$N" --period-ms 10 > "$R/zenoh-lo.json"
  kill $P; wait $P 2>/dev/null || true
  # 4, 5. Across the veth pair between the two namespaces.
  ip netns exec $NA "$BIN/hil" run "$OUT/veth.toml" --host target --time-scale $SCALE --out "$R/veth-target" > "$R/veth-target.log" 2>&1 &
  T=$!
  ip netns exec $NB "$BIN/hil" run "$OUT/veth.toml" --host sim-pc --time-scale $SCALE --out "$R/veth-simpc" > "$R/veth-simpc.log" 2>&1
  wait $T
  ip netns exec $NA "$PING" pong --listen tcp/198.18.7.1:7448 & P=$!
  ip netns exec $NB "$PING" ping --connect tcp/198.18.7.1:7448 --samples "$N" --period-ms 10 > "$R/zenoh-veth.json"
  kill $P; wait $P 2>/dev/null || true
done
uptime | tee "$OUT/uptime-end"
python3 bench/multihost_summary.py "$OUT" "$ROUNDS"
