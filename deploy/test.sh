#!/usr/bin/env bash
# Every test: install what is missing, build the Release preset and run its test suite, then the
# AddressSanitizer + UndefinedBehaviorSanitizer preset and run it again.
#   deploy/test.sh           both presets
#   deploy/test.sh --quick   the Release preset only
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

./deploy/install-deps.sh
jobs="$(nproc)"

echo "== Release build and tests =="
cmake --preset release >/dev/null
cmake --build --preset release -j "$jobs"
ctest --preset release -j "$jobs"

if [ "$quick" -eq 0 ]; then
  echo "== AddressSanitizer + UndefinedBehaviorSanitizer build and tests =="
  cmake --preset asan >/dev/null
  cmake --build --preset asan -j "$jobs"
  ctest --preset asan -j "$jobs"
fi
