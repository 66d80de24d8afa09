#!/usr/bin/env bash
# Compares two builds of a Google Benchmark binary in one run: bench/compare.sh OLD_BIN NEW_BIN
# [--filter REGEX] [--rounds K] [--cpu C] [--min-time S] [--time real|cpu]. Each round runs both
# binaries pinned to CPU C (taskset), alternating which goes first, with the same filter; the table
# gives each benchmark's median time over the rounds for each binary and the ratio old / new (> 1:
# the new one is faster). --time cpu takes the CPU time instead of the real time (default): on a
# shared machine it leaves out the time the pinned process waited while another ran on its CPU. Absolute times do not carry between machines; the ratios of one run do.
# Exit 0 on success, 2 on a usage error.
set -euo pipefail

usage() {
  sed -n '2,9p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

[[ $# -ge 2 ]] || usage
old=$1
new=$2
shift 2
# Default: everything but mpog-bench's BM_Kernel_* (the roofline's kernels measure the machine,
# not the solver).
filter='-BM_Kernel'
rounds=5
cpu=0
min_time=''
clock=real
while [[ $# -gt 0 ]]; do
  case $1 in
    --filter) filter=${2:?--filter needs a value}; shift 2 ;;
    --rounds) rounds=${2:?--rounds needs a value}; shift 2 ;;
    --cpu) cpu=${2:?--cpu needs a value}; shift 2 ;;
    --min-time) min_time=${2:?--min-time needs a value}; shift 2 ;;
    --time) clock=${2:?--time needs a value}; shift 2 ;;
    -h|--help) usage ;;
    *) echo "compare.sh: unknown option '$1'" >&2; usage ;;
  esac
done
for b in "$old" "$new"; do
  [[ -x $b ]] || { echo "compare.sh: '$b' is not an executable" >&2; exit 2; }
done
[[ $rounds =~ ^[1-9][0-9]*$ ]] || { echo "compare.sh: --rounds must be >= 1, got '$rounds'" >&2; exit 2; }
[[ $clock == real || $clock == cpu ]] || { echo "compare.sh: --time must be real or cpu, got '$clock'" >&2; exit 2; }
[[ $cpu =~ ^[0-9]+$ ]] || { echo "compare.sh: --cpu must be a CPU number, got '$cpu'" >&2; exit 2; }
pin=()
if command -v taskset > /dev/null; then pin=(taskset -c "$cpu"); fi

out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
extra=()
[[ -n $min_time ]] && extra+=("--benchmark_min_time=$min_time")
for ((r = 0; r < rounds; ++r)); do
  if ((r % 2 == 0)); then order=(old new); else order=(new old); fi
  for which in "${order[@]}"; do
    bin=$old
    [[ $which == new ]] && bin=$new
    "${pin[@]}" "$bin" --benchmark_filter="$filter" --benchmark_format=json "${extra[@]}" \
      > "$out/$which.$r.json" 2> /dev/null
  done
done

python3 - "$out" "$rounds" "$old" "$new" "$clock" << 'PY'
import json, statistics, sys
out, rounds, old, new, clock = sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5]
times = {"old": {}, "new": {}}
order = []
for which in ("old", "new"):
    for r in range(rounds):
        with open(f"{out}/{which}.{r}.json") as f:
            data = json.load(f)
        for b in data["benchmarks"]:
            if b.get("run_type", "iteration") != "iteration":
                continue
            name = b["name"]
            scale = {"ns": 1e-3, "us": 1.0, "ms": 1e3, "s": 1e6}[b.get("time_unit", "ns")]
            times[which].setdefault(name, []).append(b[f"{clock}_time"] * scale)
            if name not in order:
                order.append(name)
print(f"old: {old}\nnew: {new}\n{rounds} rounds, medians of {clock} time (us)")
print(f"{'benchmark':60s} {'old':>12s} {'new':>12s} {'old/new':>8s}")
for name in order:
    o, n = times["old"].get(name), times["new"].get(name)
    if not o or not n:
        print(f"{name:60s} {'-' if not o else statistics.median(o):>12} {'-' if not n else statistics.median(n):>12}")
        continue
    mo, mn = statistics.median(o), statistics.median(n)
    print(f"{name:60s} {mo:12.1f} {mn:12.1f} {mo / mn:8.2f}")
PY
