#!/usr/bin/env bash
# The paper's Table I over the full stack (issue 13, part 3; docs/study.md, "Table I over the
# stack"): every (ego, other) pair of yield, noyield, ml, mpogames on merge2, each trial one
# deploy/launch.sh merge (mpog-plant, per car mpog-ne-farm, mpog-planner, mpog-tracker as separate
# processes over DDS and the CAN bus, mpog-monitor recording the outcome), beside the in-process
# table of `mpog-sim matrix` with the same seeds.
#
#   deploy/table1.sh --trials N [--seed S] [--pairs EGO-OTHER,...] [--out DIR] [--bin DIR]
#                    [--duration-s D] [--no-sim]
#   --trials N: trials per cell (an integer >= 1). Trial n of every cell starts from the scenario's
#   starts jittered with seed S*1000003 + n (launch.sh --seed), the seeds mpog-sim matrix --seed S
#   uses for its trial n: the same starts in both tables. --seed S: default 1.
#   --pairs: a subset of the 16 cells, e.g. mpogames-mpogames,yield-noyield (default all 16).
#   --out DIR: where everything goes (default a fresh /tmp/mpog-table1.XXXXXX): table1.json,
#   table1.md, trials.jsonl (one line per trial), sim_matrix.json (mpog-sim matrix --json), and
#   per trial trial-EGO-OTHER-N/ (out.json: the launcher's outcome; launch.err; every process's
#   log and the plant's trace).
#   --duration-s D: each run's longest duration (default 10; a run ends 0.5 s after both cars
#   merged). --no-sim: the stack's table only.
# A trial whose launcher fails (exit non-zero: a process crashed, the plant died, no outcome) is
# reported as failed with the launcher's message, and is not counted in its cell's rates, which
# are over the trials that gave an outcome (null when none did).
# Exit: 0 when every trial gave an outcome, 1 when some launcher failed, 2 on usage.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
bin="$root/build/bin"
trials=""
seed=1
pairs=""
out=""
duration=10
sim=1
strategies=(yield noyield ml mpogames) # mpog-sim matrix's order: rows ego, columns other
usage() { awk 'NR > 1 { if (!/^#/) exit; sub(/^# ?/, ""); print }' "$0"; }
need() { [[ $# -ge 2 ]] || { echo "table1.sh: $1 needs a value" >&2; usage >&2; exit 2; }; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    --trials) need "$@"; trials=$2; shift 2 ;;
    --seed) need "$@"; seed=$2; shift 2 ;;
    --pairs) need "$@"; pairs=$2; shift 2 ;;
    --out) need "$@"; out=$2; shift 2 ;;
    --bin) need "$@"; bin=$2; shift 2 ;;
    --duration-s) need "$@"; duration=$2; shift 2 ;;
    --no-sim) sim=0; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "table1.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
  esac
done
[[ -n $trials ]] || { echo "table1.sh: --trials N is required" >&2; usage >&2; exit 2; }
[[ $trials =~ ^[0-9]+$ ]] && ((10#$trials >= 1)) ||
  { echo "table1.sh: --trials '$trials' is not an integer >= 1" >&2; exit 2; }
trials=$((10#$trials))
[[ $seed =~ ^[0-9]{1,12}$ ]] || { echo "table1.sh: --seed '$seed' is not an integer in 0..999999999999" >&2; exit 2; }
seed=$((10#$seed))
[[ $duration =~ ^[0-9]+([.][0-9]+)?$ ]] && awk -v d="$duration" 'BEGIN { exit !(d >= 4) }' ||
  { echo "table1.sh: --duration-s '$duration' is not a number >= 4" >&2; exit 2; }
is_strategy() { local s; for s in "${strategies[@]}"; do [[ $1 == "$s" ]] && return 0; done; return 1; }
cells=()
if [[ -z $pairs ]]; then
  for e in "${strategies[@]}"; do for o in "${strategies[@]}"; do cells+=("$e-$o"); done; done
else
  IFS=, read -r -a given <<<"$pairs"
  [[ ${#given[@]} -gt 0 ]] || { echo "table1.sh: --pairs '$pairs' holds no pair" >&2; exit 2; }
  for p in "${given[@]}"; do
    e=${p%%-*}; o=${p#*-}
    [[ $p == *-* ]] && is_strategy "$e" && is_strategy "$o" ||
      { echo "table1.sh: --pairs: '$p' is not EGO-OTHER of yield, noyield, ml, mpogames" >&2; exit 2; }
    for c in ${cells[@]+"${cells[@]}"}; do
      [[ $c != "$p" ]] || { echo "table1.sh: --pairs: '$p' given twice" >&2; exit 2; }
    done
    cells+=("$p")
  done
fi
for b in mpog-sim mpog-plant; do
  [[ -x "$bin/$b" ]] || { echo "table1.sh: $bin/$b not built (cmake --build build)" >&2; exit 1; }
done
if [[ -z $out ]]; then out=$(mktemp -d /tmp/mpog-table1.XXXXXX); fi
mkdir -p "$out"
out=$(cd "$out" && pwd)

if [[ $sim -eq 1 ]]; then
  echo "table1.sh: in-process table: mpog-sim matrix --trials $trials --seed $seed --jobs 2" >&2
  "$bin/mpog-sim" matrix --trials "$trials" --seed "$seed" --jobs 2 --json >"$out/sim_matrix.json" \
    2>"$out/sim_matrix.log" ||
    { echo "table1.sh: mpog-sim matrix failed" >&2; exit 1; }
else
  rm -f "$out/sim_matrix.json"
fi

# The tables from the trials so far (trials.jsonl); $1: 1 when every trial ran, 0 when the run
# was interrupted (the tables then say how many ran).
write_tables() {
  COMPLETE=$1 OUT=$out STRATEGIES="${strategies[*]}" CELLS="${cells[*]}" TRIALS=$trials SEED=$seed \
    DURATION=$duration /usr/bin/python3 - <<'PY'
import json, os
e = os.environ
out = e["OUT"]
S = e["STRATEGIES"].split()
cells = [tuple(c.split("-", 1)) for c in e["CELLS"].split()]
rows = [json.loads(l) for l in open(os.path.join(out, "trials.jsonl")) if l.strip()]
sim = None
if os.path.exists(os.path.join(out, "sim_matrix.json")):
    sim = json.load(open(os.path.join(out, "sim_matrix.json")))
    assert sim["strategies"] == S, f"mpog-sim matrix's strategies {sim['strategies']} are not {S}"
grid = lambda: [[None] * len(S) for _ in S]
stack = {k: grid() for k in ("success", "collision", "freeze", "outcomes", "failed")}
for ego, other in cells:
    i, j = S.index(ego), S.index(other)
    rs = [r for r in rows if r["ego"] == ego and r["other"] == other]
    done = [r for r in rs if r["status"] == "outcome"]
    stack["outcomes"][i][j] = len(done)
    stack["failed"][i][j] = len(rs) - len(done)
    for k in ("success", "collision", "freeze"):
        stack[k][i][j] = round(sum(1 for r in done if r[k]) / len(done), 4) if done else None
table = {"strategies": S, "scenario": "merge2", "trials": int(e["TRIALS"]),
         "seed": int(e["SEED"]), "duration_s": float(e["DURATION"]),
         "pairs": [f"{a}-{b}" for a, b in cells], "complete": e["COMPLETE"] == "1",
         "trials_run": len(rows), "stack": stack, "sim": sim,
         "failures": [r for r in rows if r["status"] == "failed"]}
json.dump(table, open(os.path.join(out, "table1.json"), "w"), indent=1)

f = lambda x: "—" if x is None else f"{x:.2f}"
md = [f"# Table I over the stack: {table['trials']} trial(s) per cell, seed {table['seed']}", "",
      "Rows: ego (car 0), columns: other (car 1); merge2. Each cell: over the stack "
      "(`deploy/table1.sh`) / in process (`mpog-sim matrix`), the same starts "
      "(trial n: seed S·1000003 + n). — : not run.", ""]
if not table["complete"]:
    md += [f"**Interrupted**: {len(rows)} of {len(cells) * table['trials']} trials ran.", ""]
for k in ("success", "collision", "freeze"):
    md += [f"## {k} rate", "", "| ego \\ other | " + " | ".join(S) + " |",
           "|---|" + "---|" * len(S)]
    for i, ego in enumerate(S):
        cellstr = []
        for j in range(len(S)):
            st = f(stack[k][i][j])
            if stack["failed"][i][j]:
                st += f" ({stack['failed'][i][j]} failed)"
            cellstr.append(st + (f" / {f(sim[k][i][j])}" if sim else ""))
        md.append(f"| {ego} | " + " | ".join(cellstr) + " |")
    md.append("")
md += ["## Trials", "", "| pair | trial | seed | outcome | min dist (m) | merge order | "
       "time to merge (s) |", "|---|---|---|---|---|---|---|"]
for r in rows:
    if r["status"] == "failed":
        md.append(f"| {r['ego']}-{r['other']} | {r['trial']} | {r['seed']} | "
                  f"FAILED (launcher exit {r['rc']}: {r['error']}) | | | |")
        continue
    what = ("success" if r["success"] else "collision" if r["collision"] else
            "freeze" if r["freeze"] else "no success")
    md.append(f"| {r['ego']}-{r['other']} | {r['trial']} | {r['seed']} | {what} | "
              f"{r['min_dist_m']:.2f} | {r['merge_order']} | {r['time_to_merge_s']} |")
open(os.path.join(out, "table1.md"), "w").write("\n".join(md) + "\n")
print("\n".join(md[:md.index("## Trials")]))
PY
  echo "table1.sh: wrote $out/table1.json, $out/table1.md, the trials' logs in $out/trial-*" >&2
}
results="$out/trials.jsonl"
: >"$results"
trap 'echo "table1.sh: interrupted; the tables hold the trials run so far" >&2; write_tables 0; exit 130' INT TERM
failed=0
for cell in "${cells[@]}"; do
  ego=${cell%%-*}; other=${cell#*-}
  for ((n = 0; n < trials; ++n)); do
    s=$((seed * 1000003 + n))
    tl="$out/trial-$cell-$n"
    rm -rf "$tl"; mkdir -p "$tl"
    rc=0
    "$here/launch.sh" --bin "$bin" --scenario merge2 --ego "$ego" --other "$other" --seed "$s" \
      --duration-s "$duration" --logs "$tl" >"$tl/out.json" 2>"$tl/launch.err" || rc=$?
    [[ $rc -eq 0 ]] || failed=1
    EGO=$ego OTHER=$other N=$n SEED=$s RC=$rc TL=$tl /usr/bin/python3 - >>"$results" <<'PY'
import json, os
e = os.environ
tl, rc = e["TL"], int(e["RC"])
r = {"ego": e["EGO"], "other": e["OTHER"], "trial": int(e["N"]), "seed": int(e["SEED"]),
     "rc": rc, "logs": tl}
o = None
try:
    lines = [l for l in open(os.path.join(tl, "out.json")).read().splitlines() if l.strip()]
    o = json.loads(lines[-1]) if lines else None
except (OSError, ValueError):
    o = None
err = [l for l in open(os.path.join(tl, "launch.err"), errors="replace").read().splitlines()
       if l.startswith("launch.sh:") and "logs in" not in l and "restarting" not in l]
if rc == 0 and isinstance(o, dict) and "success" in o:
    r["status"] = "outcome"
    for k in ("success", "collision", "freeze", "min_dist_m", "merge_order", "time_to_merge_s",
              "ego_accel_tv", "other_accel_tv", "belief_final", "clean", "incidents"):
        r[k] = o.get(k)
else:
    # A crash, not an outcome: the launcher's own words, never a collision.
    r["status"] = "failed"
    r["error"] = "; ".join(err) or f"launch.sh exited {rc} without a message"
print(json.dumps(r, separators=(",", ":")))
PY
    tail -n 1 "$results" | /usr/bin/python3 -c '
import json, sys
r = json.loads(sys.stdin.read())
what = ("FAILED (launch.sh exit %d): %s" % (r["rc"], r["error"])) if r["status"] == "failed" else (
    "success" if r["success"] else "collision" if r["collision"] else "freeze" if r["freeze"]
    else "no success") + " (min_dist %.2f m, %s)" % (r["min_dist_m"], r["merge_order"])
print("table1.sh: %s-%s trial %d (seed %d): %s" % (r["ego"], r["other"], r["trial"], r["seed"], what))
' >&2
  done
done

write_tables 1
trap - INT TERM
exit $failed
