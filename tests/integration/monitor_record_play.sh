#!/usr/bin/env bash
# mpog-monitor record / play (services/monitor/record.h) through a real stack run, judged by the
# official MCAP reader (tests/mcap/check.mjs: @mcap/core, @mcap/nodejs, Foxglove's OMG IDL
# decoder, run by node):
#   1. usage errors exit 2; a recorder that gets nothing within --timeout-s exits 1 and leaves no
#      file (nor its .partial);
#   2. a merge through deploy/launch.sh recorded from start to end (SIGINT): the file opens in the
#      official reader, its CRCs check, every topic of the stack has messages and each decodes
#      with the file's own IDL schema;
#   3. record -> play -> record (the second recorder ending at --count): every sample of the first
#      file is in the second, byte for byte; play --loop replays it again (a recorder counts
#      twice its messages) until SIGTERM, then exits 0;
#   4. play refuses, with exit 1 and a message naming the fault, a truncated file, a corrupt one,
#      one whose schema differs (rewritten by the official writer with one field's type changed)
#      and a file that is not MCAP, and accepts the same recording rewritten by the official writer.
#   tests/integration/monitor_record_play.sh BIN_DIR SOURCE_DIR
set -euo pipefail
bin=$1
[[ -n ${MPOG_DDS_DOMAIN:-} ]] || exec "$bin/mpog-monitor" claim-domain -- bash "$0" "$@"  # a DDS domain of its own
src=$2
if ! command -v node >/dev/null 2>&1; then
  echo "SKIP: node is not installed (deploy/install-deps.sh installs nodejs)"
  exit 77
fi
mcap_dir=$src/tests/mcap
if [[ ! -d $mcap_dir/node_modules/@mcap/core ]]; then
  echo "FAIL: $mcap_dir/node_modules is missing: run deploy/install-deps.sh (npm ci --prefix tests/mcap)" >&2
  exit 1
fi
tmp=$(mktemp -d /tmp/mpog-record-test.XXXXXX)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$tmp"; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
# shellcheck source=tests/integration/lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"
check() { node "$mcap_dir/check.mjs" "$@"; }

echo "[$SECONDS s] 1. Usage"
# 1. Usage, and nothing half-written.
expect_exit 2 "record needs -o FILE" mon record
expect_exit 2 "unknown topic 'mpog/nope'" mon record -o "$tmp/x.mcap" mpog/nope
expect_exit 2 "--rate: expected a number" mon play "$tmp/x.mcap" --rate 0
expect_exit 2 "--loop is an option of play, not record" mon record -o "$tmp/x.mcap" --loop
expect_exit 1 "cannot open" mon play "$tmp/missing.mcap"
expect_exit 1 "cannot create $tmp/no/dir/x.mcap.partial" mon record -o "$tmp/no/dir/x.mcap"
expect_exit 1 "no sample within 1 s" mon record -o "$tmp/empty.mcap" --timeout-s 1
[[ ! -e $tmp/empty.mcap && ! -e $tmp/empty.mcap.partial ]] || fail "a failed recording left a file"

echo "[$SECONDS s] 2. A merge of the stack"
# 2. A merge of the stack, recorded: every topic of its two cars (by default record takes every
# car's EgoPlan topic, mpog/ego_plan/car0..3, and the two unused ones would stay empty).
topics=(mpog/vehicle_state mpog/game_modes mpog/ego_plan/car0 mpog/ego_plan/car1 mpog/belief
  mpog/tracker_status)
"$bin/mpog-monitor" record -o "$tmp/run.mcap" "${topics[@]}" >"$tmp/record.log" 2>&1 &
rec=$!; pids+=("$rec")
# The merge's outcome is not judged here (the stack tests do; a sanitized stack is not real-time):
# only that the recording holds what the services published.
rc=0
"$src/deploy/launch.sh" --bin "$bin" --scenario merge2 --duration-s 2 --logs "$tmp/logs" \
  >"$tmp/launch.out" 2>&1 || rc=$?
echo "launch.sh: exit $rc"
[[ -e $tmp/run.mcap.partial && ! -e $tmp/run.mcap ]] || fail "while recording: no $tmp/run.mcap.partial alone"
kill -INT "$rec"
rc=0; wait "$rec" || rc=$?
[[ $rc -eq 0 ]] || fail "record: exit $rc: $(cat "$tmp/record.log")"
[[ -s $tmp/run.mcap && ! -e $tmp/run.mcap.partial ]] || fail "record left no complete file"
all=$(IFS=,; echo "${topics[*]}")
check "$tmp/run.mcap" --topics "$all" --min-per-topic 5 | tee "$tmp/check.json" \
  || fail "the official reader rejects the recording"

echo "[$SECONDS s] 3. Round trip"
# 3. Round trip: play the recording (twice as fast) into a second recorder, which stops by itself
# once it has as many messages as the first file (no sleeping on the last ones in flight); a
# watchdog stops it by SIGTERM after 90 s if samples went missing, and the comparison says which.
# Both --reliable: best-effort loses samples on a loaded machine (seen: 10 of 1520 with a
# sanitizer build running beside), and this checks the copy, not UDP.
n=$(python3 -c "import json, sys; print(json.load(open(sys.argv[1]))['messages'])" "$tmp/check.json")
"$bin/mpog-monitor" record -o "$tmp/replayed.mcap" "${topics[@]}" --count "$n" --reliable >"$tmp/record2.log" 2>&1 &
rec2=$!; pids+=("$rec2")
# (Its sleep ends with it and holds no output open: ctest waits for the output to close.)
( trap 'kill "$sp" 2>/dev/null; exit 0' TERM; sleep 90 & sp=$!; wait "$sp"; kill -TERM "$rec2" ) \
  >/dev/null 2>&1 &
watchdog=$!; pids+=("$watchdog")
mon play "$tmp/run.mcap" --rate 2 --reliable --wait-readers 1 --wait-s 20 >"$tmp/play.log" 2>&1 \
  || fail "play: exit $?: $(cat "$tmp/play.log")"
grep -q "$n messages published from $tmp/run.mcap (0 refused)" "$tmp/play.log" \
  || fail "play: $(cat "$tmp/play.log")"
rc=0; wait "$rec2" || rc=$?
kill "$watchdog" 2>/dev/null || true
[[ $rc -eq 0 ]] || fail "second record: exit $rc: $(cat "$tmp/record2.log")"
check "$tmp/replayed.mcap" --topics "$all" >/dev/null || fail "the replayed recording does not check"
check --same-samples "$tmp/run.mcap" "$tmp/replayed.mcap" || fail "samples lost in the round trip"

echo "[$SECONDS s] --loop starts again at the end"
# --loop starts again at the end: a recorder of the replay counts twice the file's messages; the
# player then stops on SIGTERM with exit 0.
"$bin/mpog-monitor" record -o "$tmp/looped.mcap" "${topics[@]}" --count $(( 2 * n )) >"$tmp/record3.log" 2>&1 &
rec3=$!; pids+=("$rec3")
"$bin/mpog-monitor" play "$tmp/run.mcap" --rate 20 --loop --wait-readers 1 --wait-s 20 \
  >"$tmp/loop.log" 2>&1 &
player=$!; pids+=("$player")
rc=0; wait "$rec3" || rc=$?
[[ $rc -eq 0 ]] || fail "record --count of the looped replay: exit $rc: $(cat "$tmp/record3.log")"
kill -TERM "$player"
rc=0; wait "$player" || rc=$?
[[ $rc -eq 0 ]] || fail "play --loop, stopped by SIGTERM: exit $rc: $(cat "$tmp/loop.log")"
grep -q "$(( 2 * n )) messages on ${#topics[@]} topic(s)" "$tmp/record3.log" || fail "looped: $(cat "$tmp/record3.log")"

echo "[$SECONDS s] 4. Bad files."
# 4. Bad files.
size=$(stat -c %s "$tmp/run.mcap")
head -c $(( size / 2 )) "$tmp/run.mcap" >"$tmp/truncated.mcap"
expect_exit 1 "truncated" mon play "$tmp/truncated.mcap"
head -c $(( size - 3 )) "$tmp/run.mcap" >"$tmp/truncated_end.mcap"
expect_exit 1 "truncated" mon play "$tmp/truncated_end.mcap"
cp "$tmp/run.mcap" "$tmp/corrupt.mcap"
printf '\xff\xff\xff\xff\xff\xff\xff\xff' | dd of="$tmp/corrupt.mcap" bs=1 seek=$(( size / 3 )) conv=notrunc 2>/dev/null
expect_exit 1 "corrupt\|does not decompress\|truncated" mon play "$tmp/corrupt.mcap"
node "$mcap_dir/rewrite.mjs" "$tmp/run.mcap" "$tmp/wrong.mcap" --wrong-schema || fail "rewrite.mjs --wrong-schema"
expect_exit 1 "wrong schema: the file's IDL of mpog::msg::VehicleState differs" mon play "$tmp/wrong.mcap"
printf 'not an mcap file, long enough to have a footer and magic at both ends....\n' >"$tmp/text.mcap"
expect_exit 1 "not an MCAP file" mon play "$tmp/text.mcap"
node "$mcap_dir/rewrite.mjs" "$tmp/run.mcap" "$tmp/rewritten.mcap" || fail "rewrite.mjs"
expect_exit 0 "messages published from $tmp/rewritten.mcap (0 refused)" \
  mon play "$tmp/rewritten.mcap" --rate 100
echo "PASS: $(cat "$tmp/check.json")"
