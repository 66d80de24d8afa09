#!/usr/bin/env bash
# The fault campaign through the stack (issue "No collision under faults", docs/operations.md,
# "Faults"): each trial is one deploy/launch.sh merge with one fault injected into one car, at a
# random time in the merge, with supervision on (a killed service restarts after 1 s, as the
# systemd units' RestartSec=1 would). The same kinds run in the simulator on the same node code
# (mpog-sim faults), and two more there: a CAN outage and a DDS blackout, which over the stack need
# the cars on hosts of their own (--hosts netns).
#
#   deploy/faults.sh --trials N [--kinds K,...] [--seed S] [--duration-s D] [--json]
#                    [--hosts loopback|netns] [--secure] [--bin DIR] [--logs DIR] [--keep-logs]
#   K: kill_farm, kill_planner, kill_tracker, kill_plant, stop_farm, stop_planner, and with
#   --hosts netns dds_blackout (the car's DDS traffic to and from every other host dropped) and
#   can_outage (its CAN link's datagrams dropped both ways) (default all the hosts allow).
#   --hosts, --secure: passed to every launch.sh run (docs/operations.md, "Hosts", "DDS Security").
#   Trial i of the campaign: kind i mod |K|, pair (mpogames-yield, mpogames-mpogames, ml-ml) and
#   car from i too, the fault's time uniform in [0.5, 3] s after the plant releases the cars and a pause's,
#   outage's or blackout's length in [0.2, 2] s, the starts jittered by launch.sh --seed, all
#   drawn from --seed (default 1): the same command runs the same campaign.
#   Every run lasts --duration-s (default 8; it does not end when both have merged, so that a
#   stopped car's driving on is seen). Per kind it reports collisions at or after the fault (must
#   be 0), collisions before it (the plant's first collision event earlier than the fault's
#   time, on the plant trace's clock: not the fault's, as mpog-sim faults counts them), recovered
#   merges (both cars passed the merge point), safe stops (no collision, not merged), the faulted
#   car's time to stop after the fault and to drive on again after the later of the fault's end
#   and its stop (p50, p99; from the plant's trace), and the faulted car's tracker ticks on a
#   stale plan. kill_plant ends a run by design: it counts as a safe stop when the
#   launcher returned non-zero naming the plant's death, and as a failure otherwise. A blackout or
#   an outage is timed from the launcher's record of it (the outcome's "faults": when its nft set
#   element went in, and its timeout), and fails its trial if that record is missing or dropped
#   nothing. Every colliding trial is listed ("collided" in the JSON), before the fault or not.
# Exit: 0 when no trial collided at or after its fault and every trial ran as expected, 1
# otherwise, 2 on usage.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
bin="$root/build/bin"
trials=""
kinds=""
hosts=loopback
secure=()
seed=1
duration=8
json=0
logs=""
keep=0
usage() { awk 'NR > 1 { if (!/^#/) exit; sub(/^# ?/, ""); print }' "$0"; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    --trials) trials=$2; shift 2 ;;
    --kinds) kinds=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --duration-s) duration=$2; shift 2 ;;
    --json) json=1; shift ;;
    --hosts) hosts=$2; shift 2 ;;
    --secure) secure=(--secure); shift ;;
    --bin) bin=$2; shift 2 ;;
    --logs) logs=$2; shift 2 ;;
    --keep-logs) keep=1; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "faults.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
  esac
done
[[ $trials =~ ^[1-9][0-9]*$ ]] || { echo "faults.sh: --trials '$trials' is not an integer >= 1" >&2; exit 2; }
[[ $seed =~ ^[0-9]+$ ]] || { echo "faults.sh: --seed '$seed' is not an integer >= 0" >&2; exit 2; }
[[ $duration =~ ^[0-9]+([.][0-9]+)?$ ]] && awk -v d="$duration" 'BEGIN { exit !(d >= 4) }' ||
  { echo "faults.sh: --duration-s '$duration' is not a number >= 4" >&2; exit 2; }
case "$hosts" in loopback|netns) ;;
  *) echo "faults.sh: --hosts '$hosts' is not loopback or netns" >&2; exit 2 ;;
esac
process_kinds="kill_farm,kill_planner,kill_tracker,kill_plant,stop_farm,stop_planner"
net_kinds="dds_blackout,can_outage"  # cut between hosts: --hosts netns only
if [[ -z $kinds ]]; then
  kinds=$process_kinds
  [[ $hosts == netns ]] && kinds+=",$net_kinds"
fi
IFS=, read -r -a kind_list <<<"$kinds"
for k in "${kind_list[@]}"; do
  case "$k" in kill_farm|kill_planner|kill_tracker|kill_plant|stop_farm|stop_planner) ;;
    dds_blackout|can_outage)
      [[ $hosts == netns ]] ||
        { echo "faults.sh: fault kind '$k' needs --hosts netns (over loopback it runs in the simulator only: mpog-sim faults)" >&2; exit 2; } ;;
    *) echo "faults.sh: unknown fault kind '$k' (${process_kinds//,/, }; with --hosts netns ${net_kinds//,/, })" >&2; exit 2 ;;
  esac
done
[[ -x "$bin/mpog-plant" ]] || { echo "faults.sh: $bin/mpog-plant not built (cmake --build build)" >&2; exit 1; }
if [[ -z "$logs" ]]; then logs=$(mktemp -d /tmp/mpog-faults.XXXXXX); fi
mkdir -p "$logs"
[[ $keep -eq 1 ]] || trap 'rm -rf "$logs"' EXIT

pairs=("mpogames yield" "mpogames mpogames" "ml ml")
restart_sec=1
results="$logs/results.jsonl"
: >"$results"
nk=${#kind_list[@]}
for ((i = 0; i < trials; ++i)); do
  kind=${kind_list[$((i % nk))]}
  round=$((i / nk))
  read -r ego other <<<"${pairs[$((round % 3))]}"
  car=$(( (round / 3) % 2 ))
  # The fault's time and length from the campaign's seed and the trial index (awk's srand).
  read -r at len <<<"$(awk -v s="$seed" -v i="$i" 'BEGIN { srand(s * 100003 + i); a = 0.5 + 2.5 * rand(); l = 0.2 + 1.8 * rand(); printf "%.3f %.3f", a, l }')"
  svc=${kind#*_}; [[ $svc == farm ]] && svc=ne_farm
  case "$kind" in
    kill_plant) fault="kill:plant:$at"; end=$at ;;
    kill_*) fault="kill:$svc:$car:$at"; end=$(awk -v a="$at" -v r="$restart_sec" 'BEGIN { print a + r }') ;;
    stop_*) fault="stop:$svc:$car:$at:$len"; end=$(awk -v a="$at" -v l="$len" 'BEGIN { print a + l }') ;;
    dds_blackout|can_outage) fault="$kind:$car:$at:$len"; end=$(awk -v a="$at" -v l="$len" 'BEGIN { print a + l }') ;;
  esac
  tl="$logs/trial-$i"
  mkdir -p "$tl"
  rc=0
  "$here/launch.sh" --bin "$bin" --ego "$ego" --other "$other" --seed $((seed * 1000 + i)) \
    --duration-s "$duration" --end-after-merged-s "$duration" --fault "$fault" \
    --restart-sec "$restart_sec" --logs "$tl" --hosts "$hosts" ${secure[@]+"${secure[@]}"} \
    >"$tl/out.json" 2>"$tl/launch.err" || rc=$?
  KIND=$kind CAR=$car AT=$at END=$end RC=$rc TL=$tl EGO=$ego OTHER=$other FAULT=$fault I=$i \
    python3 - >>"$results" <<'PY'
import csv, json, os, re
e = os.environ
tl, car, at, end, rc = e["TL"], int(e["CAR"]), float(e["AT"]), float(e["END"]), int(e["RC"])
r = {"trial": int(e["I"]), "kind": e["KIND"], "ego": e["EGO"], "other": e["OTHER"],
     "fault": e["FAULT"], "car": car, "rc": rc, "collision": None, "merged": None,
     "time_to_stop_s": None, "time_to_recover_s": None, "stale_plan_ticks": None, "dropped": None, "ok": False}
out = None
try:
    lines = open(os.path.join(tl, "out.json")).read().strip().splitlines()
    out = json.loads(lines[-1]) if lines else None
except (OSError, ValueError):
    out = None
err = open(os.path.join(tl, "launch.err")).read() if os.path.exists(os.path.join(tl, "launch.err")) else ""
# A network fault as the launcher made it (its "faults"): the cut's real start and end, the
# datagrams it dropped. Without that record the fault was not injected: the trial failed.
net = e["KIND"] in ("dds_blackout", "can_outage")
injected = None
if net and out is not None:
    injected = next((f for f in out.get("faults") or [] if f.get("kind") == e["KIND"]), None)
    if injected is not None and injected.get("end_s") is not None:
        at, end = float(injected["start_s"]), float(injected["end_s"])
        r["dropped"] = (injected.get("dropped_in") or 0) + (injected.get("dropped_out") or 0)
# The faulted car's speed from the plant's trace: its stop after the fault, its driving on after
# the later of the fault's end and the stop.
stop = drive = None
try:
    with open(os.path.join(tl, "plant_trace.csv")) as f:
        for row in csv.DictReader(f):
            try:  # the plant's last line can be cut short (kill_plant)
                if int(row["car_id"]) != car: continue
                t, v = float(row["t_s"]), float(row["speed_mps"])
            except (TypeError, ValueError):
                continue
            if t < at: continue
            if stop is None and v < 0.05: stop = t
            if stop is not None and drive is None and t >= max(end, stop) and v > 0.5: drive = t
except OSError:
    pass
if stop is not None:
    r["time_to_stop_s"] = round(stop - at, 3)
    if drive is not None: r["time_to_recover_s"] = round(drive - max(end, stop), 3)
elif out is not None and e["KIND"] != "kill_plant":
    r["time_to_recover_s"] = 0.0  # it never stopped
# The first collision as the plant saw it ("t=T s event collision: ..."; the trace's clock, as the
# fault's time): one before the fault is not the fault's, and is counted apart (as mpog-sim
# faults does).
r["first_collision_s"] = None
try:
    for line in open(os.path.join(tl, "plant.log"), errors="replace"):
        m = re.search(r"t=([0-9.]+) s event collision:", line)
        if m:
            r["first_collision_s"] = float(m.group(1))
            break
except OSError:
    pass
r["collision_before_fault"] = False
if out is not None:
    r["collision"] = bool(out.get("collision"))
    r["collision_before_fault"] = (r["collision"] and r["first_collision_s"] is not None
                                   and r["first_collision_s"] < at)
    passed = [c.get("passed_merge_s") for c in out.get("cars", [])]
    r["merged"] = len(passed) == 2 and all(p is not None and p >= 0 for p in passed)
    cars = out.get("cars", [])
    if len(cars) > car: r["stale_plan_ticks"] = cars[car].get("stale_plan_ticks")
    r["incidents"] = out.get("incidents", [])
if e["KIND"] == "kill_plant":
    # The run ends by design: the launcher must return non-zero and say why.
    r["ok"] = (rc != 0 and "the plant exited" in err
               and not (r["collision"] and not r["collision_before_fault"]))
else:
    r["ok"] = (rc == 0 and out is not None and r["collision"] is not None
               and not (r["collision"] and not r["collision_before_fault"]))
    if net:
        r["ok"] = r["ok"] and injected is not None and (r["dropped"] or 0) > 0
print(json.dumps(r))
PY
  [[ $json -eq 1 ]] || tail -n 1 "$results" | python3 -c "
import json, sys; r = json.loads(sys.stdin.read())
print(f\"trial {r['trial']:3d} {r['kind']:12s} {r['ego']}-{r['other']} car {r['car']} {r['fault']}: \"
      f\"{'COLLISION' if r['collision'] else 'merged' if r['merged'] else 'stopped'}\"
      f\"{'' if r['ok'] else ' (FAILED: rc ' + str(r['rc']) + ')'}\")" >&2
done

RESULTS=$results JSON=$json SEED=$seed DURATION=$duration HOSTS=$hosts SECURE=${#secure[@]} python3 - <<'PY'
import json, math, os, sys
rows = [json.loads(l) for l in open(os.environ["RESULTS"]) if l.strip()]
def pct(xs, q):
    xs = sorted(x for x in xs if x is not None)
    if not xs: return None
    return xs[min(len(xs) - 1, max(0, math.ceil(q * len(xs)) - 1))]
kinds = []
for k in dict.fromkeys(r["kind"] for r in rows):
    rs = [r for r in rows if r["kind"] == k]
    stopped = [r for r in rs if r["time_to_stop_s"] is not None]
    kinds.append({
        "kind": k, "trials": len(rs),
        "collisions": sum(1 for r in rs if r["collision"] and not r.get("collision_before_fault")),
        "collisions_before_fault": sum(1 for r in rs if r.get("collision_before_fault")),
        "recovered": sum(1 for r in rs if r["collision"] is False and r["merged"]),
        "safe_stops": sum(1 for r in rs if not r["collision"] and not r["merged"]),
        "failed": sum(1 for r in rs if not r["ok"]),
        "stopped": len(stopped),
        "time_to_stop_s": {"p50": pct([r["time_to_stop_s"] for r in stopped], 0.5),
                           "p99": pct([r["time_to_stop_s"] for r in stopped], 0.99)},
        "time_to_recover_s": {"p50": pct([r["time_to_recover_s"] for r in stopped], 0.5),
                              "p99": pct([r["time_to_recover_s"] for r in stopped], 0.99)},
        "stale_plan_ticks": sum(r["stale_plan_ticks"] or 0 for r in rs),
        "datagrams_dropped": (sum(r.get("dropped") or 0 for r in rs)
                              if k in ("dds_blackout", "can_outage") else None),
    })
collisions = sum(k["collisions"] for k in kinds)
failed = sum(k["failed"] for k in kinds)
summary = {"trials": len(rows), "seed": int(os.environ["SEED"]), "hosts": os.environ["HOSTS"],
           "secure": os.environ["SECURE"] != "0",
           "duration_s": float(os.environ["DURATION"]), "collisions": collisions,
           "failed": failed, "kinds": kinds,
           "collided": [r for r in rows if r["collision"]],
           "failures": [r for r in rows if not r["ok"]]}
if os.environ["JSON"] == "1":
    print(json.dumps(summary))
else:
    f = lambda x: "-" if x is None else f"{x:.2f}"
    print(f"{len(rows)} trials, seed {summary['seed']}, {summary['duration_s']} s runs, hosts "
          f"{summary['hosts']}{', secure' if summary['secure'] else ''}\n")
    print(f"{'fault':13s} {'trials':>6s} {'collisions':>10s} {'before':>6s} {'recovered':>9s} {'safe stops':>10s}"
          f" {'failed':>6s} {'stop p50/p99 s':>15s} {'drive on p50/p99':>17s} {'stale ticks':>11s}")
    for k in kinds:
        print(f"{k['kind']:13s} {k['trials']:6d} {k['collisions']:10d} {k['collisions_before_fault']:6d} {k['recovered']:9d}"
              f" {k['safe_stops']:10d} {k['failed']:6d}"
              f" {f(k['time_to_stop_s']['p50']):>7s}/{f(k['time_to_stop_s']['p99']):<7s}"
              f" {f(k['time_to_recover_s']['p50']):>8s}/{f(k['time_to_recover_s']['p99']):<8s}"
              f" {k['stale_plan_ticks']:11d}")
sys.exit(0 if collisions == 0 and failed == 0 else 1)
PY
