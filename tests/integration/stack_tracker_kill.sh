#!/bin/bash
# kill -9 of car 0's tracker 1.5 s into a merge, no restart: the car's VESC stops hearing motor
# commands and times out; the outcome reports the VESC timeout on the bus for car 0 (seen by the
# plant's emulated VESC), the tracker's exit and silence as incidents, and is not clean. (Issue
# "No collision under faults" §4: each outcome field is set by its fault.)
#   tests/integration/stack_tracker_kill.sh BIN_DIR
set -euo pipefail
bin="$1"
here=$(cd "$(dirname "$0")" && pwd)
logs=$(mktemp -d /tmp/mpog-stack-tracker.XXXXXX)
trap 'rm -rf "$logs"' EXIT
"$here/../../deploy/launch.sh" --bin "$bin" --duration-s 6 --fault kill:tracker:0:1.5 \
  --restart no --logs "$logs" >"$logs/out.json" ||
  { echo "stack_tracker_kill: launch.sh failed" >&2; tail -n 20 "$logs"/*.log >&2; exit 1; }
OUT="$logs/out.json" CHECK="${MPOG_STACK_CHECK:-outcome}" python3 - <<'PY'
import json, os, sys
o = json.loads(open(os.environ["OUT"]).read().strip().splitlines()[-1])
fail = []
if o["cars"][0]["vesc_timeouts"] < 1:
    fail.append(f"car 0's VESC timeouts {o['cars'][0]['vesc_timeouts']}, expected >= 1")
# Under the sanitizers the other car's tracker can be starved past its VESC's timeout too
# (tests/integration/stack_merge.sh): judged in the Release run only.
if os.environ["CHECK"] != "health" and o["cars"][1]["vesc_timeouts"] != 0:
    fail.append(f"car 1's VESC timed out {o['cars'][1]['vesc_timeouts']}x")
if not any("car 0: its VESC timed out" in i for i in o["incidents"]):
    fail.append("no VESC-timeout incident")
if not any(i.startswith("tracker_0 exited") for i in o["incidents"]):
    fail.append("no incident for the tracker's exit")
if o["clean"]:
    fail.append("the outcome is clean")
if fail:
    print("stack_tracker_kill: FAIL: " + "; ".join(fail), file=sys.stderr)
    print(json.dumps(o["incidents"]), file=sys.stderr)
    sys.exit(1)
print("stack_tracker_kill: car 0's VESC timeout reported; incidents: " + json.dumps(o["incidents"]))
PY
