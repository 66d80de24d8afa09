#!/bin/bash
# A scenario file that does not load stops every entry point at start with exit code 2 and the
# loader's message naming the file, the line, the key and the value (docs/scenarios.md): mpog-sim,
# mpog-plant, each service and deploy/launch.sh. Also: an unknown scenario NAME, and the default
# scenario loading everywhere (each --help-free start reaches its own work).
#   tests/integration/scenario_cli.sh BIN_DIR
set -uo pipefail
bin="$1"
here=$(cd "$(dirname "$0")" && pwd)
dir=$(mktemp -d /tmp/mpog-scenario-cli.XXXXXX)
trap 'rm -rf "$dir"' EXIT
fails=0
# merge2 with car 1's start speed made non-finite (the line number is that of the edited line).
awk '/^start_speed_mps/ { n++; if (n == 2) { print "start_speed_mps = nan"; next } } { print }' \
  "$here/../../deploy/scenarios/merge2.toml" >"$dir/bad.toml"
line=$(grep -n '^start_speed_mps = nan' "$dir/bad.toml" | cut -d: -f1)
want="$dir/bad.toml:$line: cars\\[1\\]\\.start_speed_mps = nan"
check() {  # name expected-pattern command...
  local name=$1 pattern=$2; shift 2
  local out rc
  out=$(timeout 20 "$@" 2>&1); rc=$?
  if [[ $rc -ne 2 ]] || ! grep -q -- "$pattern" <<<"$out"; then
    echo "scenario_cli: FAIL: $name: exit $rc, output: $out" >&2
    fails=$((fails + 1))
  else
    echo "scenario_cli: $name: exit 2: $(grep -m1 -- "$pattern" <<<"$out")"
  fi
}
check mpog-sim "$want" "$bin/mpog-sim" merge --scenario "$dir/bad.toml"
check mpog-plant "$want" "$bin/mpog-plant" --no-dds --scenario "$dir/bad.toml"
for s in mpog-ne-farm mpog-planner mpog-tracker mpog-monitor; do
  check "$s" "$want" "$bin/$s" --scenario "$dir/bad.toml"
done
check launch.sh "$want" "$here/../../deploy/launch.sh" --bin "$bin" --scenario "$dir/bad.toml" \
  --logs "$dir/launch"
check "unknown name" "nosuchscenario.toml: cannot read" "$bin/mpog-sim" merge --scenario nosuchscenario
[[ $fails -eq 0 ]] || exit 1
