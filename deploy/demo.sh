#!/usr/bin/env bash
# The main job: install what is missing, build, and run the game core's demonstrations —
# the paper's toy example (Section III) and the two local Nash equilibria of the merge.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

./deploy/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release

echo
echo "== The paper's toy example (Section III): NE, exact MaxEnt, LQ and MPOGames policies =="
./build/bin/mpog-toy
echo
echo "== The merge: both local Nash equilibria (ego first / other first) =="
./build/bin/mpog-sim modes
