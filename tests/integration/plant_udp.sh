#!/bin/bash
# mpog-plant and the motor-controller client as two processes on the user-space bus (udp://, the
# cannelloni format on loopback multicast): the speed follows the command (STATUS feedback and the
# plant's trace), the timeout stops the car, malformed frames sent with mpog-can are counted and
# ignored while the plant keeps running, SIGINT stops it cleanly (exit 0) with its statistics.
#   tests/integration/plant_udp.sh BIN_DIR
set -euo pipefail
bin="$1"
fail() { echo "plant_udp: FAIL: $*" >&2; [ -f "$out/plant.log" ] && cat "$out/plant.log" >&2; exit 1; }
pid=$$
uri="udp://239.$((100 + (pid >> 16) % 100)).$(((pid >> 8) & 255)).$((pid & 255)):$((24000 + pid % 1000))"
out="$(mktemp -d)"
trap 'kill "$plant" 2>/dev/null || true; rm -rf "$out"' EXIT

"$bin/mpog-plant" --cars 2 --car "0:$uri" --car "1:$uri" --vesc-id 0:23 --vesc-id 1:24 \
  --timeout-mode brake --duration-s 60 --stats --no-dds --trace "$out/trace.csv" \
  >"$out/plant.log" 2>&1 &
plant=$!
for _ in $(seq 100); do grep -q 'running:' "$out/plant.log" && break; sleep 0.05; done
grep -q 'running:' "$out/plant.log" || fail "the plant did not start"

# Bad frames for VESC 23: wrong length, unknown packet id; one for another controller (25).
"$bin/mpog-can" send "$uri" 00000317#0000
"$bin/mpog-can" send "$uri" 00005517#00
"$bin/mpog-can" send "$uri" 00000319#00001206

"$bin/mpog-vesc-drive" "$uri" --id 23 --speed 1.0 --steer 0.1 --duration-s 2 --watch-s 1.5 \
  >"$out/drive.txt" || fail "mpog-vesc-drive failed: $(cat "$out/drive.txt")"
cat "$out/drive.txt"
kill -0 "$plant" || fail "the plant died"
kill -INT "$plant"
rc=0
wait "$plant" || rc=$?
[ "$rc" -eq 0 ] || fail "mpog-plant exited with $rc after SIGINT"
cat "$out/plant.log"

# STATUS said 1 m/s while commanded, 0 after the timeout braked the car.
awk '/^drive:/ { for (i = 1; i < NF; ++i) if ($i == "last_speed_mps") v = $(i + 1) }
     END { exit !(v >= 0.99 && v <= 1.01) }' "$out/drive.txt" || fail "commanded speed not reached"
grep -Eq '^silent: .*last_speed_mps 0\.000' "$out/drive.txt" || fail "the timeout did not stop the car"
# The trace agrees: car 0 reached 1 m/s and ended stopped, timed out, braking.
awk -F, '$2 == 0 && $6 > max { max = $6 } END { exit !(max >= 0.99) }' "$out/trace.csv" ||
  fail "trace: car 0 never reached 1 m/s"
tail -n 2 "$out/trace.csv" | grep -Eq '^[0-9.]+,0,.*,0\.0000,[^,]*,[^,]*,[^,]*,[^,]*,1,brake$' ||
  fail "trace: car 0 did not end stopped and timed out ($(tail -n 2 "$out/trace.csv"))"
grep -q 'event timeout_cleared: car 0' "$out/plant.log" || fail "no timeout_cleared event"
grep -q 'event timeout_engaged: car 0' "$out/plant.log" || fail "no timeout_engaged event"
# The bad frames: counted for VESC 23 (2 malformed, 1 ignored), logged, and nothing else changed.
grep -Eq '^car 0: VESC 23, .*malformed 2 \(wrong length 1, unknown packet 1\)' "$out/plant.log" ||
  fail "malformed frames not counted"
grep -q 'malformed/unsupported frames dropped' "$out/plant.log" || fail "malformed frames not logged"
grep -Eq '^car 1: VESC 24, .*motor commands 0, ' "$out/plant.log" || fail "car 1 took car 0's commands"
grep -Eq '^plant: wall .*steps [1-9]' "$out/plant.log" || fail "no statistics"
echo "plant_udp: OK"
