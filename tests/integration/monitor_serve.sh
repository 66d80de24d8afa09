#!/usr/bin/env bash
# mpog-monitor serve (services/monitor/serve.h) through a real stack run:
#   1. usage errors exit 2 naming the value; a missing page exits 1; a port in use exits 1 with
#      "Address already in use" while the first server goes on;
#   2. during a merge through deploy/launch.sh, Foxglove's own client (@foxglove/ws-protocol,
#      services/monitor/web/test/protocol.mjs): a client that drops its connection mid-run, then
#      serverInfo, every topic advertised with its OMG IDL schema, every live topic's messages
#      decoding, a refused subscription answered with a status error, unsubscribe stopping the
#      topic while the others go on;
#   3. at the same time the page in Debian's headless Chromium (test/page.mjs, puppeteer-core):
#      it connects, shows every car with the belief, the modes and the services, and the cars
#      move; a screenshot (MPOG_SERVE_SCREENSHOT=FILE keeps it);
#   4. the run's MCAP recording (mpog-monitor record) opened in the same page plays its cars;
#   5. SIGINT: the server exits 0 having released every connection (each "connected" line has its
#      "disconnected" line, 0 connected at the end).
#   tests/integration/monitor_serve.sh BIN_DIR SOURCE_DIR
set -euo pipefail
bin=$1
[[ -n ${MPOG_DDS_DOMAIN:-} ]] || exec "$bin/mpog-monitor" claim-domain -- bash "$0" "$@"  # a DDS domain of its own
src=$2
if ! command -v node >/dev/null 2>&1; then
  echo "SKIP: node is not installed (deploy/install-deps.sh installs nodejs)"
  exit 77
fi
web=$src/services/monitor/web
for m in @foxglove/ws-protocol puppeteer-core ws; do
  if [[ ! -d $web/node_modules/$m ]]; then
    echo "FAIL: $web/node_modules/$m is missing: run deploy/install-deps.sh (npm ci in services/monitor/web)" >&2
    exit 1
  fi
done
tmp=$(mktemp -d /tmp/mpog-serve-test.XXXXXX)
pids=()
cleanup() { for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done; rm -rf "$tmp"; }
trap cleanup EXIT
fail() {
  echo "FAIL: $*" >&2
  if [[ -s $tmp/serve.out ]]; then echo "serve's log:" >&2; tail -n 20 "$tmp/serve.out" >&2; fi
  exit 1
}
# shellcheck source=tests/integration/lib.sh
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

echo "[$SECONDS s] 1. Usage"
expect_exit 2 "--port: must be in 0..65535, got 70000" mon serve --port 70000
expect_exit 2 "--bind: expected an IPv4 address, got 'localhost:1'" mon serve --port 0 --bind localhost:1
expect_exit 2 "argument was not expected: --bogus" mon serve --bogus
expect_exit 2 "nope" mon serve --port 0 --scenario nope
expect_exit 1 "the page's index.html is missing in $tmp" mon serve --port 0 --web "$tmp"
expect_exit 0 "foxglove.websocket.v1" mon serve --help

"$bin/mpog-monitor" serve --port 0 >"$tmp/serve.out" 2>"$tmp/serve.err" &
server=$!; pids+=("$server")
for _ in $(seq 100); do grep -q "listening on" "$tmp/serve.out" && break; sleep 0.1; done
port=$(sed -n 's|.*listening on http://127.0.0.1:\([0-9]*\)/.*|\1|p' "$tmp/serve.out")
[[ -n $port ]] || fail "serve did not say where it listens: $(cat "$tmp/serve.out" "$tmp/serve.err")"
expect_exit 1 "cannot listen on 127.0.0.1:$port: Address already in use" mon serve --port "$port"
kill -0 "$server" || fail "the first server died when a second one tried its port"

echo "[$SECONDS s] 2-3. A merge, watched by Foxglove's client and by the page"
all=mpog/vehicle_state,mpog/game_modes,mpog/belief,mpog/tracker_status,mpog/ego_plan/car0,mpog/ego_plan/car1,mpog/ego_plan/car2,mpog/ego_plan/car3
live=mpog/vehicle_state,mpog/game_modes,mpog/belief,mpog/tracker_status,mpog/ego_plan/car0,mpog/ego_plan/car1
# MPOG_SERVE_MIN_MOVE_M: the sanitized build's stack is not real-time and its cars may brake and
# crawl (seen: 6 cm in 1.5 s), so its ctest entry asks for less than Release's 0.3 m.
min_move=${MPOG_SERVE_MIN_MOVE_M:-0.3}
(cd "$web" && exec node test/page.mjs "http://127.0.0.1:$port/" --screenshot "$tmp/page.png" \
  --min-move-m "$min_move") \
  >"$tmp/page.json" 2>"$tmp/page.err" &
browser=$!; pids+=("$browser")
# Chromium takes seconds to start on a loaded machine: the run starts once the page is connected.
for _ in $(seq 600); do grep -q "connected (1 connected)" "$tmp/serve.out" && break; sleep 0.1; done
grep -q "connected (1 connected)" "$tmp/serve.out" || fail "the page did not connect within 60 s: $(cat "$tmp/page.err")"
(cd "$web" && exec node test/protocol.mjs "ws://127.0.0.1:$port/" --topics "$all" --live "$live") \
  >"$tmp/protocol.json" 2>"$tmp/protocol.err" &
protocol=$!; pids+=("$protocol")
"$bin/mpog-monitor" record -o "$tmp/run.mcap" mpog/vehicle_state mpog/game_modes mpog/ego_plan/car0 \
  mpog/ego_plan/car1 mpog/belief mpog/tracker_status >"$tmp/record.log" 2>&1 &
rec=$!; pids+=("$rec")
# The merge's outcome is not judged here (the stack tests do): it only has to run. The cars drive
# on for 4 s after the merge so that the clients see them move.
rc=0
"$src/deploy/launch.sh" --bin "$bin" --scenario merge2 --duration-s 10 --end-after-merged-s 4 \
  --logs "$tmp/logs" >"$tmp/launch.out" 2>&1 || rc=$?
echo "launch.sh: exit $rc"
rc=0; wait "$protocol" || rc=$?
[[ $rc -eq 0 ]] || fail "protocol.mjs: exit $rc: $(cat "$tmp/protocol.err")"
echo "protocol: $(cat "$tmp/protocol.json")"
rc=0; wait "$browser" || rc=$?
[[ $rc -eq 0 ]] || fail "page.mjs: exit $rc: $(cat "$tmp/page.err")"
echo "page: $(cat "$tmp/page.json")"
[[ -s $tmp/page.png ]] || fail "no screenshot"
if [[ -n ${MPOG_SERVE_SCREENSHOT:-} ]]; then cp "$tmp/page.png" "$MPOG_SERVE_SCREENSHOT"; fi

echo "[$SECONDS s] 4. The recording in the page"
kill -INT "$rec"
rc=0; wait "$rec" || rc=$?
[[ $rc -eq 0 && -s $tmp/run.mcap ]] || fail "record: exit $rc: $(cat "$tmp/record.log")"
(cd "$web" && exec node test/page.mjs "http://127.0.0.1:$port/" --skip-live --mcap "$tmp/run.mcap" \
  --min-move-m "$min_move") \
  >"$tmp/page_file.json" 2>"$tmp/page_file.err" || fail "page.mjs --mcap: $(cat "$tmp/page_file.err")"
echo "page, file: $(cat "$tmp/page_file.json")"

echo "[$SECONDS s] 5. SIGINT"
kill -INT "$server"
rc=0; wait "$server" || rc=$?
[[ $rc -eq 0 ]] || fail "serve: exit $rc on SIGINT: $(cat "$tmp/serve.err")"
connections=$(grep -cE "client [^ ]+ connected \(" "$tmp/serve.out" || true)
disconnected=$(grep -cE "client [^ ]+ disconnected \(" "$tmp/serve.out" || true)
(( connections >= 4 )) || fail "expected 4 connections (2 protocol clients, 2 pages), saw $connections: $(cat "$tmp/serve.out")"
(( disconnected == connections )) || fail "$connections connections, $disconnected released: $(cat "$tmp/serve.out")"
grep -E "client [^ ]+ disconnected \(" "$tmp/serve.out" | tail -n 1 | grep -q "(0 connected;" \
  || fail "not 0 connected at the end: $(tail -n 3 "$tmp/serve.out")"
grep -q "$connections connection(s)" "$tmp/serve.err" || fail "serve's summary: $(cat "$tmp/serve.err")"
echo "PASS: serve: $(tail -n 1 "$tmp/serve.err")"
