#!/usr/bin/env bash
# Compares the solutions of two builds of the game core on the benchmarks' problems:
# bench/solution_delta.sh OLD NEW [--tol T] [--jobs J] [--keep DIR]. OLD and NEW are each a tree of
# this repository (a checkout or worktree: bench/solution_dump.cc, this script's copy, is built
# against it with its own CMake flags and mpog_merge, in TREE/build-solution-delta) or a built
# solution-delta-dump. OLD writes the nominals of its cold solves; both builds then dump every
# problem (bench/solution_dump.cc), the game pass alone around those same nominals included, and
# the table gives per problem the iterations old / new and the largest |new - old| of each
# quantity, absolute and relative to the largest |old| of that quantity.
# Exit 0 when every status and iteration count matches and every relative delta is <= T (default
# 1e-6, the oracle tests' tolerance: tests/unit/lq_game_test.cc kOracleTol), 1 otherwise, 2 on a
# usage or build error.
set -euo pipefail

usage() {
  sed -n '2,12p' "$0" | sed 's/^# \{0,1\}//' >&2
  exit 2
}

[[ $# -ge 2 ]] || usage
old=$1
new=$2
shift 2
tol=1e-6
jobs=1
keep=''
while [[ $# -gt 0 ]]; do
  case $1 in
    --tol) tol=${2:?--tol needs a value}; shift 2 ;;
    --jobs) jobs=${2:?--jobs needs a value}; shift 2 ;;
    --keep) keep=${2:?--keep needs a directory}; shift 2 ;;
    -h|--help) usage ;;
    *) echo "solution_delta.sh: unknown option '$1'" >&2; usage ;;
  esac
done
here=$(cd "$(dirname "$0")" && pwd)

# The dump built against TREE, printed as a path.
build_dump() {
  local tree build
  tree=$(cd "$1" && pwd)
  build=$tree/build-solution-delta
  {
    cmake -S "$tree" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=Release -DMPOG_BUILD_TESTS=OFF \
      -DMPOG_BUILD_BENCHMARKS=OFF -DCMAKE_PROJECT_INCLUDE="$here/solution_dump.cmake" \
      -DMPOG_SOLUTION_DUMP_SOURCE="$here/solution_dump.cc" \
      && cmake --build "$build" -j "$jobs" --target solution-delta-dump
  } >&2 || { echo "solution_delta.sh: building the dump against $tree failed" >&2; exit 2; }
  echo "$build/bin/solution-delta-dump"
}

bins=()
for arg in "$old" "$new"; do
  if [[ -d $arg ]]; then
    bins+=("$(build_dump "$arg")")
  elif [[ -x $arg ]]; then
    bins+=("$arg")
  else
    echo "solution_delta.sh: '$arg' is neither a tree nor an executable" >&2
    exit 2
  fi
done

if [[ -n $keep ]]; then
  mkdir -p "$keep"
  out=$keep
else
  out=$(mktemp -d)
  trap 'rm -rf "$out"' EXIT
fi
"${bins[0]}" --write-nominal "$out/nominal.txt" > /dev/null
"${bins[0]}" --nominal "$out/nominal.txt" > "$out/old.json"
"${bins[1]}" --nominal "$out/nominal.txt" > "$out/new.json"

python3 - "$out/old.json" "$out/new.json" "$tol" "$old" "$new" << 'PY'
import json, math, sys

old_path, new_path, old_name, new_name = sys.argv[1], sys.argv[2], sys.argv[4], sys.argv[5]
tol = float(sys.argv[3])
with open(old_path) as f:
    old = {p["name"]: p for p in json.load(f)["problems"]}
with open(new_path) as f:
    new = {p["name"]: p for p in json.load(f)["problems"]}

def flat(v):
    if isinstance(v, list):
        for e in v:
            yield from flat(e)
    else:
        yield v

def delta(a, b):
    """(max |b - a|, that / max |a|); inf where the shapes or the non-finite entries differ."""
    fa, fb = list(flat(a)), list(flat(b))
    if len(fa) != len(fb):
        return math.inf, math.inf
    d, scale = 0.0, 0.0
    for x, y in zip(fa, fb):
        if x is None or y is None:
            if x is not y:
                return math.inf, math.inf
            continue
        d = max(d, abs(y - x))
        scale = max(scale, abs(x))
    return d, (d / scale if scale > 0 else (0.0 if d == 0 else math.inf))

keys = ["u", "x", "K", "P", "alpha", "covariance", "Z", "zeta", "c"]
columns = ["u", "K", "P", "alpha", "covariance", "V"]
print(f"old: {old_name}\nnew: {new_name}")
print("max |new - old| per quantity, absolute (relative to the largest |old| of it); K: the iLQR's "
      "gains, P, alpha, covariance: the game's policies, V: its values Z, zeta, c together (the "
      "largest relative of the three; each on the second line, with x and the cost)")
head = f"{'problem':28s} {'status':>12s} {'it old/new':>10s}"
for k in columns:
    head += f" {k:>18s}"
print(head)
ok = True
worst = {}
def cell(p):
    return f"{p[0]:9.2g} ({p[1]:6.1g})"
for name, o in old.items():
    n = new.get(name)
    if n is None:
        print(f"{name:28s} missing in new")
        ok = False
        continue
    d = {k: delta(o[k], n[k]) for k in keys if k in o and k in n}
    d["V"] = (max(d[k][0] for k in ("Z", "zeta", "c")), max(d[k][1] for k in ("Z", "zeta", "c")))
    status_same = o.get("status") == n.get("status") and o["lq_status"] == n["lq_status"]
    counts = ("iterations", "backward_passes", "forward_passes")
    it_same = all(o.get(k) == n.get(k) for k in counts)
    status = (o["status"] if "status" in o else "-") + "/" + o["lq_status"]
    its = f"{o['iterations']}/{n['iterations']}" if "iterations" in o else "-"
    row = f"{name:28s} {status if status_same else 'DIFFERS':>12s} {its:>10s}"
    for k in columns:
        if k in d:
            row += " " + cell(d[k])
            worst[k] = tuple(max(a, b) for a, b in zip(worst.get(k, (0.0, 0.0)), d[k]))
        else:
            row += f" {'-':>18s}"
    if not it_same:
        row += "  passes differ: " + ", ".join(f"{k} {o.get(k)}/{n.get(k)}" for k in counts)
    print(row)
    line = f"{'':28s} x {cell(d['x'])}, Z {cell(d['Z'])}, zeta {cell(d['zeta'])}, c {cell(d['c'])}"
    if "cost" in o:
        dc = abs(n["cost"] - o["cost"])
        line += f", cost {o['cost']:.17g} |delta| {dc:.2g} ({dc / abs(o['cost']):.1g})"
    print(line)
    ok = ok and status_same and it_same and all(r <= tol for _, r in d.values())
print("largest over the problems, absolute (relative): "
      + ", ".join(f"{k} {v[0]:.2g} ({v[1]:.1g})" for k, v in worst.items()))
print(f"{'within' if ok else 'NOT within'} {tol:g} (relative), statuses and iterations "
      f"{'matching' if ok else 'or some mismatch'}")
sys.exit(0 if ok else 1)
PY
