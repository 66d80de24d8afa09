#!/bin/bash
# The mock plant's two measured targets (issue 4, section 7), on the udp backend:
#  1. command -> plant -> STATUS round trip: mpog-vesc-drive --rtt sends one SET_RPM and times
#     until the STATUS frame mpog-plant sends in answer (mpog-plant --status-on-command, periodic
#     STATUS off so that the STATUS that arrives is that answer); one outstanding command at a time,
#     1 ms apart. Reported per run: p50/p90/p99/max; then the median over runs of p50 and p99.
#  2. CPU: mpog-plant with two VESC cars at 200 Hz (STATUS 50 Hz, VehicleState over DDS at
#     100 Hz), each car commanded at 50 Hz by its own mpog-vesc-drive, for DURATION s; the plant's
#     --stats line "cpu: ... % of one core" (CLOCK_PROCESS_CPUTIME_ID over the run, all threads).
#
#   bench/plant_measure.sh [BIN_DIR] [RUNS] [SAMPLES] [DURATION_S]
# Defaults: build/bin, 5 runs, 5000 round trips per run, 20 s. PLANT_RT=1 runs the plant and the
# client under chrt -f 50 (SCHED_FIFO, needs the privilege). Timing on a loaded machine: read the
# medians.
set -euo pipefail
bin="${1:-build/bin}"
runs="${2:-5}"
samples="${3:-5000}"
duration="${4:-20}"
rt=()
[ "${PLANT_RT:-0}" = 1 ] && rt=(chrt -f 50)
pid=$$
uri="udp://239.$((100 + (pid >> 16) % 100)).$(((pid >> 8) & 255)).$((pid & 255)):$((25000 + pid % 1000))"
out="$(mktemp -d)"
trap 'kill ${plant:-} 2>/dev/null || true; rm -rf "$out"' EXIT
median() { sort -n | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }'; }

echo "# load: $(cut -d' ' -f1-3 /proc/loadavg) on $(nproc) CPUs"
"${rt[@]}" "$bin/mpog-plant" --car "0:$uri" --car "1:$uri" --vesc-id 0:23 --vesc-id 1:24 \
  --status-rate-hz 0 --status-on-command --no-dds --stats >"$out/rtt_plant.log" 2>&1 &
plant=$!
sleep 0.5
for r in $(seq "$runs"); do
  "${rt[@]}" "$bin/mpog-vesc-drive" "$uri" --id 23 --rtt "$samples" --rtt-gap-ms 1 | tee -a "$out/rtt.txt"
done
kill -INT "$plant"; wait "$plant" || true; plant=
p50="$(awk '{ for (i = 1; i < NF; ++i) if ($i == "p50") print $(i + 1) }' "$out/rtt.txt" | median)"
p99="$(awk '{ for (i = 1; i < NF; ++i) if ($i == "p99") print $(i + 1) }' "$out/rtt.txt" | median)"
echo "round trip (udp, SET_RPM -> STATUS), median of $runs runs x $samples: p50 $p50 us, p99 $p99 us"

"$bin/mpog-plant" --car "0:$uri" --car "1:$uri" --vesc-id 0:23 --vesc-id 1:24 --rate-hz 200 \
  --duration-s "$duration" --stats >"$out/cpu_plant.log" 2>&1 &
plant=$!
sleep 0.5
"$bin/mpog-vesc-drive" "$uri" --id 23 --speed 1.0 --duration-s "$((duration - 2))" >/dev/null &
"$bin/mpog-vesc-drive" "$uri" --id 24 --speed 0.8 --duration-s "$((duration - 2))" >/dev/null &
wait "$plant"; plant=
wait
grep -E '^(plant|cpu|timing|dds):' "$out/cpu_plant.log"
