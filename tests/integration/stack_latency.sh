#!/bin/bash
# deploy/latency.sh's smoke (issue 13, part 4): ml-ml at L = 0 and 100 ms, one seed, through the
# stack. Asserts each run's line in runs.jsonl holds the launcher's outcome (the seed as asked,
# the planners' plan delay as asked in their logs, a full oscillation window), that latency.json's
# rows are those outcomes' (one run each: its figures are the row's), and the plot is written.
#   tests/integration/stack_latency.sh BIN_DIR
set -euo pipefail
bin="$1"
here=$(cd "$(dirname "$0")" && pwd)
out=$(mktemp -d /tmp/mpog-latency-test.XXXXXX)
trap 'rm -rf "$out"' EXIT
"$here/../../deploy/latency.sh" --bin "$bin" --seeds 1 --seed 2 --latencies 0,100 --pairs ml-ml \
  --duration-s 6 --out "$out" >"$out/stdout" 2>"$out/stderr" ||
  { tail -n 20 "$out/stderr" >&2; echo "stack_latency: FAIL: latency.sh exited non-zero" >&2; exit 1; }
OUT=$out /usr/bin/python3 - <<'PY'
import json, os, sys
out = os.environ["OUT"]
def fail(m): sys.exit(f"stack_latency: FAIL: {m}")
runs = [json.loads(l) for l in open(f"{out}/runs.jsonl")]
if [(r["latency_ms"], r["pair"], r["n"], r["seed"]) for r in runs] != \
        [(0, "ml-ml", 0, 2000006), (100, "ml-ml", 0, 2000006)]:
    fail(f"runs: {[(r['latency_ms'], r['pair'], r['n'], r['seed']) for r in runs]}")
for r in runs:
    if r["rc"] != 0 or r["outcome"] is None: fail(f"run {r}")
    if r["outcome"]["oscillation_samples"] < 200: fail(f"a short window: {r['outcome']}")
j = json.load(open(f"{out}/latency.json"))
if j["source"] != "stack" or j["seeds"] != 1 or j["seed"] != 2: fail(f"latency.json: {j}")
for row, r in zip(j["rows"], runs):
    o = r["outcome"]
    if row["runs"] != 1 or row["latency_ms"] != r["latency_ms"]: fail(f"row {row}")
    for k, v in (("ego_accel_tv", o["ego_accel_tv"]), ("min_dist_m", o["min_dist_m"]),
                 ("oscillation_amplitude_mps2", o["ego_oscillation_amplitude_mps2"]),
                 ("success", 1.0 if o["success"] else 0.0)):
        if abs(row[k] - v) > 1e-3 * max(1.0, abs(v)): fail(f"row {row}: {k} is not the run's {v}")
if "over the stack" not in open(f"{out}/latency.txt").read(): fail("latency.txt")
PY
# The delay reached the services: each planner says its plan delay at start.
for k in 0 1; do
  grep -q "plan delay 100 ms" "$out/run-100-ml-ml-0/planner_$k.log" &&
    grep -q "plan delay 0 ms" "$out/run-0-ml-ml-0/planner_$k.log" ||
    { echo "stack_latency: FAIL: planner $k's plan delay is not the run's" >&2; exit 1; }
done
if command -v gnuplot >/dev/null; then
  [[ -s $out/latency.png ]] || { echo "stack_latency: FAIL: no latency.png" >&2; exit 1; }
fi
echo "stack_latency: ok"
