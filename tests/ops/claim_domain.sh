#!/usr/bin/env bash
# mpog-monitor claim-domain (common/dds/domain_claim.h): the command runs with MPOG_DDS_DOMAIN in
# the range and its exit code; a held domain is skipped while its holder (the exec'd command)
# lives and free again after; a domain with a UDP socket on its ports is skipped; deploy/launch.sh
# runs in a claimed domain; bad usage exits 2 naming the value, a full range 1, a missing command
# 127.   tests/ops/claim_domain.sh BIN_DIR
set -euo pipefail
bin=$1
tmp=$(mktemp -d /tmp/mpog-claim-test.XXXXXX)
holder=""
cleanup() { [[ -n $holder ]] && kill "$holder" 2>/dev/null || true; rm -rf "$tmp"; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
claim() { "$bin/mpog-monitor" claim-domain --lock-dir "$tmp" "$@"; }

# 1. The command sees its domain, and its exit code is the claim's.
d=$(claim -- sh -c 'echo "$MPOG_DDS_DOMAIN"')
[[ $d =~ ^[0-9]+$ && $d -ge 10 && $d -le 209 ]] || fail "domain '$d' not in 10..209"
rc=0; claim -- sh -c 'exit 7' || rc=$?
[[ $rc -eq 7 ]] || fail "the command's exit 7 came back as $rc"

# 2. Held: a command holding domain d keeps the next claim off it until it exits. The holder
# says it holds d by writing a file; a holder that found d taken meanwhile (any UDP socket on
# d's ports does that: domains from 102 on lie in the kernel's ephemeral port range, so a
# passing socket of another process can) exits 1, and the step starts over from another d.
# The range d..d+1 from a held d: d+1 may have bound ports, then nothing is free.
for _ in $(seq 20); do
  d=$(claim --range 150..169 -- sh -c 'echo "$MPOG_DDS_DOMAIN"')
  rm -f "$tmp/holding"
  "$bin/mpog-monitor" claim-domain --lock-dir "$tmp" --range "$d..$d" -- \
    sh -c 'echo "$MPOG_DDS_DOMAIN" >"$1.new" && mv "$1.new" "$1" && exec sleep 60' sh "$tmp/holding" \
    2>"$tmp/holder.err" &  # $!: the exec'd command, sleep at the end
  holder=$!
  while [[ ! -e $tmp/holding ]] && kill -0 "$holder" 2>/dev/null; do sleep 0.02; done
  [[ -e $tmp/holding ]] && break
  wait "$holder" 2>/dev/null || true; holder=""
done
[[ -n $holder ]] || fail "no holder of a domain in 150..169 in 20 tries: $(cat "$tmp/holder.err")"
[[ $(cat "$tmp/holding") -eq $d ]] || fail "the holder of $d..$d holds $(cat "$tmp/holding")"
rc=0; claim --range "$d..$d" -- true 2>"$tmp/held.err" || rc=$?
[[ $rc -eq 1 ]] || fail "domain $d: a second claim while it is held exited $rc"
grep -q "no free DDS domain in $d..$d (each is claimed in $tmp" "$tmp/held.err" \
  || fail "a full range: $(cat "$tmp/held.err")"
rc=0; e=$(claim --range "$d..$((d + 1))" -- sh -c 'echo "$MPOG_DDS_DOMAIN"' 2>/dev/null) || rc=$?
[[ ( $rc -eq 0 && $e -eq $((d + 1)) ) || $rc -eq 1 ]] || fail "beside the held $d: exit $rc, domain '$e'"
kill "$holder"; wait "$holder" 2>/dev/null || true; holder=""
# Free again once its holder has exited (a passing socket on its ports may delay that: retried).
for _ in $(seq 100); do
  rc=0; e=$(claim --range "$d..$d" -- sh -c 'echo "$MPOG_DDS_DOMAIN"' 2>"$tmp/free.err") || rc=$?
  [[ $rc -eq 0 ]] && break
  grep -q "has a UDP socket bound to its ports" "$tmp/free.err" || break
  sleep 0.05
done
[[ $rc -eq 0 ]] || fail "domain $d not free after its holder exited: $(cat "$tmp/free.err")"
[[ $e -eq $d ]] || fail "claimed $e from $d..$d"

# 3. A socket on one of d's ports (as a participant of d started without a claim binds): skipped.
python3 - "$bin" "$tmp" "$d" <<'PY'
import socket, subprocess, sys
bin_dir, tmp, d = sys.argv[1], sys.argv[2], int(sys.argv[3])
s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
s.bind(("127.0.0.1", 7400 + 250 * d + 13))
r = subprocess.run([f"{bin_dir}/mpog-monitor", "claim-domain", "--lock-dir", tmp, "--range",
                    f"{d}..{d}", "--", "true"], capture_output=True, text=True)
if r.returncode != 1 or "has a UDP socket bound to its ports" not in r.stderr:
    sys.exit(f"FAIL: domain {d} with a bound port: exit {r.returncode}, {r.stderr!r}")
PY

# 4. Usage: exit 2 naming the value; a command that is not there: 127.
expect() {  # code pattern args...
  local code=$1 pattern=$2 rc=0; shift 2
  "$bin/mpog-monitor" claim-domain "$@" >"$tmp/out" 2>&1 || rc=$?
  [[ $rc -eq $code ]] && grep -qF -- "$pattern" "$tmp/out" || fail "claim-domain $*: exit $rc, $(cat "$tmp/out")"
}
expect 2 "no COMMAND: it goes after --"
expect 2 "no COMMAND: it goes after --" --range 20..30 --
expect 2 "--range: LO > HI in '30..20'" --range 30..20 -- true
expect 2 "--range: must be in 0..232, got 300" --range 10..300 -- true
expect 2 "--range: expected LO..HI, got '12'" --range 12 -- true
expect 127 "/nonexistent/cmd: No such file or directory" -- /nonexistent/cmd

# 5. deploy/launch.sh without MPOG_DDS_DOMAIN runs itself under a claim: its services see one.
here=$(cd "$(dirname "$0")" && pwd)
rc=0; env -u MPOG_DDS_DOMAIN "$here/../../deploy/launch.sh" --bin "$bin" --duration-s 0.1 \
  --logs "$tmp/launch" >"$tmp/launch.out" 2>&1 || rc=$?
[[ $rc -eq 0 ]] || fail "launch.sh: exit $rc: $(tail -n 5 "$tmp/launch.out")"
ld=$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["dds_domain"])' "$tmp/launch/outcome.json")
[[ $ld =~ ^[0-9]+$ && $ld -ge 10 && $ld -le 209 ]] || fail "launch.sh's dds_domain '$ld'"
grep -q "launch.sh: DDS domain $ld " "$tmp/launch.out" || fail "launch.sh did not say its domain $ld"
echo "claim_domain: ok (domain $d)"
