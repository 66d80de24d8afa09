#!/usr/bin/env bash
# Every test: install what is missing, build the Release preset and run its test suite, then the
# AddressSanitizer + UndefinedBehaviorSanitizer preset and run it again. Ends with the wall time of
# each phase and, when ccache is in use, this run's compiler-cache hits.
#   deploy/test.sh           both presets
#   deploy/test.sh --quick   the Release preset only
# Long tests (soak, campaigns) run at their smoke size here; README "Tests" lists the full sizes.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

quick=0
for arg in "$@"; do
  case "$arg" in
    --quick) quick=1 ;;
    *) echo "test.sh: unknown option '$arg' (use --quick)" >&2; exit 2 ;;
  esac
done

phases=()
summary() {
  echo "== test.sh: wall time per phase =="
  printf '%s\n' "${phases[@]}"
  printf '%-22s %5d s\n' "total" "$SECONDS"
  if [ -n "${hits0:-}" ] && command -v ccache >/dev/null 2>&1; then
    read -r hits1 misses1 < <(ccache_counts)
    echo "ccache: $((hits1 - hits0)) hits, $((misses1 - misses0)) misses in this run"
  fi
}
phase() {  # name, command...: runs it, records its wall time; a failure ends the script with its code
  local name=$1; shift
  local t0=$SECONDS rc=0
  "$@" || rc=$?
  phases+=("$(printf '%-22s %5d s' "$name" $((SECONDS - t0)))")
  if [ "$rc" -ne 0 ]; then
    summary
    echo "test.sh: FAILED: $name (exit $rc)" >&2
    exit "$rc"
  fi
}
ccache_counts() {  # hits misses (this machine's totals; the difference is this run's)
  ccache --print-stats 2>/dev/null | awk -F'\t' '
    $1 == "direct_cache_hit" || $1 == "preprocessed_cache_hit" { h += $2 }
    $1 == "cache_miss" { m += $2 }
    END { print h + 0, m + 0 }'
}

phase "dependencies" ./deploy/install-deps.sh
jobs="$(nproc)"
if command -v ccache >/dev/null 2>&1; then
  read -r hits0 misses0 < <(ccache_counts)
else
  echo "test.sh: ccache is not installed: building without a compiler cache"
fi

echo "== Release build and tests =="
phase "release configure" cmake --preset release >/dev/null
phase "release build" cmake --build --preset release -j "$jobs"
phase "release tests" ctest --preset release -j "$jobs"

if [ "$quick" -eq 0 ]; then
  echo "== AddressSanitizer + UndefinedBehaviorSanitizer build and tests =="
  phase "sanitizer configure" cmake --preset asan >/dev/null
  phase "sanitizer build" cmake --build --preset asan -j "$jobs"
  phase "sanitizer tests" ctest --preset asan -j "$jobs"
fi

summary
