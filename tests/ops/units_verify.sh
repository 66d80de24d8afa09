#!/usr/bin/env bash
# The systemd units as deployed: cmake --install into a temporary prefix, deploy/install-units.sh
# into a temporary root with that prefix, then systemd-analyze verify on every unit (the templates
# as instance 0). systemd-analyze exits 0 on many mistakes when systemd is not PID 1 (unknown keys,
# bad values), so ANY line of output fails the test. A unit with a planted unknown key checks that
# such a line does appear. Also: ExecStart points into the prefix, the env example is installed
# next to the configs. (The whole install layout, and a service started from it: ops_install.)
#   tests/ops/units_verify.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1
src=$2
command -v systemd-analyze >/dev/null || { echo "FAIL: systemd-analyze not installed (deploy/install-deps.sh)" >&2; exit 1; }
tmp=$(mktemp -d /tmp/mpog-units-test.XXXXXX)
trap 'rm -rf "$tmp"' EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }

cmake --install "$build" --prefix "$tmp/prefix" >"$tmp/install.log" 2>&1 || fail "cmake --install: $(cat "$tmp/install.log")"
for f in bin/mpog-ne-farm bin/mpog-planner bin/mpog-tracker bin/mpog-plant bin/mpog-monitor \
         etc/mpog/tracker.conf etc/mpog/car.env.example share/mpog/mpog_qos.xml \
         share/mpog/systemd/mpog-car@.target share/mpog/systemd/mpog-tracker@.service; do
  [[ -e "$tmp/prefix/$f" ]] || fail "cmake --install did not install $f"
done
# An installed executable finds the installed scenarios (not the source tree's).
env -u MPOG_SCENARIO_DIR "$tmp/prefix/bin/mpog-sim" scenario merge2 >"$tmp/scenario.txt" 2>&1 ||
  fail "the installed mpog-sim cannot load merge2: $(cat "$tmp/scenario.txt")"
grep -q "($tmp/prefix/bin/../share/mpog/scenarios/merge2.toml)" "$tmp/scenario.txt" ||
  fail "the installed mpog-sim did not read the installed merge2: $(head -1 "$tmp/scenario.txt")"
"$src/deploy/install-units.sh" --prefix "$tmp/prefix" --root "$tmp/root" >"$tmp/units.log" 2>&1 \
  || fail "install-units.sh: $(cat "$tmp/units.log")"
dir="$tmp/root/etc/systemd/system"
grep -q "^ExecStart=$tmp/prefix/bin/mpog-tracker --config $tmp/prefix/etc/mpog/tracker.conf " \
  "$dir/mpog-tracker@.service" || fail "ExecStart not for the prefix: $(grep ExecStart "$dir/mpog-tracker@.service")"
! grep -q /opt/mpog/ "$dir"/*.service || fail "a /opt/mpog path is left: $(grep -n /opt/mpog/ "$dir"/*.service)"

verify() {  # unit file path: prints systemd-analyze's output, returns 1 on any output or failure
  local out rc=0
  out=$(systemd-analyze verify --man=no "$1" 2>&1) || rc=$?
  if [[ $rc -ne 0 || -n "$out" ]]; then printf '%s (exit %d)\n%s\n' "$(basename "$1")" "$rc" "$out"; return 1; fi
}
n=0
for u in mpog-ne-farm@0.service mpog-planner@0.service mpog-tracker@0.service \
         mpog-plant@0.service mpog-car@0.target mpog-car@1.target mpog-tracker@1.service; do
  verify "$dir/$u" || fail "systemd-analyze verify $u is not silent"
  n=$((n + 1))
done
# The check itself: a planted mistake must print something.
mkdir -p "$tmp/bad"
sed 's/^RestartSec=1/RestartSec=1\nRestartSecs=1/' "$dir/mpog-tracker@.service" >"$tmp/bad/mpog-tracker@.service"
cp "$dir/mpog-car@.target" "$tmp/bad/"
if verify "$tmp/bad/mpog-tracker@0.service" >"$tmp/bad.out"; then
  fail "a unit with an unknown key verified silently: the test cannot see mistakes"
fi
grep -q "Unknown key 'RestartSecs'" "$tmp/bad.out" || fail "planted mistake: $(cat "$tmp/bad.out")"
echo "units_verify: ok ($n units silent under systemd-analyze verify)"
