#!/usr/bin/env bash
# The systemd units as deployed: cmake --install into a temporary prefix, deploy/install-units.sh
# into a temporary root with that prefix, then systemd-analyze verify on every unit (the templates
# as instance 0). systemd-analyze exits 0 on many mistakes when systemd is not PID 1 (unknown keys,
# bad values), so ANY line of output fails the test. A unit with a planted unknown key checks that
# such a line does appear. Also: ExecStart points into the prefix, the env example is installed
# next to the configs. Then the hardening (docs/operations.md, "Hardening"): the directives in every
# service unit, the mpog user install-units.sh creates, each unit's systemd-analyze security
# --offline exposure no worse than its measured score + 0.2 (a unit stripped of its hardening must
# fail that), and each unit's ExecStart with a bad config in the env file exits with the code of
# RestartPreventExitStatus= (kExitUsage), naming the bad value. (The whole install layout, and a
# service started from it: ops_install.)
#   tests/ops/units_verify.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$1
src=$2
[[ -n ${MPOG_DDS_DOMAIN:-} ]] || exec "$build/bin/mpog-monitor" claim-domain -- bash "$0" "$@"  # a DDS domain of its own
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

# Hardening (docs/operations.md, "Hardening"). The exit code a bad config gives (cli/exit_codes.h,
# kExitUsage) is the one the units do not restart on.
usage_code=$(sed -n 's/^inline constexpr int kExitUsage = \([0-9]*\);$/\1/p' "$src/cli/exit_codes.h")
[[ $usage_code =~ ^[0-9]+$ ]] || fail "no kExitUsage in cli/exit_codes.h"
has() { grep -qx -e "$2" "$dir/$1" || fail "$1 lacks '$2'"; }
for u in mpog-ne-farm@.service mpog-planner@.service mpog-tracker@.service mpog-plant@.service; do
  for line in User=mpog Group=mpog NoNewPrivileges=yes ProtectSystem=strict PrivateTmp=yes \
              PrivateDevices=yes MemoryDenyWriteExecute=yes SystemCallFilter=@system-service \
              "RestrictAddressFamilies=AF_UNIX AF_INET AF_INET6 AF_NETLINK AF_CAN" \
              "RestartPreventExitStatus=$usage_code" Restart=on-failure; do
    has "$u" "$line"
  done
  [[ $(grep -c '^RestartPreventExitStatus=' "$dir/$u") -eq 1 ]] || fail "$u: more than one RestartPreventExitStatus="
done
for u in mpog-ne-farm@.service mpog-planner@.service mpog-tracker@.service; do
  has "$u" CapabilityBoundingSet=CAP_SYS_NICE
  has "$u" AmbientCapabilities=CAP_SYS_NICE
  ! grep -q '^RestrictRealtime=' "$dir/$u" || fail "$u sets RestrictRealtime= (its loop thread needs SCHED_FIFO)"
done
has mpog-plant@.service CapabilityBoundingSet=
has mpog-plant@.service RestrictRealtime=yes

# The user the units run as: install-units.sh made it in the root, from lib/sysusers.d/mpog.conf.
[[ -f "$tmp/prefix/lib/sysusers.d/mpog.conf" ]] || fail "cmake --install did not install lib/sysusers.d/mpog.conf"
grep -Eq '^mpog:x:[0-9]+:[0-9]+:[^:]*:/:/usr/sbin/nologin$' "$tmp/root/etc/passwd" ||
  fail "install-units.sh created no system user mpog: $(cat "$tmp/root/etc/passwd" 2>&1)"
"$src/deploy/install-units.sh" --prefix "$tmp/prefix" --root "$tmp/root" >"$tmp/units2.log" 2>&1 ||
  fail "install-units.sh a second time: $(cat "$tmp/units2.log")"
[[ $(grep -c '^mpog:' "$tmp/root/etc/passwd") -eq 1 ]] || fail "a second install-units.sh added another mpog user"

# systemd-analyze security --offline=true: each unit's exposure (0 safest .. 10) no worse than its
# measured score plus 0.2 (docs/operations.md, "Hardening": the scores table).
declare -A max_exposure=([mpog-ne-farm@.service]=2.0 [mpog-planner@.service]=2.0
                         [mpog-tracker@.service]=2.0 [mpog-plant@.service]=1.7)
exposure() {  # unit file: prints its overall exposure level
  systemd-analyze security --offline=true --no-pager "$1" 2>&1 |
    sed -n 's/^→ Overall exposure level for [^:]*: \([0-9.]*\) .*/\1/p'
}
scores=""
for u in "${!max_exposure[@]}"; do
  e=$(exposure "$dir/$u")
  [[ $e =~ ^[0-9]+\.[0-9]$ ]] || fail "systemd-analyze security $u gave no exposure level: $(systemd-analyze security --offline=true "$dir/$u" 2>&1 | tail -3)"
  awk -v e="$e" -v m="${max_exposure[$u]}" 'BEGIN { exit !(e <= m) }' ||
    fail "$u: exposure $e, worse than ${max_exposure[$u]} (a hardening line lost?)"
  scores+=" $u $e"
done
# The check itself: the tracker without its hardening block scores worse than its limit.
sed '/^User=mpog$/,/^RestartPreventExitStatus=/d' "$dir/mpog-tracker@.service" >"$tmp/bad/mpog-tracker@.service"
e=$(exposure "$tmp/bad/mpog-tracker@.service")
awk -v e="$e" -v m="${max_exposure[mpog-tracker@.service]}" 'BEGIN { exit !(e > m) }' ||
  fail "the tracker without its hardening scored $e, within its limit: the check cannot fail"

# RestartPreventExitStatus= against what the services do: each unit's ExecStart (as systemd
# expands it, tests/ops/unit_lib.sh) with a bad config in the car's env file exits with it.
# shellcheck source=tests/ops/unit_lib.sh
source "$src/tests/ops/unit_lib.sh"
domain=$MPOG_DDS_DOMAIN
bad_env="$tmp/bad.env"
for bad in "MPOG_SCENARIO=no-such-scenario" "MPOG_ARGS=--no-such-key 1" "MPOG_PLANT_ARGS=--no-such-option" \
           "MPOG_RT_PRIORITY=100"; do
  printf 'MPOG_DDS_DOMAIN=%s\n%s\n' "$domain" "$bad" >"$bad_env"
  for u in mpog-ne-farm@.service mpog-planner@.service mpog-tracker@.service mpog-plant@.service; do
    case "$bad" in
      MPOG_PLANT_ARGS=*) [[ $u == mpog-plant@.service ]] || continue ;;
      MPOG_ARGS=* | MPOG_RT_PRIORITY=*) [[ $u != mpog-plant@.service ]] || continue ;;
    esac
    unit_command "$dir/$u" "$bad_env" 0
    rc=0
    (cd / && env "${envs[@]}" timeout 30 "${cmd[@]}" >"$tmp/bad-run.log" 2>&1) || rc=$?
    [[ $rc -eq $usage_code ]] ||
      fail "$u with '$bad' exited $rc, not RestartPreventExitStatus=$usage_code: $(tail -3 "$tmp/bad-run.log")"
    value=${bad#*=}
    grep -qF -e "${value%% *}" "$tmp/bad-run.log" ||
      fail "$u with '$bad': the message does not name '${value%% *}': $(tail -3 "$tmp/bad-run.log")"
  done
done
echo "units_verify: ok ($n units silent under systemd-analyze verify; exposure:$scores; a bad config exits $usage_code = RestartPreventExitStatus)"
