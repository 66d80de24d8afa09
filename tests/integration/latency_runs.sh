#!/bin/bash
# mpog-sim study latency --runs (deploy/latency.sh's tables over the stack): from a file of
# launcher outcomes the rows are the medians and rates of exactly the runs given for each
# (L, pair), a run without an outcome is left out and said so, a row without any is an error
# (exit 1), and a malformed line is a usage error naming the file and line (exit 2).
#   tests/integration/latency_runs.sh BIN_DIR
set -euo pipefail
bin="$1"
tmp=$(mktemp -d /tmp/mpog-latency-runs.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "latency_runs: FAIL: $*" >&2; exit 1; }
# An outcome with the recorder's fields; car k's watchdog stops and safety engagements.
run() {  # L pair n success collision tv osc_amp osc_f min_d wd safety
  printf '{"latency_ms":%s,"pair":"%s","n":%s,"seed":0,"rc":0,"outcome":{"success":%s,"collision":%s,"freeze":false,"min_dist_m":%s,"ego_accel_tv":%s,"ego_dominant_amplitude_mps2":0.2,"ego_dominant_frequency_hz":0.4,"ego_oscillation_amplitude_mps2":%s,"ego_oscillation_frequency_hz":%s,"cars":[{"watchdog_stops":%s,"safety_overrides":%s},{"watchdog_stops":0,"safety_overrides":1}]}}\n' \
    "$1" "$2" "$3" "$4" "$5" "$9" "$6" "$7" "$8" "${10}" "${11}"
}
{
  run 0 ml-ml 0 true false 3.0 0.03 1.2 0.91 0 0
  run 0 ml-ml 1 true false 5.0 0.05 1.0 0.93 0 0
  run 0 ml-ml 2 false true 4.0 0.04 1.4 0.50 1 2
  run 200 ml-ml 0 true false 9.0 0.09 1.2 0.80 0 0
  echo '{"latency_ms":200,"pair":"ml-ml","n":1,"seed":0,"rc":1,"outcome":null}'
  run 200 ml-ml 2 true false 7.0 0.07 1.2 0.70 0 0
  run 100 ml-ml 0 true false 1.0 0.01 1.0 0.9 0 0   # a latency not asked for: ignored
} >"$tmp/runs.jsonl"
study=("$bin/mpog-sim" study latency --seeds 3 --latencies 0,200 --pairs ml-ml)
"${study[@]}" --runs "$tmp/runs.jsonl" --json >"$tmp/out.json" 2>"$tmp/err" || fail "exit $?: $(cat "$tmp/err")"
grep -q "1 of 6 runs gave no outcome" "$tmp/err" || fail "the missing run not reported: $(cat "$tmp/err")"
python3 - "$tmp/out.json" <<'PY'
import json, sys
j = json.load(open(sys.argv[1]))
def fail(m): sys.exit(f"latency_runs: FAIL: {m}: {j}")
if j["source"] != "stack": fail("source")
rows = {(r["latency_ms"], r["pair"]): r for r in j["rows"]}
if sorted(rows) != [(0, "ml-ml"), (200, "ml-ml")]: fail("rows")
a, b = rows[(0, "ml-ml")], rows[(200, "ml-ml")]
exp_a = dict(runs=3, success=0.667, collision=0.333, ego_accel_tv=4.0,
             oscillation_amplitude_mps2=0.04, oscillation_frequency_hz=1.2, min_dist_m=0.91,
             watchdog_stops=1, safety_overrides=5)
exp_b = dict(runs=2, success=1, collision=0, ego_accel_tv=8.0, oscillation_amplitude_mps2=0.08,
             min_dist_m=0.75, watchdog_stops=0, safety_overrides=2)
for r, e in ((a, exp_a), (b, exp_b)):
    for k, v in e.items():
        if abs(r[k] - v) > 1e-9: fail(f"L {r['latency_ms']}: {k} = {r[k]}, expected {v}")
PY
"${study[@]}" --runs "$tmp/runs.jsonl" >"$tmp/table.txt"
grep -q "3 seeds, over the stack, medians" "$tmp/table.txt" || fail "table: $(head -2 "$tmp/table.txt")"
# A row with no outcome at all: exit 1 naming it.
rc=0; "$bin/mpog-sim" study latency --seeds 3 --latencies 0,50 --pairs ml-ml --runs "$tmp/runs.jsonl" \
  >/dev/null 2>"$tmp/err" || rc=$?
[[ $rc -eq 1 ]] && grep -q "no run of L = 50 ms, ml-ml has an outcome" "$tmp/err" || fail "empty row: exit $rc, $(cat "$tmp/err")"
# A malformed line: exit 2 naming the file and line.
{ head -n 2 "$tmp/runs.jsonl"; echo '{"latency_ms":0,"pair":"ml-ml","n":2}'; } >"$tmp/bad.jsonl"
rc=0; "${study[@]}" --runs "$tmp/bad.jsonl" >/dev/null 2>"$tmp/err" || rc=$?
[[ $rc -eq 2 ]] && grep -q -- "--runs: $tmp/bad.jsonl:3: " "$tmp/err" || fail "bad line: exit $rc, $(cat "$tmp/err")"
rc=0; "${study[@]}" --runs "$tmp/nonexistent" >/dev/null 2>"$tmp/err" || rc=$?
[[ $rc -eq 2 ]] && grep -q -- "--runs: cannot read '$tmp/nonexistent'" "$tmp/err" || fail "no file: exit $rc, $(cat "$tmp/err")"
echo "latency_runs: ok"
