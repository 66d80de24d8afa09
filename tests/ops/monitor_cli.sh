#!/usr/bin/env bash
# mpog-monitor's live commands against a real publisher process (mpog-plant publishing VehicleState
# at a configured 50 Hz per car over DDS): list (topic, type, writer count, QoS, the monitor's own
# reader best-effort/volatile), echo (decoded fields equal what the plant wrote: its --trace CSV),
# hz (rate within 10 % of the configured one), delay (positive, small); and bad input: an unknown
# topic lists the known ones (exit 2); with nothing running, list/hz say nothing is discovered and
# give up at --timeout-s (exit 1).   tests/ops/monitor_cli.sh BIN_DIR
set -euo pipefail
bin=$1
[[ -n ${MPOG_DDS_DOMAIN:-} ]] || exec "$bin/mpog-monitor" claim-domain -- bash "$0" "$@"  # a DDS domain of its own
tmp=$(mktemp -d /tmp/mpog-monitor-test.XXXXXX)
plant_pid=""
cleanup() { [[ -n $plant_pid ]] && kill "$plant_pid" 2>/dev/null || true; rm -rf "$tmp"; }
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
mon() { "$bin/mpog-monitor" "$@"; }

# 1. Unknown topic: an error listing the known topics, exit 2.
rc=0; mon echo mpog/no_such_topic 2>"$tmp/unknown.err" || rc=$?
[[ $rc -eq 2 ]] || fail "unknown topic: exit $rc, expected 2"
grep -q "unknown topic 'mpog/no_such_topic'" "$tmp/unknown.err" || fail "unknown topic: $(cat "$tmp/unknown.err")"
for t in mpog/vehicle_state mpog/game_modes mpog/ego_plan/car0 mpog/ego_plan/car3 mpog/belief mpog/tracker_status; do
  grep -q "$t" "$tmp/unknown.err" || fail "unknown topic: '$t' not listed"
done
rc=0; mon hz mpog/vehicle_state --window 1 2>"$tmp/usage.err" || rc=$?
[[ $rc -eq 2 ]] && grep -q -- "--window: must be in 2..100000, got 1" "$tmp/usage.err" \
  || fail "bad --window: exit $rc, $(cat "$tmp/usage.err")"

# 2. Nothing running: says so, keeps waiting until --timeout-s, then exits 1 with a clear message.
start=$(date +%s.%N)
rc=0; mon list --timeout-s 2 >"$tmp/empty.out" 2>"$tmp/empty.err" || rc=$?
elapsed=$(python3 -c "import sys; print(float(sys.argv[2]) - float(sys.argv[1]))" "$start" "$(date +%s.%N)")
[[ $rc -eq 1 ]] || fail "list with nothing running: exit $rc, expected 1"
grep -q "nothing discovered yet on DDS domain $MPOG_DDS_DOMAIN; waiting up to 2 s" "$tmp/empty.err" \
  || fail "list: no 'nothing discovered yet' notice: $(cat "$tmp/empty.err")"
grep -q "nothing discovered on DDS domain $MPOG_DDS_DOMAIN within 2 s" "$tmp/empty.err" \
  || fail "list: no timeout message: $(cat "$tmp/empty.err")"
python3 -c "import sys; e=float(sys.argv[1]); sys.exit(0 if 1.9 <= e <= 6 else 1)" "$elapsed" \
  || fail "list gave up after $elapsed s, expected about 2"
rc=0; mon hz mpog/vehicle_state --timeout-s 1.5 2>"$tmp/empty_hz.err" || rc=$?
[[ $rc -eq 1 ]] && grep -q "no sample on mpog/vehicle_state within 1.5 s" "$tmp/empty_hz.err" \
  || fail "hz with nothing running: exit $rc, $(cat "$tmp/empty_hz.err")"

# 3. A publisher: the plant, two cars holding 1 m/s, VehicleState at 50 Hz per car.
"$bin/mpog-plant" --cars 2 --start-speed-mps 1 --start-distance-m 8 --state-rate-hz 50 \
  --duration-s 14 --trace "$tmp/trace.csv" --log-level warn >"$tmp/plant.log" 2>&1 &
plant_pid=$!

mon list --json --timeout-s 10 >"$tmp/list.json" || fail "list: exit $?"
mon echo mpog/vehicle_state --car 1 --count 20 --timeout-s 10 >"$tmp/echo.jsonl" \
  || fail "echo: exit $?"
mon hz mpog/vehicle_state --car 0 --window 50 --count 3 --json --timeout-s 10 >"$tmp/hz0.jsonl" \
  || fail "hz --car 0: exit $?"
mon hz mpog/vehicle_state --window 100 --count 2 --json --timeout-s 10 >"$tmp/hz.jsonl" \
  || fail "hz: exit $?"
mon delay mpog/vehicle_state --count 2 --json --timeout-s 10 >"$tmp/delay.jsonl" \
  || fail "delay: exit $?"
# The monitor's reader as the stack sees it: a second monitor lists the first one's reader.
mon echo mpog/vehicle_state --duration-s 4 >/dev/null &
echo_pid=$!
sleep 1
mon list --json --wait-s 1.5 --timeout-s 10 >"$tmp/list2.json" || fail "second list: exit $?"
wait "$echo_pid" || fail "echo --duration-s: exit $?"
# Every sample checked below is in: stop the plant now (SIGTERM: a clean exit 0 with its trace
# written) rather than waiting out its --duration-s, which only bounds a hung run.
kill -TERM "$plant_pid" 2>/dev/null || true  # (it may have reached its end already)
wait "$plant_pid" || fail "plant: exit $? ($(cat "$tmp/plant.log"))"
plant_pid=""

python3 - "$tmp" <<'PY'
import csv, json, statistics, sys
tmp = sys.argv[1]
def fail(msg):
    print("FAIL:", msg, file=sys.stderr); sys.exit(1)

# list: the topic, its type, one writer (the plant) with the state profile's QoS.
lst = json.load(open(f"{tmp}/list.json"))
topics = {t["topic"]: t for t in lst["topics"]}
t = topics.get("mpog/vehicle_state") or fail(f"list: no mpog/vehicle_state in {lst}")
if t["type"] != "mpog::msg::VehicleState": fail(f"list: type {t['type']}")
if t["writers"] != 1 or t["readers"] != 0: fail(f"list: writers {t['writers']} readers {t['readers']}")
w = t["endpoints"][0]
if w["participant"] != "mpog-plant" or w["reliable"] or w["transient_local"] or w["deadline_ns"] != 50000000:
    fail(f"list: writer {w}")
if "mpog-plant" not in lst["participants"]: fail(f"list: participants {lst['participants']}")
lst2 = json.load(open(f"{tmp}/list2.json"))
t2 = {t["topic"]: t for t in lst2["topics"]}["mpog/vehicle_state"]
readers = [e for e in t2["endpoints"] if e["kind"] == "reader"]
if len(readers) != 1 or readers[0]["participant"] != "mpog-monitor-echo" or readers[0]["reliable"] \
        or readers[0]["transient_local"]:
    fail(f"list: the monitor's reader is not one best-effort volatile reader: {t2}")

# echo: 20 samples of car 1, consecutive seq, the plant's values (its trace, 4 decimals).
samples = [json.loads(l) for l in open(f"{tmp}/echo.jsonl")]
if len(samples) != 20: fail(f"echo: {len(samples)} lines")
if any(s["car_id"] != 1 or s["lane_id"] != 1 for s in samples): fail("echo: --car 1 let other cars through")
seqs = [s["seq"] for s in samples]
if seqs != list(range(seqs[0], seqs[0] + 20)): fail(f"echo: seq not consecutive: {seqs}")
if any(abs(s["speed_mps"] - 1.0) > 1e-9 for s in samples): fail("echo: speed_mps is not the plant's 1 m/s")
trace = [r for r in csv.DictReader(open(f"{tmp}/trace.csv")) if r["car_id"] == "1"]
for s in samples:
    match = [r for r in trace if abs(float(r["s_m"]) - s["s_m"]) < 6e-5]
    if len(match) != 1: fail(f"echo: s_m {s['s_m']} matches {len(match)} trace rows")
    r = match[0]
    for k in ("px_m", "py_m", "heading_rad", "speed_mps", "steer_rad"):
        if abs(float(r[k]) - s[k]) > 6e-5: fail(f"echo: {k} {s[k]} but the plant wrote {r[k]}")
# 1 m/s x 20 ms per sample on average (each step follows the plant's loop timing, which jitters).
step = (samples[-1]["s_m"] - samples[0]["s_m"]) / 19
if any(b["s_m"] <= a["s_m"] for a, b in zip(samples, samples[1:])) or not 0.014 <= step <= 0.026:
    fail(f"echo: s_m does not advance about 0.02 m per sample (mean {step})")

# hz: 50 Hz per car, 100 Hz both cars (within 10 %); window as asked.
hz0 = [json.loads(l) for l in open(f"{tmp}/hz0.jsonl")]
if len(hz0) != 3: fail(f"hz --count 3: {len(hz0)} reports")
last = hz0[-1]
if not 45 <= last["rate_hz"] <= 55: fail(f"hz --car 0: {last['rate_hz']} Hz, configured 50")
if last["window"] != 50 or not last["min_s"] <= 1 / last["rate_hz"] <= last["max_s"] or last["std_s"] < 0:
    fail(f"hz --car 0: {last}")
hz = [json.loads(l) for l in open(f"{tmp}/hz.jsonl")]
if not 90 <= hz[-1]["rate_hz"] <= 110: fail(f"hz: {hz[-1]['rate_hz']} Hz, expected 2 x 50")

# delay: now - stamp on one host (CLOCK_MONOTONIC): positive, below 100 ms on average.
d = [json.loads(l) for l in open(f"{tmp}/delay.jsonl")][-1]
if not (0 < d["min_s"] <= d["delay_mean_s"] < 0.1) or d["clock"] != "CLOCK_MONOTONIC":
    fail(f"delay: {d}")
print(f"monitor_cli: ok (hz car 0 {last['rate_hz']:.2f} Hz, both {hz[-1]['rate_hz']:.2f} Hz, "
      f"delay mean {d['delay_mean_s']*1e3:.3f} ms)")
PY
