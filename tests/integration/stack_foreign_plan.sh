#!/bin/bash
# A second plan writer for car 0 during a merge (mpog-plan-replay --car 0 on the launcher's DDS
# domain, issue "No collision under faults" §4): car 0's tracker follows its own planner's writer
# only, counts and drops the stray plans; the outcome reports them (cars[0].foreign_plans, an
# incident) and is not clean, and the merge is not disturbed (no collision).
#   tests/integration/stack_foreign_plan.sh BIN_DIR
set -euo pipefail
bin="$1"
[[ -n ${MPOG_DDS_DOMAIN:-} ]] || exec "$bin/mpog-monitor" claim-domain -- bash "$0" "$@"  # a DDS domain of its own
here=$(cd "$(dirname "$0")" && pwd)
logs=$(mktemp -d /tmp/mpog-stack-foreign.XXXXXX)
trap 'kill "${replay:-}" 2>/dev/null || true; rm -rf "$logs"' EXIT
"$here/../../deploy/launch.sh" --bin "$bin" --duration-s 6 --logs "$logs" \
  >"$logs/out.json" 2>"$logs/err.txt" &
launcher=$!
sleep 2.5  # the plant starts 1.5 s after the services
"$bin/mpog-plan-replay" --car 0 --speed_mps 0.5 --duration_s 3 >"$logs/replay.log" 2>&1 &
replay=$!
rc=0
wait "$launcher" || rc=$?
[[ $rc -eq 0 ]] || { echo "stack_foreign_plan: launch.sh exited $rc" >&2; cat "$logs/err.txt" >&2; exit 1; }
OUT="$logs/out.json" CHECK="${MPOG_STACK_CHECK:-outcome}" python3 - <<'PY'
import json, os, sys
o = json.loads(open(os.environ["OUT"]).read().strip().splitlines()[-1])
fail = []
if o["cars"][0]["foreign_plans"] < 1:
    fail.append(f"car 0's foreign plans {o['cars'][0]['foreign_plans']}, expected >= 1")
if not any("writer" in i for i in o["incidents"]):
    fail.append(f"no incident for the second writer: {o['incidents']}")
if o["clean"]:
    fail.append("the outcome is clean")
if os.environ["CHECK"] != "health" and o["collision"]:
    fail.append("collision")
if fail:
    print("stack_foreign_plan: FAIL: " + "; ".join(fail), file=sys.stderr)
    sys.exit(1)
print(f"stack_foreign_plan: {o['cars'][0]['foreign_plans']} stray plans dropped, "
      f"min distance {o['min_dist_m']:.2f} m")
PY
