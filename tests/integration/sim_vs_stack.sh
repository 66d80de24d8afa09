#!/bin/bash
# One scenario file, two entry points (issue 11): `mpog-sim merge --scenario S --symmetric` (the
# nodes in process, simulated time) and `deploy/launch.sh --scenario S` (the same nodes as
# services over DDS and CAN, real time), both from the file's starts, strategies and vehicle.
# Both must succeed with the same merge order; the minimum distances and their difference are
# printed (the stack adds discovery, scheduling and the DDS/CAN paths, so they are not equal).
#   tests/integration/sim_vs_stack.sh BIN_DIR [SCENARIO]
set -euo pipefail
bin="$1"; scenario="${2:-merge2}"
here=$(cd "$(dirname "$0")" && pwd)
logs=$(mktemp -d /tmp/mpog-sim-vs-stack.XXXXXX)
trap 'rm -rf "$logs"' EXIT
sim=$("$bin/mpog-sim" merge --scenario "$scenario" --symmetric --json) ||
  { echo "sim_vs_stack: mpog-sim failed" >&2; exit 1; }
stack=$("$here/../../deploy/launch.sh" --bin "$bin" --scenario "$scenario" --duration-s 12 \
  --logs "$logs" | tail -n 1) ||
  { echo "sim_vs_stack: launch.sh failed" >&2; tail -n 20 "$logs"/*.log >&2; exit 1; }
SIM="$sim" STACK="$stack" CHECK="${MPOG_STACK_CHECK:-outcome}" python3 - <<'PY'
import json, os, sys
sim, stack = json.loads(os.environ["SIM"]), json.loads(os.environ["STACK"])
def show(name, d):
    print(f"sim_vs_stack: {name}: success {d['success']}, merge_order {d['merge_order']}, "
          f"min_dist_m {d['min_dist_m']:.3f}, time_to_merge_s {d['time_to_merge_s']}")
show("mpog-sim ", sim)
show("launch.sh", stack)
print(f"sim_vs_stack: min_dist_m stack - sim = {stack['min_dist_m'] - sim['min_dist_m']:+.3f} m")
fail = []
if not sim["success"]:
    fail.append("the simulated merge did not succeed")
# Under the sanitizers the services are not real time (tests/integration/stack_merge.sh): the
# stack's outcome is judged in the Release run only.
if os.environ["CHECK"] != "health":
    if not stack["success"]:
        fail.append("the stack's merge did not succeed")
    if stack["merge_order"] != sim["merge_order"]:
        fail.append(f"merge orders differ: {sim['merge_order']} vs {stack['merge_order']}")
if fail:
    print("sim_vs_stack: FAIL: " + "; ".join(fail), file=sys.stderr)
    sys.exit(1)
PY
