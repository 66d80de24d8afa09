#!/bin/bash
# The vcan_guest_smoke check, run through run-in-guest.sh --setup-vcan 1: real kernel vcan works.
# candump (filter: extended id 0x317, all 29 bits) must print exactly the one matching frame that
# cansend puts on vcan0, not the non-matching frame sent just before it; and vcan0 must be of the
# vcan link type. Bounded: candump gives up after 10 s without a frame, every wait is capped.
set -euo pipefail
fail() { echo "vcan smoke: FAIL: $*" >&2; exit 1; }

[ -d /proc/net/can ] || fail "no /proc/net/can: this kernel has no CAN support"
details="$(ip -details link show vcan0)" || fail "no vcan0 interface"
echo "$details"
grep -Eq '^[[:space:]]+vcan( |$)' <<<"$details" || fail "vcan0 is not of link type vcan"
grep -q 'link/can' <<<"$details" || fail "vcan0 is not a CAN link"
grep -q ',UP' <<<"$details" || fail "vcan0 is not up"

out="$(mktemp)"
trap 'rm -f "$out"' EXIT
candump -n 1 -T 10000 'vcan0,00000317:1FFFFFFF' >"$out" 2>&1 &
dump_pid=$!

# No race with cansend: wait until candump's raw-socket filter is registered on vcan0, which
# /proc/net/can/rcvlist_fil lists as "vcan0  317  1fffffff  <function> <userdata> <matches> raw".
ready=0
deadline=$((SECONDS + 5))
while [ "$SECONDS" -lt "$deadline" ]; do
  if awk '$1 == "vcan0" && $2 ~ /^0*(8000)?0*317$/ && $NF == "raw" { found = 1 } END { exit !found }' \
       /proc/net/can/rcvlist_*; then ready=1; break; fi
  kill -0 "$dump_pid" 2>/dev/null || { cat "$out" >&2; fail "candump exited before receiving"; }
  sleep 0.05
done
if [ "$ready" -eq 0 ]; then
  # Not seen in /proc (format changed?), but candump has been running for 5 s: it has bound.
  echo "vcan smoke: warning: candump's filter not found in /proc/net/can/rcvlist_*; sending anyway" >&2
fi

cansend vcan0 00000318#DEADBEEF || fail "cansend of the non-matching frame"
cansend vcan0 00000317#0000C738 || fail "cansend of the matching frame"
dump_rc=0
wait "$dump_pid" || dump_rc=$?
[ "$dump_rc" -eq 0 ] || { cat "$out" >&2; fail "candump exited with $dump_rc"; }

got="$(tr -s ' \t' ' ' <"$out" | sed 's/^ //; s/ $//')"
want="vcan0 00000317 [4] 00 00 C7 38"
echo "candump: $got"
[ "$got" = "$want" ] || fail "candump printed '$got', expected exactly '$want'"
echo "vcan smoke: OK (kernel $(uname -r))"
