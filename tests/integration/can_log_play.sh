#!/usr/bin/env bash
# mpog-can dump --log and mpog-can play over udp:// loopback buses (hw/can_log.h):
#   1. dump --log writes candump -L lines that can-utils' own log2long parses to the same frames
#      (standard, extended, remote and empty frames);
#   2. play sends the log's frames, in order and unchanged, to another bus (IFACE=URI), and takes
#      at least the log's time span (canplayer's timing: each frame at its offset);
#   3. a malformed line stops play before it sends anything: exit 2, FILE:LINE and the reason.
#   tests/integration/can_log_play.sh BIN_DIR
set -euo pipefail
bin=$1
tmp=$(mktemp -d /tmp/mpog-can-log-test.XXXXXX)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$tmp"; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
can() { "$bin/mpog-can" "$@"; }
# Per-run multicast groups (loopback only), as tests/unit/hw_can_tool_test.cc picks them.
group="239.$(( 100 + ($$ >> 16) % 100 )).$(( ($$ >> 8) % 256 )).$(( $$ % 256 ))"
bus_a="udp://$group:$(( 21000 + $$ % 1000 ))"
bus_b="udp://$group:$(( 22000 + $$ % 1000 ))"
frames=(123#DEADBEEF 00000117#0000C738 7FF#R4 001# 1FFFFFFF#0102030405060708)

# 1. Record a log.
"$bin/mpog-can" dump "$bus_a" --log --count ${#frames[@]} --timeout-ms 20000 >"$tmp/a.log" &
dump=$!; pids+=("$dump")
sleep 0.5  # the dump's socket joined the group
for f in "${frames[@]}"; do can send "$bus_a" "$f"; sleep 0.1; done
wait "$dump" || fail "dump --log: exit $?"
cat "$tmp/a.log"
[[ $(wc -l <"$tmp/a.log") -eq ${#frames[@]} ]] || fail "dump --log wrote $(wc -l <"$tmp/a.log") lines"
i=0
while read -r stamp iface frame; do
  [[ $stamp =~ ^\([0-9]{10}\.[0-9]{6}\)$ ]] || fail "line $i: timestamp '$stamp'"
  [[ $iface == "$bus_a" ]] || fail "line $i: interface '$iface'"
  [[ $frame == "${frames[$i]}" ]] || fail "line $i: frame '$frame', sent '${frames[$i]}'"
  i=$((i + 1))
done <"$tmp/a.log"
# can-utils' reader of candump -L logs (the interface renamed: log2long takes names of up to 16).
sed "s|$bus_a|can0|" "$tmp/a.log" | log2long >"$tmp/long.txt" || fail "log2long: exit $?"
cat "$tmp/long.txt"
grep -q "can0       123   \[4\]  DE AD BE EF" "$tmp/long.txt" || fail "log2long: 123#DEADBEEF"
grep -q "can0  00000117   \[4\]  00 00 C7 38" "$tmp/long.txt" || fail "log2long: 00000117#0000C738"
grep -q "can0       7FF   \[4\]  remote request" "$tmp/long.txt" || fail "log2long: 7FF#R4"
grep -q "can0  1FFFFFFF   \[8\]  01 02 03 04 05 06 07 08" "$tmp/long.txt" || fail "log2long: 1FFFFFFF#..."

# 2. Replay it onto bus B (the log's interface assigned to it), recorded there.
"$bin/mpog-can" dump "$bus_b" --log --count ${#frames[@]} --timeout-ms 20000 >"$tmp/b.log" &
dump=$!; pids+=("$dump")
sleep 0.5
start=$(date +%s%N)
can play "$tmp/a.log" "$bus_a=$bus_b" || fail "play: exit $?"
elapsed_ns=$(( $(date +%s%N) - start ))
wait "$dump" || fail "dump of the replay: exit $?"
cut -d' ' -f3 "$tmp/a.log" >"$tmp/a.frames"
cut -d' ' -f3 "$tmp/b.log" >"$tmp/b.frames"
diff "$tmp/a.frames" "$tmp/b.frames" || fail "the replayed frames differ"
span_ns=$(python3 -c "
import re, sys
t = [float(re.match(r'\((\S+)\)', l).group(1)) for l in open(sys.argv[1])]
print(int((t[-1] - t[0]) * 1e9) - 1000)" "$tmp/a.log")
(( elapsed_ns >= span_ns )) || fail "play took $elapsed_ns ns, less than the log's span $span_ns ns"

# 3. Malformed lines.
expect_usage() {  # file, pattern
  local rc=0
  can play "$1" "$bus_b" 2>"$tmp/err" || rc=$?
  [[ $rc -eq 2 ]] || fail "play $1: exit $rc, expected 2"
  grep -q -- "$2" "$tmp/err" || fail "play $1: no '$2' in: $(cat "$tmp/err")"
}
{ head -2 "$tmp/a.log"; echo "(1700000000.5) can0 123#11"; } >"$tmp/bad_stamp.log"
expect_usage "$tmp/bad_stamp.log" "bad_stamp.log:3: malformed candump log line '(1700000000.5) can0 123#11': the timestamp"
{ head -1 "$tmp/a.log"; echo "(1700000000.500000) can0 123#1"; } >"$tmp/bad_data.log"
expect_usage "$tmp/bad_data.log" "bad_data.log:2: .*data must be pairs of hex digits"
echo "(1700000000.500000) can0" >"$tmp/bad_fields.log"
expect_usage "$tmp/bad_fields.log" "bad_fields.log:1: .*no interface and frame"
echo "(1700000000.500000) can0 12345#11" >"$tmp/bad_id.log"
expect_usage "$tmp/bad_id.log" "bad_id.log:1: .*3 hex digits (standard) or 8 (extended), got 5"
echo "PASS"
