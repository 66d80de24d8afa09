#!/bin/bash
# The plant_vcan check, run through run-in-guest.sh --setup-vcan 1: mpog-plant and the
# motor-controller client (mpog-vesc-drive, which drives hw::VescClient) talk over
# socketcan:vcan0. The car's speed follows the commanded 1 m/s (STATUS feedback and the plant's
# trace), the command timeout brakes it to a stop, DDS publishes on the guest's loopback, and
# can-utils' candump shows the exact VESC frames:
#   00000317#00001206           SET_RPM 4614 ERPM (1 m/s x 4614) to VESC 23
#   00000817#00020C0199         PROCESS_SHORT_BUFFER: sender 0, mode 2, SET_SERVO_POS 0.409
#                               (0.1 rad x -1.2135 + 0.5304)
#   00000917#00001206000000B9   STATUS: 4614 ERPM, 0.0 A, duty 0.185 (steady at 1 m/s)
#   00000917#....FFCE....       STATUS while the timeout brakes: -5.0 A (the scenario's
#                               vesc_timeout_brake_current_a)
#   00000917#0000000000000000   STATUS: stopped
#   00001017#..., 00001B17#...  STATUS_4, STATUS_5
#   tests/vcan/plant_vcan.sh BIN_DIR
# Timing is generous: under TCG the guest computes 15-35x slower than the host.
set -euo pipefail
bin="$1"
out="$(mktemp -d)"
fail() {
  echo "plant_vcan: FAIL: $*" >&2
  for f in plant.log drive.txt; do [ -f "$out/$f" ] && { echo "--- $f" >&2; cat "$out/$f" >&2; }; done
  exit 1
}
trap 'kill "${plant:-}" "${dump:-}" 2>/dev/null || true; rm -rf "$out"' EXIT
[ -d /proc/net/can ] || fail "no /proc/net/can: this kernel has no CAN support"
ip link show vcan0 >/dev/null || fail "no vcan0"

candump -L vcan0 >"$out/candump.log" 2>&1 &
dump=$!
# candump's raw socket is bound once /proc/net/can/rcvlist_all lists a raw receiver on vcan0.
for _ in $(seq 100); do
  awk '$1 == "vcan0" && $NF == "raw" { f = 1 } END { exit !f }' /proc/net/can/rcvlist_all && break
  sleep 0.05
done

"$bin/mpog-plant" --cars 1 --car 0:socketcan:vcan0 --vesc-id 0:23 --timeout-mode brake \
  --duration-s 120 --stats --trace "$out/trace.csv" >"$out/plant.log" 2>&1 &
plant=$!
for _ in $(seq 600); do grep -q 'running:' "$out/plant.log" && break; sleep 0.05; done
grep -q 'running:' "$out/plant.log" || fail "the plant did not start"

# A malformed frame for VESC 23 (SET_RPM with 2 bytes): counted, ignored.
cansend vcan0 00000317#0000 || fail "cansend"
"$bin/mpog-vesc-drive" socketcan:vcan0 --id 23 --speed 1.0 --steer 0.1 --duration-s 4 \
  --watch-s 3 >"$out/drive.txt" || fail "mpog-vesc-drive failed"
cat "$out/drive.txt"
kill -0 "$plant" || fail "the plant died"
kill -INT "$plant"
rc=0
wait "$plant" || rc=$?
plant=
[ "$rc" -eq 0 ] || fail "mpog-plant exited with $rc after SIGINT"
sleep 0.2
kill -INT "$dump" 2>/dev/null || true
wait "$dump" 2>/dev/null || true
dump=
cat "$out/plant.log"

awk '/^drive:/ { for (i = 1; i < NF; ++i) if ($i == "last_speed_mps") v = $(i + 1) }
     END { exit !(v >= 0.99 && v <= 1.01) }' "$out/drive.txt" || fail "commanded speed not reached"
grep -Eq '^silent: .*last_speed_mps 0\.000' "$out/drive.txt" || fail "the timeout did not stop the car"
awk -F, '$2 == 0 && $6 > max { max = $6 } END { exit !(max >= 0.99) }' "$out/trace.csv" ||
  fail "trace: the car never reached 1 m/s"
tail -n 1 "$out/trace.csv" | grep -Eq '^[0-9.]+,0,.*,0\.0000,[^,]*,[^,]*,[^,]*,[^,]*,1,brake$' ||
  fail "trace: the car did not end stopped and timed out ($(tail -n 1 "$out/trace.csv"))"
grep -q 'event timeout_engaged: car 0' "$out/plant.log" || fail "no timeout_engaged event"
grep -Eq '^car 0: VESC 23, .*malformed 1 \(wrong length 1' "$out/plant.log" ||
  fail "the malformed frame was not counted"
grep -Eq '^dds: on, published [1-9]' "$out/plant.log" || fail "no VehicleState published"

n() { grep -Ec "vcan0 $1\$" "$out/candump.log" || true; }
echo "candump: $(wc -l <"$out/candump.log") frames"
[ "$(n '00000317#00001206')" -ge 100 ] || fail "candump: SET_RPM 00000317#00001206 missing"
[ "$(n '00000817#00020C0199')" -ge 100 ] || fail "candump: servo 00000817#00020C0199 missing"
[ "$(n '00000317#0000')" -eq 1 ] || fail "candump: the malformed frame 00000317#0000 missing"
[ "$(n '00000917#00001206000000B9')" -ge 5 ] || fail "candump: steady STATUS 00000917#00001206000000B9 missing"
[ "$(n '00000917#[0-9A-F]{8}FFCE[0-9A-F]{4}')" -ge 1 ] || fail "candump: braking STATUS (-5 A) missing"
[ "$(n '00000917#0000000000000000')" -ge 5 ] || fail "candump: stopped STATUS missing"
[ "$(n '00001017#[0-9A-F]{16}')" -ge 5 ] || fail "candump: STATUS_4 missing"
[ "$(n '00001B17#[0-9A-F]{16}')" -ge 5 ] || fail "candump: STATUS_5 missing"
grep -vE 'vcan0 0000(03|08|09|10|1B)17#' "$out/candump.log" && fail "candump: unexpected frames"
echo "plant_vcan: OK (kernel $(uname -r))"
