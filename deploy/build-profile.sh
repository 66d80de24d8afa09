#!/usr/bin/env bash
# Where a build's time went: the N slowest compile units of a build tree (from ninja's log of its
# last build) and the N slowest tests (from ctest's cost data, the mean of the runs it recorded).
#   deploy/build-profile.sh [BUILD_DIR] [N]      (default build/ and 10)
set -euo pipefail
dir=${1:-build}
n=${2:-10}
[[ -f $dir/.ninja_log ]] || { echo "build-profile.sh: no $dir/.ninja_log (build with the Ninja presets first)" >&2; exit 2; }
echo "== $dir: the $n slowest compile units (s) =="
# ninja log v5: start_ms end_ms mtime target hash; the last entry of a target is its last build.
awk -F'\t' 'NR > 1 && $4 ~ /\.o$/ { t[$4] = ($2 - $1) / 1000 } END { for (k in t) printf "%7.1f  %s\n", t[k], k }' \
  "$dir/.ninja_log" | sort -rn | head -n "$n"
awk -F'\t' 'NR > 1 && $4 ~ /\.o$/ { t[$4] = ($2 - $1) / 1000 } END { for (k in t) { s += t[k]; c++ } printf "%7.1f  all %d units (CPU time summed)\n", s, c }' \
  "$dir/.ninja_log"
cost="$dir/Testing/Temporary/CTestCostData.txt"
if [[ -f $cost ]]; then
  echo "== $dir: the $n slowest tests (s, mean over recorded runs) =="
  awk '/^---/ { exit } NF == 3 { printf "%7.1f  %s\n", $3, $1 }' "$cost" | sort -rn | head -n "$n"
fi
