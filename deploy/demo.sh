#!/usr/bin/env bash
# The main job: install what is missing, build, and run one merge through the real-time stack —
# mpog-plant (both cars and their VESCs on a udp CAN bus) and per car mpog-ne-farm, mpog-planner
# and mpog-tracker as separate processes over Fast DDS (deploy/launch.sh, docs/stack.md): car 0
# plays mpogames, car 1 yield. Prints the outcome JSON (mpog-sim merge --json's fields first).
#   deploy/demo.sh [launch.sh options]     e.g. --ego mpogames --other mpogames
#   deploy/demo.sh --game-core             also the toy example and the merge's two modes
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$root"

core=0
args=()
for arg in "$@"; do
  case "$arg" in
    --game-core) core=1 ;;
    *) args+=("$arg") ;;
  esac
done

./deploy/install-deps.sh
cmake --preset release >/dev/null
cmake --build --preset release

if [ "$core" -eq 1 ]; then
  echo
  echo "== The paper's toy example (Section III): NE, exact MaxEnt, LQ and MPOGames policies =="
  ./build/bin/mpog-toy
  echo
  echo "== The merge: both local Nash equilibria (ego first / other first) =="
  ./build/bin/mpog-sim modes
fi
echo
# Defaults mpogames (car 0) vs yield (car 1) on the udp CAN bus; later options override them.
launch=(./deploy/launch.sh --ego mpogames --other yield "${args[@]}")
echo "== One merge through the stack (DDS on loopback): ${launch[*]} =="
"${launch[@]}"
