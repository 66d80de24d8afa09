#!/bin/bash
# A merge of more than two cars through the whole stack as real processes (deploy/launch.sh on a
# scenario of N cars, each car's strategy the scenario's: mpog-plant with every car, per car
# mpog-ne-farm, mpog-planner, mpog-tracker on the udp CAN bus, DDS on loopback, mpog-monitor).
# Every process must exit 0 on SIGTERM (launch.sh checks), the outcome must hold every car, each
# having had states and plans and tracker statuses (its whole chain ran), and no collision. When
# the outcome says how many cars it recorded ("num_cars"), that must be N.
#   tests/integration/stack_merge_cars.sh BIN_DIR SCENARIO N [DURATION_S]
set -euo pipefail
bin="$1"; scenario="$2"; n="$3"; duration="${4:-6}"
here=$(cd "$(dirname "$0")" && pwd)
logs=$(mktemp -d /tmp/mpog-stack-merge-cars.XXXXXX)
trap 'rm -rf "$logs"' EXIT
out=$("$here/../../deploy/launch.sh" --bin "$bin" --scenario "$scenario" --duration-s "$duration" \
  --logs "$logs") ||
  { echo "stack_merge_cars: launch.sh failed" >&2; tail -n 20 "$logs"/*.log >&2; exit 1; }
echo "$out"
# Under the sanitizers (MPOG_STACK_CHECK=health) the services are not real-time: the merge's
# outcome (the collision) is not theirs to judge; every car's chain must still have run.
python3 - "$out" "$n" "${MPOG_STACK_CHECK:-outcome}" <<'PY'
import json, sys
o, n, check = json.loads(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
fails = []
cars = o.get("cars", [])
if len(cars) != n:
    fails.append(f"the outcome holds {len(cars)} cars, not {n}")
if "num_cars" in o and o["num_cars"] != n:
    fails.append(f"num_cars {o['num_cars']}, not {n}")
for k, c in enumerate(cars):
    if not c.get("samples"):
        fails.append(f"car {k}: no VehicleState recorded")
    for key in ("last_plan_s", "last_tracker_status_s"):
        if c.get(key) is None or c[key] < 0:
            fails.append(f"car {k}: {key} {c.get(key)} (its stack did not run)")
if check != "health" and o.get("collision") is not False:
    fails.append(f"collision {o.get('collision')} (min_dist_m {o.get('min_dist_m')})")
merged = [c.get("passed_merge_s") for c in cars]
if fails:
    for f in fails:
        print(f"stack_merge_cars: FAIL: {f}", file=sys.stderr)
    sys.exit(1)
print(f"stack_merge_cars: {n} cars, every car planned and tracked, collision "
      f"{o.get('collision')}, min_dist_m {o.get('min_dist_m')}, success {o.get('success')}, "
      f"passed the merge at {merged}, num_cars {o.get('num_cars', 'not in the outcome')}")
PY
