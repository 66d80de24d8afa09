#!/bin/bash
# kill -9 of mpog-plant 1 s into a merge: deploy/launch.sh ends the run (it does not hang with the
# services and the monitor still up), exits non-zero with a message naming the plant, every service
# is gone afterwards, and the outcome it wrote reports the dead plant (not clean).
#   tests/integration/stack_plant_death.sh BIN_DIR
set -euo pipefail
bin="$1"
here=$(cd "$(dirname "$0")" && pwd)
logs=$(mktemp -d /tmp/mpog-stack-plant.XXXXXX)
trap 'rm -rf "$logs"' EXIT
rc=0
timeout 60 "$here/../../deploy/launch.sh" --bin "$bin" --duration-s 8 --fault kill:plant:1.0 \
  --logs "$logs" >"$logs/out.json" 2>"$logs/err.txt" || rc=$?
cat "$logs/err.txt" >&2
fail() { echo "stack_plant_death: FAIL: $*" >&2; exit 1; }
[[ $rc -ne 124 ]] || fail "launch.sh did not return within 60 s"
[[ $rc -eq 1 ]] || fail "launch.sh exited $rc, expected 1"
grep -q "FAILED: the plant died during the run" "$logs/err.txt" || fail "no message naming the plant"
# This run's services carry NOTIFY_SOCKET=$logs/notify/...; its monitor writes $logs/outcome.json.
left=$(grep -l "NOTIFY_SOCKET=$logs/notify" /proc/[0-9]*/environ 2>/dev/null || true)
[[ -z $left ]] || fail "services still running: $left"
! pgrep -f -- "--out $logs/outcome.json" >/dev/null || fail "the monitor is still running"
grep -q '"plant_died":true' "$logs/out.json" || fail "the outcome does not report the dead plant"
grep -q '"clean":false' "$logs/out.json" || fail "the outcome is clean"
echo "stack_plant_death: launch.sh ended the run with exit 1 and reported the dead plant"
