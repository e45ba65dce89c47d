#!/usr/bin/env bash
# The field links side by side: fig 4's loop over Modbus TCP (tools/cstr_device.py,
# pymodbus) and over OPC UA (tools/cstr_opcua_device.py, asyncua), the same CSTR on the same
# host, at 10, 5, 2 and 1 ms periods, SECONDS each, one run after the other. Each link's
# timeout is 95 % of what the period allows (two exchanges plus the 10 % guard).
# Usage: bench/field.sh [OUT_DIR] [SECONDS]   (needs target/release and the tests' venv,
# target/py-venv, with pymodbus and asyncua: any run of the test suite makes it).
# Prints one line per run and OUT_DIR/summary.tsv: round trip p50/p99 (complete exchanges),
# reads, timeouts, losses, deadline misses and bad-quality samples.
set -u
cd "$(dirname "$0")/.."
OUT=${1:-target/bench/field}; SECONDS_EACH=${2:-60}
rm -rf "$OUT"; mkdir -p "$OUT"
PY=target/py-venv/bin/python
for period_ms in 10 5 2 1; do
  scale=$(python3 -c "print(300/$period_ms)")
  samples=$((SECONDS_EACH * 1000 / period_ms))
  period_s=$(python3 -c "print($period_ms/1000)")
  # two exchanges + guard (period/10) within the period
  timeout=$(python3 -c "print(round(($period_ms*0.9)/2*0.95, 3))")
  for proto in modbus opcua; do
    d=$OUT/$proto-$period_ms; mkdir -p $d
    port=$((20000 + period_ms*10 + ${#proto}))
    if [ $proto = modbus ]; then
      $PY tools/cstr_device.py $port --period $period_s --substeps 10 > $d/device.out 2>&1 &
      dev=$!
      for i in $(seq 1 100); do (echo > /dev/tcp/127.0.0.1/$port) 2>/dev/null && break; sleep 0.1; done
      map="[plant.modbus]
host = \"127.0.0.1\"
port = $port
timeout_ms = $timeout
u_min = -2.0
u_max = 8.0
y = { kind = \"input\", address = 0, type = \"f32\", word_order = \"big\" }
u = { kind = \"holding\", address = 0, type = \"f32\", word_order = \"big\" }
heartbeat = { kind = \"holding\", address = 10 }"
    else
      $PY tools/cstr_opcua_device.py $port --period $period_s --substeps 10 > $d/device.ready 2> $d/device.out &
      dev=$!
      for i in $(seq 1 300); do grep -q ready $d/device.ready 2>/dev/null && break; sleep 0.1; done
      map="[plant.opcua]
endpoint = \"opc.tcp://127.0.0.1:$port/hil/cstr\"
timeout_ms = $timeout
max_age_ms = 1000
u_min = -2.0
u_max = 8.0
y = { node = \"ns=2;s=Reactor.Temperature\" }
u = { node = \"ns=2;s=Reactor.Cooling\", type = \"double\" }
heartbeat = { node = \"ns=2;s=Reactor.Heartbeat\" }"
    fi
    cat > $d/scenario.toml <<SC
name = "bench-$proto-$period_ms"
samples = $samples
[controller]
law = "uhpc"
ny = 18
lambda = 10.0
[reference]
steps = [{ t = 0.0, value = 1.0 }, { t = 150.0, value = 3.0 }]
[monitor]
min_good_fraction = 0.0
[plant]
kind = "$proto"
x2_range = [-1.0, 8.0]
$map
SC
    printf 'stack = "bench-%s-%s"\nscenario = "scenario.toml"\n' $proto $period_ms > $d/launch.toml
    target/release/hil run $d/launch.toml --time-scale $scale --out $d/run > $d/run.out 2>&1
    echo "$proto $period_ms ms: exit $? $(tail -1 $d/run.out)" | tee -a $OUT/summary.txt
    kill $dev; wait $dev 2>/dev/null
  done
done
printf 'run\tp50_us\tp99_us\tgood\tfailed\ttimeouts\tlosses\tmisses\tbad_samples\n' > $OUT/summary.tsv
for d in $OUT/*-*/; do
  n=$(basename $d); proto=${n%%-*}
  $PY - "$d" "$proto" >> $OUT/summary.tsv <<'PYEOF'
import json, sys
d, proto = sys.argv[1], sys.argv[2]
m = json.load(open(f"{d}/run/{proto}.json")); rep = json.load(open(f"{d}/run/report.json"))
r, c, l = m["round_trip_us"], m["counters"], m["link"]
print("\t".join(str(x) for x in [d.rstrip("/").split("/")[-1], round(r["p50"]), round(r["p99"]), c["good_reads"],
      c["failed_reads"], l["timeouts"], l["connection_losses"], rep.get("deadline_misses"), rep.get("bad_quality_samples")]))
PYEOF
done
cat $OUT/summary.tsv
