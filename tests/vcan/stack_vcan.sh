#!/bin/bash
# The stack_vcan check, run through run-in-guest.sh --setup-vcan 1: mpog-tracker for car 0 (DDS on
# the guest's loopback) drives car 0's emulated VESC (id 23) in mpog-plant over kernel SocketCAN on
# vcan0, candump logging the bus. The plan source is mpog-plan-replay, NOT the game: a constant
# 1.2 m/s EgoPlan along car 0's lane. The real NE farm and planner (farm 2 Hz, planner 10 Hz) were
# tried here first: under TCG one single-mode solve took ~7 s, the plans went stale before the
# merge and the car stopped short of it; the game is covered natively by stack_merge_*.
# Asserts, closed loop:
#   - the car's speed follows the plan: the plant's trace holds 1.2 +- 0.1 m/s over the last 2 s of
#     the plan, the tracker's watchdog reports 0 (fresh plan) while the plan runs;
#   - candump shows the tracker's SET_RPM (00000317#...) and SET_SERVO_POS (00000817#00020C...) frames for VESC 23,
#     SET_RPM 1.2 x 4614 = 5537 ERPM (0x15A1), and no frames for any other controller id;
#   - when the plan source stops (it exits after 6 s), the tracker's watchdog (plan timeout 0.5 s)
#     reports a stale plan and brakes the car to a stop within 3 s: the trace ends at speed 0 and
#     ERPM 0, candump shows STATUS 00000917#0000000000000000 (ERPM 0, 0 A, duty 0);
#   - every process exits 0 on SIGTERM.
#   tests/vcan/stack_vcan.sh BIN_DIR [CAN_URI]     (CAN_URI default socketcan:vcan0; a udp:// URI
#                                                   runs the same check natively without candump)
set -euo pipefail
bin="$1"
can="${2:-socketcan:vcan0}"
here=$(cd "$(dirname "$0")" && pwd)
cfg="$here/../../deploy/config"
out="$(mktemp -d)"
pids=()
fail() {
  echo "stack_vcan: FAIL: $*" >&2
  for f in plant.log replay.log tracker.log; do
    [ -f "$out/$f" ] && { echo "--- $f" >&2; tail -n 30 "$out/$f" >&2; }
  done
  [ -f "$out/trace.csv" ] && { echo "--- trace.csv (every 20th line)" >&2; awk 'NR % 20 == 1' "$out/trace.csv" >&2; }
  exit 1
}
trap 'for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$out"' EXIT
export MPOG_DDS_DOMAIN=${MPOG_DDS_DOMAIN:-77}
speed=1.2
plan_s=6
socketcan=0
if [[ $can == socketcan:* ]]; then
  socketcan=1
  [ -d /proc/net/can ] || fail "no /proc/net/can: this kernel has no CAN support"
  ip link show "${can#socketcan:}" >/dev/null || fail "no ${can#socketcan:}"
  candump -L "${can#socketcan:}" >"$out/candump.log" 2>&1 &
  dump=$!
  pids+=("$dump")
  for _ in $(seq 100); do
    awk '$NF == "raw" { f = 1 } END { exit !f }' /proc/net/can/rcvlist_all && break
    sleep 0.05
  done
fi

start() {  # name, command...: started in the background, its pid in $last
  local name=$1; shift
  "$@" >"$out/$name.log" 2>&1 &
  last=$!
  pids+=("$last")
}
start tracker "$bin/mpog-tracker" --config "$cfg/tracker.conf" --car 0 --can "$can" \
  --vesc.controller_id 23 --plan_timeout_s 0.5 --state_timeout_s 0.5
tracker=$last
start replay "$bin/mpog-plan-replay" --car 0 --speed_mps "$speed" --rate_hz 20 \
  --duration_s "$plan_s"
replay=$last
for n in tracker replay; do
  for _ in $(seq 600); do grep -q 'car 0' "$out/$n.log" && break; sleep 0.1; done
  grep -q 'car 0' "$out/$n.log" || fail "mpog-$n did not start"
done
# Car 0 alone on the bus, starting at rest 6 m before the merge point.
start plant "$bin/mpog-plant" --cars 1 --car "0:$can" --vesc-id 0:23 --start-distance-m 6 \
  --duration-s 120 --stats --trace "$out/trace.csv"
plant=$last

# The replay publishes for plan_s after the car's first state, then exits.
rc=0
wait "$replay" || rc=$?
[ "$rc" -eq 0 ] || fail "mpog-plan-replay exited with $rc"
# Plant time of the source's stop, from the two logs' wall clocks (the trace is written buffered).
secs() { grep -m1 "$2" "$1" | grep -oE '[0-9]{2}:[0-9]{2}:[0-9]{2}\.[0-9]{3}' |
  awk -F: '{ print $1 * 3600 + $2 * 60 + $3 }'; }
t_plant=$(secs "$out/plant.log" 'running:')
t_stop=$(secs "$out/replay.log" 'stopping:')
[ -n "$t_plant" ] && [ -n "$t_stop" ] || fail "no start/stop times in the logs"
stop_src=$(awk -v a="$t_plant" -v b="$t_stop" 'BEGIN { d = b - a; if (d < 0) d += 86400; print d }')
echo "stack_vcan: the plan source stopped at plant t = $stop_src s"
sleep 4  # the plan timeout (0.5 s), the stop ramp from 1.2 m/s at 2.5 m/s^2 (0.5 s), TCG slack
sleep 1.5  # STATUS frames of the stopped VESC
for p in "$tracker" "$plant"; do kill -TERM "$p" 2>/dev/null || true; done
for p in "$tracker" "$plant"; do
  rc=0; wait "$p" || rc=$?
  [ "$rc" -eq 0 ] || fail "a process (pid $p) exited with $rc after SIGTERM"
done
if [ "$socketcan" -eq 1 ]; then
  sleep 0.2
  kill -INT "$dump" 2>/dev/null || true
  wait "$dump" 2>/dev/null || true
fi
pids=()
cat "$out/plant.log" "$out/replay.log"
grep -E 'watchdog|stopping' "$out/tracker.log"
grep -E 'loop' "$out/tracker.log" | tail -n 1

# Speed follows the plan: over the last 2 s before the source stopped (the car started at rest).
# Under the sanitizers (MPOG_STACK_CHECK=health) only that the car moved toward the plan's speed.
if [[ ${MPOG_STACK_CHECK:-outcome} == health ]]; then
  awk -F, -v a="$stop_src" 'NR > 1 && $1 < a && $6 > 0.3 { n++ } END { exit !(n > 0) }' "$out/trace.csv" ||
    fail "car 0 never moved under the plan (sanitizer run)"
else
  awk -F, -v a="$stop_src" 'NR > 1 && $1 > a - 2.0 && $1 < a - 0.3 { n++; if ($6 < '$speed' - 0.1 || $6 > '$speed' + 0.1) bad++ }
       END { exit !(n > 50 && bad == 0) }' "$out/trace.csv" ||
    fail "car 0's speed did not hold the plan's $speed +- 0.1 m/s"
fi
grep -q 'watchdog: 0$' "$out/tracker.log" || fail "the tracker never reported a fresh plan (watchdog 0)"
grep -q 'watchdog: 2$' "$out/tracker.log" || fail "the tracker never reported a stale plan (watchdog 2)"
stop_t=$(awk -F, -v a="$stop_src" 'NR > 1 && $1 + 0 > a && $6 + 0 <= 0.005 { print $1; exit }' "$out/trace.csv")
[ -n "$stop_t" ] || fail "trace: car 0 never stopped"
if [[ ${MPOG_STACK_CHECK:-outcome} != health ]]; then
  awk -v a="$stop_src" -v b="$stop_t" 'BEGIN { exit !(b - a < 3.0) }' ||
    fail "car 0 stopped at $stop_t s: more than 3 s after the plan source stopped at $stop_src s"
fi
tail -n 20 "$out/trace.csv" | awk -F, '{ n++; if ($6 + 0 > 0.005 || $9 + 0 != 0) bad++ }
  END { exit !(n > 0 && bad == 0) }' || fail "trace: car 0 did not end at speed 0, ERPM 0"
echo "stack_vcan: car 0 stopped at t = $stop_t s (plan source stopped at $stop_src s)"

if [ "$socketcan" -eq 1 ]; then
  n() { grep -Ec "vcan0 $1\$" "$out/candump.log" || true; }
  echo "candump: $(wc -l <"$out/candump.log") frames"
  [ "$(n '00000317#000015A1')" -ge 50 ] || fail "candump: the tracker's SET_RPM 5537 ERPM to VESC 23 missing"
  [ "$(n '00000817#00020C[0-9A-F]{4}')" -ge 100 ] || fail "candump: the tracker's servo frames to VESC 23 missing"
  [ "$(n '00000317#00000000')" -ge 1 ] || fail "candump: the tracker's SET_RPM 0 to VESC 23 missing"
  [ "$(n '00000917#0000000000000000')" -ge 5 ] || fail "candump: STATUS of the stopped VESC 23 (ERPM 0) missing"
  grep -vE 'vcan0 0000(03|08|09|10|1B)17#' "$out/candump.log" && fail "candump: frames for another id"
fi
echo "stack_vcan: OK ($(uname -r), $can)"
