#!/bin/bash
# deploy/table1.sh's smoke (issue 13, part 3): one trial of four pairs through the stack, beside
# mpog-sim matrix --trials 1. Asserts the files exist, the tables hold exactly the pairs run with
# rates in [0, 1] (the other cells null), each trial's record and each cell's rates follow from
# the per-trial outcome JSON the launcher printed, the in-process grids are mpog-sim matrix's, and
# the markdown holds every table and trial.
#   tests/integration/stack_table1.sh BIN_DIR
# With MPOG_TABLE1_FAKE_PLANNER=1 it checks instead that a crashing launcher (a planner that exits
# 3 at start) is reported as a failed trial, not counted in its cell: exit 1, the cell's rates
# null, its failed count 1, the launcher's message in the trial's record.
set -euo pipefail
bin="$1"
here=$(cd "$(dirname "$0")" && pwd)
out=$(mktemp -d /tmp/mpog-table1-test.XXXXXX)
trap 'rm -rf "$out"' EXIT

if [[ ${MPOG_TABLE1_FAKE_PLANNER:-0} == 1 ]]; then
  fake="$out/bin"
  mkdir -p "$fake"
  for b in "$bin"/mpog-*; do ln -s "$b" "$fake/"; done
  rm "$fake/mpog-planner"
  printf '#!/bin/sh\necho "fake planner: exiting 3" >&2\nexit 3\n' >"$fake/mpog-planner"
  chmod +x "$fake/mpog-planner"
  rc=0
  "$here/../../deploy/table1.sh" --bin "$fake" --trials 1 --pairs yield-noyield --no-sim \
    --duration-s 4 --out "$out/t" || rc=$?
  [[ $rc -eq 1 ]] || { echo "stack_table1: FAIL: exit $rc with a crashing planner, expected 1" >&2; exit 1; }
  OUT="$out/t" /usr/bin/python3 - <<'PY'
import json, os, sys
t = json.load(open(os.path.join(os.environ["OUT"], "table1.json")))
i, j = t["strategies"].index("yield"), t["strategies"].index("noyield")
fail = []
if t["stack"]["failed"][i][j] != 1 or t["stack"]["outcomes"][i][j] != 0:
    fail.append(f"cell yield-noyield: failed {t['stack']['failed'][i][j]}, outcomes "
                f"{t['stack']['outcomes'][i][j]}; expected 1 and 0")
for k in ("success", "collision", "freeze"):
    if t["stack"][k][i][j] is not None:
        fail.append(f"{k} rate {t['stack'][k][i][j]} for a cell without outcome (expected null)")
if len(t["failures"]) != 1 or "planner" not in t["failures"][0].get("error", ""):
    fail.append(f"the failure does not name the planner: {t['failures']}")
if any("collision" in r for r in t["failures"]):
    fail.append("a failed trial carries a collision field")
md = open(os.path.join(os.environ["OUT"], "table1.md")).read()
if "FAILED (launcher exit 1" not in md or "(1 failed)" not in md:
    fail.append("the markdown does not report the failed trial")
if fail:
    print("stack_table1: FAIL: " + "; ".join(fail), file=sys.stderr)
    sys.exit(1)
print(f"stack_table1: a crashing launcher is a failed trial: {t['failures'][0]['error']}")
PY
  exit 0
fi

pairs=mpogames-mpogames,ml-mpogames,yield-noyield,noyield-noyield
rc=0
"$here/../../deploy/table1.sh" --bin "$bin" --trials 1 --seed 1 --pairs "$pairs" --out "$out" || rc=$?
[[ $rc -eq 0 ]] || { echo "stack_table1: FAIL: table1.sh exited $rc" >&2; tail -n 5 "$out"/trial-*/launch.err >&2; exit 1; }
OUT="$out" PAIRS="$pairs" /usr/bin/python3 - <<'PY'
import json, os, sys
out, pairs = os.environ["OUT"], os.environ["PAIRS"].split(",")
fail = []
for f in ("table1.json", "table1.md", "trials.jsonl", "sim_matrix.json"):
    if not os.path.isfile(os.path.join(out, f)):
        fail.append(f"{f} missing")
if fail:
    print("stack_table1: FAIL: " + "; ".join(fail), file=sys.stderr)
    sys.exit(1)
t = json.load(open(os.path.join(out, "table1.json")))
S = t["strategies"]
if S != ["yield", "noyield", "ml", "mpogames"]:
    fail.append(f"strategies {S}")
if t["pairs"] != pairs or t["trials"] != 1:
    fail.append(f"pairs {t['pairs']}, trials {t['trials']}")
rows = [json.loads(l) for l in open(os.path.join(out, "trials.jsonl")) if l.strip()]
if len(rows) != len(pairs):
    fail.append(f"{len(rows)} trials recorded for {len(pairs)} pairs")
for i, ego in enumerate(S):
    for j, other in enumerate(S):
        run = f"{ego}-{other}" in pairs
        for k in ("success", "collision", "freeze"):
            v = t["stack"][k][i][j]
            if not run and v is not None:
                fail.append(f"{ego}-{other} was not run but its {k} rate is {v}")
            if run and not (isinstance(v, (int, float)) and 0.0 <= v <= 1.0):
                fail.append(f"{ego}-{other}: {k} rate {v} is not in [0, 1]")
        if run and (t["stack"]["outcomes"][i][j], t["stack"]["failed"][i][j]) != (1, 0):
            fail.append(f"{ego}-{other}: outcomes {t['stack']['outcomes'][i][j]}, failed "
                        f"{t['stack']['failed'][i][j]}")
# Every trial's record and its cell's rates from the outcome JSON the launcher printed.
for r in rows:
    lines = [l for l in open(os.path.join(r["logs"], "out.json")).read().splitlines() if l.strip()]
    o = json.loads(lines[-1])
    i, j = S.index(r["ego"]), S.index(r["other"])
    if r["seed"] != 1 * 1000003 + r["trial"]:
        fail.append(f"{r['ego']}-{r['other']}: seed {r['seed']}, mpog-sim matrix's is 1000003")
    for k in ("success", "collision", "freeze", "min_dist_m", "merge_order"):
        if r.get(k) != o.get(k):
            fail.append(f"{r['ego']}-{r['other']}: {k} {r.get(k)} but the outcome says {o.get(k)}")
    for k in ("success", "collision", "freeze"):
        if t["stack"][k][i][j] != (1.0 if o[k] else 0.0):
            fail.append(f"{r['ego']}-{r['other']}: {k} rate {t['stack'][k][i][j]}, outcome {o[k]}")
    if o["collision"] != (o["min_dist_m"] < 0.6):
        fail.append(f"{r['ego']}-{r['other']}: collision {o['collision']} at {o['min_dist_m']} m")
sim = json.load(open(os.path.join(out, "sim_matrix.json")))
if t["sim"] != sim:
    fail.append("table1.json's in-process grids are not mpog-sim matrix's")
md = open(os.path.join(out, "table1.md")).read()
for h in ("## success rate", "## collision rate", "## freeze rate"):
    if h not in md:
        fail.append(f"the markdown lacks '{h}'")
for r in rows:
    if f"| {r['ego']}-{r['other']} | 0 | {r['seed']} |" not in md:
        fail.append(f"the markdown lacks the trial {r['ego']}-{r['other']}")
if fail:
    print("stack_table1: FAIL: " + "; ".join(fail), file=sys.stderr)
    sys.exit(1)
for r in rows:
    print(f"stack_table1: {r['ego']}-{r['other']}: success {r['success']}, collision "
          f"{r['collision']}, freeze {r['freeze']}, min_dist {r['min_dist_m']:.2f} m")
PY
