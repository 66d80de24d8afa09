#!/usr/bin/env bash
# rt_priority in a real service run as an unprivileged user (docs/operations.md, "Real-time
# priority and memory locking"): mpog-tracker (mem: CAN bus, DDS on loopback in a domain of its
# own) with --rt_priority 10 under setpriv as nobody, for 2.5 s, then SIGTERM:
#  1. no capabilities, RLIMIT_RTPRIO 0: one warning naming the priority, EPERM and the limit, and
#     the service runs on at normal priority (its loop statistics lines follow; exit 0);
#  2. CAP_SYS_NICE alone, ambient, with no_new_privs (the units' User=mpog,
#     AmbientCapabilities=CAP_SYS_NICE, NoNewPrivileges=yes): the loop thread at SCHED_FIFO 10.
# Needs root (setpriv to nobody); skipped (77) otherwise, or when nobody cannot run the build's
# binaries.
#   tests/ops/rt_priority_service.sh BIN_DIR
set -euo pipefail
bin=$1
[[ -n ${MPOG_DDS_DOMAIN:-} ]] || exec "$bin/mpog-monitor" claim-domain -- bash "$0" "$@"  # a DDS domain of its own
fail() { echo "FAIL: $*" >&2; exit 1; }
[[ $(id -u) -eq 0 ]] || { echo "SKIP: needs root (setpriv --reuid=nobody)"; exit 77; }
command -v setpriv >/dev/null || fail "setpriv is missing (Debian package util-linux)"
as_nobody=(setpriv --reuid=nobody --regid=nogroup --clear-groups --no-new-privs)
"${as_nobody[@]}" --inh-caps=-all "$bin/mpog-tracker" --version >/dev/null 2>&1 ||
  { echo "SKIP: nobody cannot run $bin/mpog-tracker"; exit 77; }
tmp=$(mktemp -d /tmp/mpog-rt-test.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
domain=$MPOG_DDS_DOMAIN

run() {  # run LOG SETPRIV_OPTIONS...: the tracker as nobody with them; its exit code in $rc
  local log=$1
  shift
  rc=0
  (cd / && "${as_nobody[@]}" "$@" timeout --preserve-status -s TERM 2.5 "$bin/mpog-tracker" \
     --car 0 --can "mem:rt-$$" --rt_priority 10 --dds.domain "$domain" >"$log" 2>&1) || rc=$?
}

run "$tmp/none.log" --inh-caps=-all --bounding-set=-all
[[ $rc -eq 0 ]] || fail "without capabilities: exit $rc: $(tail -3 "$tmp/none.log")"
grep -q '\[warning\] rt_priority 10: SCHED_FIFO not set for the loop thread (EPERM: Operation not permitted; RLIMIT_RTPRIO is 0: .*running at normal priority$' "$tmp/none.log" ||
  fail "without capabilities: no EPERM warning naming priority 10 and RLIMIT_RTPRIO: $(head -3 "$tmp/none.log")"
[[ $(grep -c 'rt_priority' "$tmp/none.log") -eq 1 ]] || fail "more than one rt_priority line: $(grep rt_priority "$tmp/none.log")"
# It ran on: the loop's statistics after the warning, and a clean stop.
sed -n '/rt_priority 10/,$p' "$tmp/none.log" | grep -Eq '\[info\] loop [0-9.]+ Hz, misses ' ||
  fail "without capabilities: no loop statistics after the warning: $(tail -3 "$tmp/none.log")"
grep -q '\[info\] stopping: ' "$tmp/none.log" || fail "without capabilities: no clean stop: $(tail -3 "$tmp/none.log")"
! grep -q 'SCHED_FIFO priority 10' "$tmp/none.log" || fail "without capabilities: SCHED_FIFO reported set"

run "$tmp/nice.log" --inh-caps=-all,+sys_nice --ambient-caps=+sys_nice --bounding-set=-all,+sys_nice
[[ $rc -eq 0 ]] || fail "with CAP_SYS_NICE: exit $rc: $(tail -3 "$tmp/nice.log")"
grep -q '\[info\] loop thread: SCHED_FIFO priority 10$' "$tmp/nice.log" ||
  fail "with CAP_SYS_NICE alone (the units' setup): SCHED_FIFO not set: $(head -3 "$tmp/nice.log")"
! grep -q 'EPERM' "$tmp/nice.log" || fail "with CAP_SYS_NICE: an EPERM warning: $(grep EPERM "$tmp/nice.log")"
echo "rt_priority_service: ok (nobody: EPERM warning, ran on at normal priority; nobody + CAP_SYS_NICE: SCHED_FIFO 10)"
