#!/usr/bin/env bash
# ML under latency over the full stack (issue 13, part 4; docs/study.md, "ML under latency"): for
# each latency L and strategy pair, each seed one deploy/launch.sh merge with every planner's
# plan_delay_ms and every tracker's command_delay_ms set to L (separate processes, DDS, the CAN
# bus, real time). The table, JSON and plot are mpog-sim study latency's, made from these runs
# (`mpog-sim study latency --runs`): the ego's acceleration total variation, the dominant
# component of its acceleration at or above 1 Hz over the first 5 s (the merge recorder's, as in
# process), success, collision, freeze, closest approach, watchdog stops, safety-layer
# engagements; medians over the seeds.
#
#   deploy/latency.sh [--seeds N] [--seed S] [--latencies L,..] [--pairs EGO-OTHER,..]
#                     [--duration-s D] [--out DIR] [--bin DIR]
#   --seeds N: runs per (L, pair) (default 5); run n starts from the scenario's starts jittered
#   with seed S*1000003 + n (launch.sh --seed), the seeds of mpog-sim study latency --seed S.
#   --latencies: in ms (default 0,50,100,200); --pairs: default ml-ml,mpogames-mpogames.
#   --duration-s D: each run's length (default 8, at least 6: the recorder's window is 5 s; the
#   run does not end at the merge).
#   --out DIR (default a fresh /tmp/mpog-latency.XXXXXX): runs.jsonl (one line a run: latency_ms,
#   pair, n, seed, the launcher's rc and outcome, null when it gave none), latency.txt (the
#   table), latency.json, latency.png (gnuplot) and latency.csv, and per run run-L-PAIR-n/ (the
#   launcher's outcome, its stderr, every process's log).
# A run whose launcher fails is reported, kept in runs.jsonl with a null outcome and not counted
# in its row. Exit: 0 when every run gave an outcome, 1 when some did not, 2 on usage.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
bin="$root/build/bin"
seeds=5
seed=1
latencies=0,50,100,200
pairs=ml-ml,mpogames-mpogames
duration=8
out=""
usage() { awk 'NR > 1 { if (!/^#/) exit; sub(/^# ?/, ""); print }' "$0"; }
need() { [[ $# -ge 2 ]] || { echo "latency.sh: $1 needs a value" >&2; usage >&2; exit 2; }; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    --seeds) need "$@"; seeds=$2; shift 2 ;;
    --seed) need "$@"; seed=$2; shift 2 ;;
    --latencies) need "$@"; latencies=$2; shift 2 ;;
    --pairs) need "$@"; pairs=$2; shift 2 ;;
    --duration-s) need "$@"; duration=$2; shift 2 ;;
    --out) need "$@"; out=$2; shift 2 ;;
    --bin) need "$@"; bin=$2; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "latency.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
  esac
done
[[ $seeds =~ ^[0-9]+$ ]] && ((10#$seeds >= 1)) ||
  { echo "latency.sh: --seeds '$seeds' is not an integer >= 1" >&2; exit 2; }
seeds=$((10#$seeds))
[[ $seed =~ ^[0-9]{1,12}$ ]] || { echo "latency.sh: --seed '$seed' is not an integer in 0..999999999999" >&2; exit 2; }
seed=$((10#$seed))
[[ $duration =~ ^[0-9]+([.][0-9]+)?$ ]] && awk -v d="$duration" 'BEGIN { exit !(d >= 6) }' ||
  { echo "latency.sh: --duration-s '$duration' is not a number >= 6" >&2; exit 2; }
for b in mpog-sim mpog-plant; do
  [[ -x "$bin/$b" ]] || { echo "latency.sh: $bin/$b not built (cmake --build build)" >&2; exit 1; }
done
study=("$bin/mpog-sim" study latency --seeds "$seeds" --seed "$seed" --latencies "$latencies"
       --pairs "$pairs")
# The latencies (against the scenario's horizon) and pairs as mpog-sim checks them: its usage
# error (exit 2) is ours. With no runs yet it then says it has none (exit 1).
rc=0; err=$("${study[@]}" --runs /dev/null 2>&1 >/dev/null) || rc=$?
[[ $rc -ne 2 ]] || { echo "latency.sh: ${err#mpog-sim: }" >&2; exit 2; }
IFS=, read -r -a lat_list <<<"$latencies"
IFS=, read -r -a pair_list <<<"$pairs"
if [[ -z $out ]]; then out=$(mktemp -d /tmp/mpog-latency.XXXXXX); fi
mkdir -p "$out"
out=$(cd "$out" && pwd)
runs="$out/runs.jsonl"
: >"$runs"

failed=0
for l in "${lat_list[@]}"; do
  for pair in "${pair_list[@]}"; do
    ego=${pair%%-*}; other=${pair#*-}
    for ((n = 0; n < seeds; ++n)); do
      s=$((seed * 1000003 + n))
      rl="$out/run-$l-$pair-$n"
      rm -rf "$rl"; mkdir -p "$rl"
      rc=0
      "$here/launch.sh" --bin "$bin" --ego "$ego" --other "$other" --seed "$s" \
        --planner-delay-ms "$l" --actuation-delay-ms "$l" --duration-s "$duration" \
        --end-after-merged-s "$duration" --logs "$rl" >"$rl/out.json" 2>"$rl/launch.err" || rc=$?
      [[ $rc -eq 0 ]] || failed=1
      L=$l PAIR=$pair N=$n SEED=$s RC=$rc RL=$rl /usr/bin/python3 - >>"$runs" <<'PY'
import json, os
e = os.environ
rc, rl = int(e["RC"]), e["RL"]
o = None
try:
    lines = [x for x in open(os.path.join(rl, "out.json")).read().splitlines() if x.strip()]
    o = json.loads(lines[-1]) if lines else None
except (OSError, ValueError):
    o = None
if rc != 0 or not isinstance(o, dict) or "success" not in o:
    o = None
print(json.dumps({"latency_ms": float(e["L"]), "pair": e["PAIR"], "n": int(e["N"]),
                  "seed": int(e["SEED"]), "rc": rc, "logs": rl, "outcome": o},
                 separators=(",", ":")))
PY
      tail -n 1 "$runs" | /usr/bin/python3 -c '
import json, sys
r = json.loads(sys.stdin.read())
o = r["outcome"]
what = ("FAILED (launch.sh exit %d; %s/launch.err)" % (r["rc"], r["logs"])) if o is None else (
    ("success" if o["success"] else "collision" if o["collision"] else "freeze" if o["freeze"]
     else "no success") + " (tv %.2f m/s^2, oscillation %.3f m/s^2 at %.1f Hz, min_dist %.2f m)"
    % (o["ego_accel_tv"], o["ego_oscillation_amplitude_mps2"], o["ego_oscillation_frequency_hz"],
       o["min_dist_m"]))
print("latency.sh: L %g ms, %s, seed %d: %s" % (r["latency_ms"], r["pair"], r["seed"], what))
' >&2
    done
  done
done

# The table, JSON and plot: mpog-sim study latency's, over these runs.
plot=(--plot "$out")
command -v gnuplot >/dev/null || { plot=(); echo "latency.sh: no gnuplot (deploy/install-deps.sh): no latency.png" >&2; }
"${study[@]}" --runs "$runs" ${plot[@]+"${plot[@]}"} >"$out/latency.txt" || failed=1
"${study[@]}" --runs "$runs" --json >"$out/latency.json" 2>/dev/null || failed=1
cat "$out/latency.txt"
echo "latency.sh: wrote $out/latency.txt, latency.json${plot[*]:+, latency.png}, runs.jsonl; the runs' logs in $out/run-*" >&2
exit $failed
