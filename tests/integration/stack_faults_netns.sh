#!/bin/bash
# The fault campaign across hosts (deploy/faults.sh --hosts netns --secure; docs/operations.md,
# "Faults across hosts"): three trials, a DDS blackout, a CAN outage and a planner killed, each on
# car 0 of mpogames-yield with the cars and the plant in network namespaces of their own and DDS
# Security on. No collision, every trial as expected (the merge or a safe stop), the blackout and
# the outage really cut (their nft rules dropped datagrams both ways, between the start and end the
# launcher logged), and the table's fields for each kind.
# Needs root (ip netns, nft); skipped (exit 77) without it.
#   tests/integration/stack_faults_netns.sh BIN_DIR
set -euo pipefail
bin="$1"
here=$(cd "$(dirname "$0")" && pwd)
fail() { echo "stack_faults_netns: FAIL: $*" >&2; exit 1; }
if [[ $(id -u) -ne 0 ]] || ! ip netns list >/dev/null 2>&1 || ! command -v nft >/dev/null; then
  echo "stack_faults_netns: needs root, ip netns and nft: skipped"; exit 77
fi
work=$(mktemp -d /tmp/mpog-faults-netns.XXXXXX)
trap 'rm -rf "$work"' EXIT
rc=0
"$here/../../deploy/faults.sh" --bin "$bin" --trials 3 --kinds dds_blackout,can_outage,kill_planner \
  --duration-s 6 --hosts netns --secure --json --logs "$work/c" --keep-logs >"$work/out.json" \
  2>"$work/err.txt" || rc=$?
[[ $rc -eq 0 ]] || { cat "$work/err.txt" "$work/out.json" >&2; fail "faults.sh exited $rc"; }
python3 - "$work/out.json" "$work/c" <<'PY' || fail "the summary (above)"
import json, os, sys
s = json.loads(open(sys.argv[1]).read().strip().splitlines()[-1])
print(json.dumps(s["kinds"]))
problems = []
if s["hosts"] != "netns" or s["secure"] is not True:
    problems.append(f"hosts {s['hosts']}, secure {s['secure']}")
if s["trials"] != 3 or s["collisions"] != 0 or s["failed"] != 0:
    problems.append(f"trials {s['trials']}, collisions {s['collisions']}, failed {s['failed']}")
kinds = {k["kind"]: k for k in s["kinds"]}
if sorted(kinds) != ["can_outage", "dds_blackout", "kill_planner"]:
    problems.append(f"kinds {sorted(kinds)}")
for name, k in kinds.items():
    for field in ("trials", "collisions", "collisions_before_fault", "recovered", "safe_stops", "failed", "stopped",
                  "time_to_stop_s", "time_to_recover_s", "stale_plan_ticks"):
        if field not in k:
            problems.append(f"{name}: no {field}")
    if k.get("trials") != 1 or k.get("collisions") != 0 or k.get("collisions_before_fault") != 0:
        problems.append(f"{name}: {k.get('trials')} trials, {k.get('collisions')} collisions, "
                        f"{k.get('collisions_before_fault')} before the fault")
    # The merge or a safe stop, and nothing else.
    if k.get("recovered", 0) + k.get("safe_stops", 0) != 1:
        problems.append(f"{name}: recovered {k.get('recovered')}, safe stops {k.get('safe_stops')}")
    if name != "kill_planner" and not (k.get("datagrams_dropped") or 0) > 0:
        problems.append(f"{name}: {k.get('datagrams_dropped')} datagrams dropped")
# Each network fault as its trial's launcher recorded and logged it: dropped both ways, a start and
# an end its length apart, "fault:" and "fault end:" lines in the launcher's log.
rows = [json.loads(l) for l in open(os.path.join(sys.argv[2], "results.jsonl")) if l.strip()]
for i, kind in enumerate(("dds_blackout", "can_outage")):
    tl = os.path.join(sys.argv[2], f"trial-{i}")
    o = json.loads(open(os.path.join(tl, "out.json")).read().strip().splitlines()[-1])
    f = [x for x in o.get("faults") or [] if x.get("kind") == kind]
    if len(f) != 1:
        problems.append(f"trial {i}: faults {o.get('faults')}")
        continue
    f = f[0]
    if not (f.get("dropped_in") or 0) > 0 or not (f.get("dropped_out") or 0) > 0:
        problems.append(f"trial {i} {kind}: dropped in {f.get('dropped_in')}, out {f.get('dropped_out')}")
    length = float(rows[i]["fault"].split(":")[-1])  # KIND:CAR:T:D
    if abs(f["end_s"] - f["start_s"] - length) > 0.002:
        problems.append(f"trial {i} {kind}: start {f['start_s']}, end {f['end_s']}, length {length}")
    log = open(os.path.join(tl, "launch.err")).read()
    if f"fault: {kind} car 0 for" not in log or f"fault end: {kind} car 0" not in log:
        problems.append(f"trial {i}: no start/end lines of {kind} in its launch.err")
for p in problems:
    print("stack_faults_netns:", p, file=sys.stderr)
sys.exit(1 if problems else 0)
PY
echo "stack_faults_netns: 3 trials across hosts (secure), no collision, the cuts dropped datagrams"
