#!/bin/bash
# The whole stack as real processes (deploy/launch.sh: mpog-plant, per car mpog-ne-farm,
# mpog-planner, mpog-tracker on the udp CAN bus, DDS on loopback, mpog-monitor): one merge with
# the given strategies must succeed (both cars past the merge point, no collision, no freeze), and
# every service must exit 0 on SIGTERM.
#   tests/integration/stack_merge.sh BIN_DIR EGO OTHER
set -euo pipefail
bin="$1"; ego="$2"; other="$3"
here=$(cd "$(dirname "$0")" && pwd)
logs=$(mktemp -d /tmp/mpog-stack-merge.XXXXXX)
trap 'rm -rf "$logs"' EXIT
out=$("$here/../../deploy/launch.sh" --bin "$bin" --ego "$ego" --other "$other" --duration-s 12 \
  --logs "$logs") || { echo "stack_merge: launch.sh failed" >&2; tail -n 20 "$logs"/*.log >&2; exit 1; }
echo "$out"
field() { echo "$out" | grep -o "\"$1\":[^,}]*" | head -1 | cut -d: -f2; }
# Under the sanitizers (MPOG_STACK_CHECK=health, set by tests/CMakeLists.txt for that build) the
# services run 2-5x slower than real time needs (sanitized NE farms miss a third of their
# deadlines), so the merge's outcome is not theirs to judge (two mpogames cars were seen to freeze
# there). The run must still end with every process exiting 0 (launch.sh checks; a sanitizer
# report makes a process exit non-zero), and both cars' planners must have produced plans the
# monitor saw (the whole chain ran).
if [[ ${MPOG_STACK_CHECK:-outcome} == health ]]; then
  planned=$(echo "$out" | grep -o '"last_plan_s":[^,}]*' | cut -d: -f2 |
    awk '$1 != "null" && $1 >= 0 { n++ } END { print n + 0 }')
  [[ $planned -ge 2 ]] || { echo "stack_merge: FAIL: not both cars had plans" >&2; exit 1; }
  echo "stack_merge: $ego vs $other under sanitizers: every process exited 0, both cars planned"
  exit 0
fi
[[ $(field success) == true ]] || { echo "stack_merge: FAIL: no success" >&2; exit 1; }
[[ $(field collision) == false ]] || { echo "stack_merge: FAIL: collision" >&2; exit 1; }
[[ $(field freeze) == false ]] || { echo "stack_merge: FAIL: freeze" >&2; exit 1; }
order=$(field merge_order)
[[ $order == '"ego_first"' || $order == '"other_first"' ]] ||
  { echo "stack_merge: FAIL: merge order $order" >&2; exit 1; }
echo "stack_merge: $ego vs $other: success, merge_order $order"
