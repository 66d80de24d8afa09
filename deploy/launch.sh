#!/usr/bin/env bash
# Runs one merge on this machine the way the vehicle runs it: mpog-plant (both cars' dynamics,
# their VESCs on a CAN bus, VehicleState over DDS) and per car the three services (mpog-ne-farm,
# mpog-planner, mpog-tracker), plus mpog-monitor, which records the merge from the topics. Stops
# everything with SIGTERM and prints the monitor's JSON: mpog-sim merge --json's fields (success,
# collision, freeze, min_dist_m, merge_order, time_to_merge_s, ego_accel_tv, other_accel_tv,
# belief_final), then per car and the stack's statistics. docs/stack.md.
#
#   deploy/launch.sh [--ego S] [--other S] [--duration-s D] [--can URI] [--bin DIR] [--logs DIR]
#                    [--kill-planner CAR:T] [--end-after-merged-s T] [--start-distance-m D]
#                    [--start-speed-mps V]
#   S: mpogames | ml | noinf | yield | noyield (default mpogames, yield)
#   --can URI: the cars' CAN bus (default udp://239.0.0.1:PORT with a per-run port; socketcan:vcan0
#   where the kernel has vcan). --kill-planner CAR:T: kill -9 that car's planner T s after the
#   plant starts (the tracker's watchdog must stop the car).
# Each run uses its own DDS domain (MPOG_DDS_DOMAIN, default from the PID) so runs do not mix.
# Exit: 0 when the run completed (whatever its outcome), 1 when a process failed, 2 on usage.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
bin="$root/build/bin"
ego=mpogames
other=yield
duration=12
can=""
logs=""
kill_planner=""
start_distance=3.5  # 0.5 m more than mpog-sim: the stack takes 0.1-0.3 s (discovery of the plant, the first solve) to take control while the cars coast
start_speed=2.0
end_after_merged=0.5

usage() { sed -n '2,20p' "$0" | sed 's/^# \{0,1\}//'; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    --ego) ego=$2; shift 2 ;;
    --other) other=$2; shift 2 ;;
    --duration-s) duration=$2; shift 2 ;;
    --can) can=$2; shift 2 ;;
    --bin) bin=$2; shift 2 ;;
    --logs) logs=$2; shift 2 ;;
    --kill-planner) kill_planner=$2; shift 2 ;;
    --start-distance-m) start_distance=$2; shift 2 ;;
    --start-speed-mps) start_speed=$2; shift 2 ;;
    --end-after-merged-s) end_after_merged=$2; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "launch.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
  esac
done
for s in "$ego" "$other"; do
  case "$s" in mpogames|ml|noinf|yield|noyield) ;;
    *) echo "launch.sh: strategy '$s' is not one of mpogames, ml, noinf, yield, noyield" >&2; exit 2 ;;
  esac
done
for b in mpog-plant mpog-ne-farm mpog-planner mpog-tracker mpog-monitor; do
  [[ -x "$bin/$b" ]] || { echo "launch.sh: $bin/$b not built (cmake --build build)" >&2; exit 1; }
done
export MPOG_DDS_DOMAIN=${MPOG_DDS_DOMAIN:-$(( $$ % 200 + 10 ))}
[[ -n "$can" ]] || can="udp://239.0.0.1:$(( 21000 + $$ % 20000 ))"
if [[ -z "$logs" ]]; then logs=$(mktemp -d /tmp/mpog-launch.XXXXXX); fi
mkdir -p "$logs"
cfg="$here/config"

pids=()
names=()
start() {  # name, command...
  local name=$1; shift
  "$@" >"$logs/$name.log" 2>&1 &
  pids+=($!)
  names+=("$name")
}
stop_all() {
  for p in "${pids[@]}"; do kill -TERM "$p" 2>/dev/null || true; done
}
trap 'stop_all' EXIT

start monitor "$bin/mpog-monitor" --config "$cfg/monitor.conf" --duration_s "$duration" \
  --end_after_merged_s "$end_after_merged" \
  --out "$logs/outcome.json"
monitor_pid=${pids[0]}
strategy=("$ego" "$other")
for car in 0 1; do
  start "ne_farm_$car" "$bin/mpog-ne-farm" --config "$cfg/ne_farm.conf" --car $car \
    --strategy "${strategy[$car]}"
  start "planner_$car" "$bin/mpog-planner" --config "$cfg/planner.conf" --car $car \
    --strategy "${strategy[$car]}"
  start "tracker_$car" "$bin/mpog-tracker" --config "$cfg/tracker.conf" --car $car --can "$can"
done
planner_pid() { for i in "${!names[@]}"; do [[ ${names[$i]} == "planner_$1" ]] && echo "${pids[$i]}"; done; }
sleep 1.5  # discovery (announcements every 250 ms) and the first cold solves' set-up
start plant "$bin/mpog-plant" --car "0:$can" --car "1:$can" --start-distance-m "$start_distance" \
  --start-speed-mps "$start_speed" --duration-s "$(awk -v d="$duration" 'BEGIN { print d + 2 }')" --stats \
  --trace "$logs/plant_trace.csv"
plant_pid=${pids[-1]}
if [[ -n "$kill_planner" ]]; then
  kcar=${kill_planner%%:*}
  kt=${kill_planner#*:}
  ( sleep "$kt"; kill -9 "$(planner_pid "$kcar")" 2>/dev/null || true ) &
fi

# The monitor ends the run (duration, or both cars merged).
monitor_rc=0
wait "$monitor_pid" || monitor_rc=$?
failed=0
for i in "${!pids[@]}"; do
  p=${pids[$i]}
  [[ $p == "$monitor_pid" ]] && continue
  if kill -0 "$p" 2>/dev/null; then kill -TERM "$p"; fi
done
for i in "${!pids[@]}"; do
  p=${pids[$i]}
  [[ $p == "$monitor_pid" ]] && continue
  rc=0
  wait "$p" || rc=$?
  # A planner we killed on purpose exits by SIGKILL (137); anything else must exit 0.
  if [[ $rc -ne 0 && ! ( -n "$kill_planner" && ${names[$i]} == "planner_${kill_planner%%:*}" ) ]]; then
    echo "launch.sh: ${names[$i]} exited with $rc (log: $logs/${names[$i]}.log)" >&2
    failed=1
  fi
done
trap - EXIT
if [[ $monitor_rc -ne 0 || ! -s "$logs/outcome.json" ]]; then
  echo "launch.sh: the monitor failed ($monitor_rc; log: $logs/monitor.log)" >&2
  exit 1
fi
cat "$logs/outcome.json"
echo "launch.sh: logs in $logs" >&2
exit $failed
