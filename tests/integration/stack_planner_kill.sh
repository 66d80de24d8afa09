#!/bin/bash
# Killing the yielding car's planner (car 1, kill -9 1 s into the merge; mpogames against yield)
# makes its tracker's watchdog stop the car:
# the car is at rest within plan_timeout_s + the stop ramp from at most 2.5 m/s at
# brake_decel_mps2 + 0.3 s of motor lag after its last plan, the tracker reports the stale plan,
# and there is no collision. Supervision is off (--restart no): the stop itself is judged here. The
# stop is latched and reported (watchdog_stops 1, cause stale plan), and the outcome is not clean.
#   tests/integration/stack_planner_kill.sh BIN_DIR
set -euo pipefail
bin="$1"
here=$(cd "$(dirname "$0")" && pwd)
logs=$(mktemp -d /tmp/mpog-stack-kill.XXXXXX)
trap 'rm -rf "$logs"' EXIT
out=$("$here/../../deploy/launch.sh" --bin "$bin" --ego mpogames --other yield \
  --duration-s 5 --kill-planner 1:1.0 --restart no --logs "$logs") ||
  { echo "stack_planner_kill: launch.sh failed" >&2; tail -n 20 "$logs"/*.log >&2; exit 1; }
echo "$out"
car1=$(echo "$out" | grep -o '"cars":\[{[^]]*\]' | sed 's/.*},{//')
field() { echo "$1" | grep -o "\"$2\":[^,}]*" | head -1 | cut -d: -f2; }
conf="$here/../../deploy/config/tracker.conf"
timeout_s=$(sed -n 's/^plan_timeout_s *= *\([0-9.]*\).*/\1/p' "$conf")
decel=$(sed -n 's/^brake_decel_mps2 *= *\([0-9.]*\).*/\1/p' "$conf")
bound=$(awk -v t="$timeout_s" -v d="$decel" 'BEGIN { print t + 2.5 / d + 0.3 }')
stopped=$(field "$car1" stopped_after_last_plan_s)
# Under the sanitizers (MPOG_STACK_CHECK=health) car 0's NE farm misses about half its deadlines,
# so whether car 0 avoids the stopped car is not judged there; the watchdog stop below is.
if [[ ${MPOG_STACK_CHECK:-outcome} != health ]]; then
  [[ $(field "$out" collision) == false ]] || { echo "stack_planner_kill: FAIL: collision" >&2; exit 1; }
fi
[[ $stopped != null ]] || { echo "stack_planner_kill: FAIL: car 1 did not stop" >&2; exit 1; }
awk -v s="$stopped" -v b="$bound" 'BEGIN { exit !(s <= b) }' ||
  { echo "stack_planner_kill: FAIL: stopped $stopped s after its last plan (bound $bound s)" >&2; exit 1; }
[[ $(field "$car1" last_watchdog) == 2 ]] ||
  { echo "stack_planner_kill: FAIL: tracker 1 does not report a stale plan" >&2; exit 1; }
[[ $(field "$car1" watchdog_stops) == 1 && $(field "$car1" last_stop_cause) == 2 ]] ||
  { echo "stack_planner_kill: FAIL: tracker 1 does not report one latched stale-plan stop" >&2; exit 1; }
[[ $(field "$out" clean) == false ]] && echo "$out" | grep -q '"incidents":\[".*planner_1 exited' ||
  { echo "stack_planner_kill: FAIL: the outcome does not report the killed planner" >&2; exit 1; }
echo "stack_planner_kill: car 1 stopped ${stopped} s after its last plan (bound ${bound} s)"
