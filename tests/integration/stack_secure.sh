#!/bin/bash
# A merge with DDS Security (deploy/launch.sh --secure) under two rogue plan writers for car 0, as
# stack_foreign_plan attacks it without security (where the stray plans reach car 0's tracker):
#   - mpog-plan-replay --car 0 holding car 1's planner's credentials: its writer on car 0's plan
#     topic is refused at start (exit 2, naming the permissions and the topic);
#   - mpog-plan-replay --car 0 without credentials: it discovers nothing, so it never sees a state
#     and publishes nothing, and nothing of it reaches a service.
# Car 0's tracker sees no foreign plan and no plan out of sequence, and (Release) the merge
# succeeds without collision. "secure" is in the outcome.
#   tests/integration/stack_secure.sh BIN_DIR [--no-secure]
# --no-secure runs the same attack and checks without --secure, to see the test fail there (the
# stolen credentials do not matter then: its plans reach car 0's tracker). Not a ctest entry.
#
# Fast DDS 2.9.1 (Debian 12) sometimes never completes the handshake of one pair of participants
# (no error; the pair never matches; docs/operations.md, "DDS Security"). The plant then releases
# the cars by its timeout with a car that has no plan, or before every reader matched. Such a run,
# told apart by the plant's log, is run once more (saying so); any other failure, or a second
# stall, fails the test.
set -euo pipefail
bin="$1"
[[ -n ${MPOG_DDS_DOMAIN:-} ]] || exec "$bin/mpog-monitor" claim-domain -- bash "$0" "$@"  # a DDS domain of its own
secure=(--secure)
[[ ${2:-} == --no-secure ]] && secure=()
here=$(cd "$(dirname "$0")" && pwd)
logs=""
trap 'kill "${anon:-}" 2>/dev/null || true; [[ -n $logs ]] && rm -rf "$logs"' EXIT

attempt() {
logs=$(mktemp -d /tmp/mpog-stack-secure.XXXXXX)
"$here/../../deploy/launch.sh" --bin "$bin" --duration-s 6 --logs "$logs" ${secure[@]+"${secure[@]}"} \
  >"$logs/out.json" 2>"$logs/err.txt" &
launcher=$!
# After the plant's start (the launcher made the PKI before the services, the plant 1.5 s after
# them): a fixed sleep raced make-pki.sh on a loaded machine.
for _ in $(seq 600); do [[ -e $logs/plant.log ]] && break; sleep 0.05; done
[[ -e $logs/plant.log ]] || { echo "stack_secure: the plant did not start within 30 s" >&2; exit 1; }
sleep 1
env -u MPOG_DDS_SECURITY_DIR "$bin/mpog-plan-replay" --car 0 --speed_mps 0.5 --duration_s 3 \
  >"$logs/anon.log" 2>&1 &
anon=$!
stolen_rc=0
MPOG_DDS_SECURITY_DIR="${secure[*]:+$logs/pki}" "$bin/mpog-plan-replay" --car 0 --speed_mps 0.5 --duration_s 3 \
  --dds.security.identity car1-planner >"$logs/stolen.log" 2>&1 || stolen_rc=$?
rc=0
wait "$launcher" || rc=$?
kill -TERM "$anon" 2>/dev/null || true
wait "$anon" || true
anon=""
[[ $rc -eq 0 ]] || { echo "stack_secure: launch.sh exited $rc" >&2; cat "$logs/err.txt" >&2; return 1; }
fail=()
[[ $stolen_rc -eq 2 ]] || fail+=("the replay with car 1's credentials exited $stolen_rc, not 2")
grep -q "car1-planner/permissions.p7s" "$logs/stolen.log" && grep -q "mpog/ego_plan/car0" "$logs/stolen.log" ||
  fail+=("the refusal does not name the permissions and the topic: $(tail -2 "$logs/stolen.log")")
grep -q "published 0 plans" "$logs/anon.log" ||
  fail+=("the replay without credentials published: $(tail -1 "$logs/anon.log")")
if [[ ${#fail[@]} -gt 0 ]]; then
  printf 'stack_secure: FAIL: %s\n' "${fail[@]}" >&2
  return 1
fi
OUT="$logs/out.json" CHECK="${MPOG_STACK_CHECK:-outcome}" python3 - <<'PY'
import json, os, sys
o = json.loads(open(os.environ["OUT"]).read().strip().splitlines()[-1])
fail = []
if not o.get("secure"):
    fail.append("the outcome is not secure")
c0 = o["cars"][0]
if c0["foreign_plans"] != 0:
    fail.append(f"car 0 got {c0['foreign_plans']} foreign plans")
if c0.get("plan_seq_regressions"):
    fail.append(f"car 0 got {c0['plan_seq_regressions']} plans out of sequence")
if any("writer" in i for i in o["incidents"]):
    fail.append(f"an incident of a second writer: {o['incidents']}")
if os.environ["CHECK"] != "health" and (o["collision"] or not o["success"]):
    fail.append(f"success {o['success']}, collision {o['collision']}")
if len(o["cars"]) != 2:
    fail.append(f"{len(o['cars'])} cars recorded")
if fail:
    print("stack_secure: FAIL: " + "; ".join(fail), file=sys.stderr)
    sys.exit(1)
print(f"stack_secure: both rogues kept out; success {o['success']}, "
      f"min distance {o['min_dist_m']:.2f} m, clean {o['clean']}")
PY
}

# The stall's mark in the plant's log: readers not all matched, or a car never commanded.
stalled() {
  grep -Eq 'VehicleState readers matched within .* anyway|cars were sent a motor command within' \
    "$logs/plant.log" 2>/dev/null
}

if attempt; then exit 0; fi
if ! stalled || [[ -n ${MPOG_STACK_SECURE_RETRY:-} ]]; then exit 1; fi
echo "stack_secure: a DDS Security handshake stalled (the plant: $(grep -Eo '[0-9]+ of [0-9]+ (VehicleState readers|cars)[^:]*' "$logs/plant.log" | head -1)); once more, in a domain of its own" >&2
rm -rf "$logs"
# The retry in another domain: this run's claim is inherited (so the new one differs) and its
# processes are gone (the launcher waited for, the anonymous writer ended).
MPOG_STACK_SECURE_RETRY=1 exec "$bin/mpog-monitor" claim-domain -- bash "$0" "$@"
