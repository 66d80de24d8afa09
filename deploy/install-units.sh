#!/usr/bin/env bash
# Installs mpog's systemd units (mpog-ne-farm@, mpog-planner@, mpog-tracker@, mpog-plant@ and
# mpog-car@.target) into systemd's unit directory. cmake --install build --prefix P generates them
# with P's paths (binaries, configs, QoS XML, scenarios) into P/share/mpog/systemd; this copies them
# as they are, and creates the services' system user mpog (User=mpog) with systemd-sysusers from
# P/lib/sysusers.d/mpog.conf. Run it after cmake --install. docs/operations.md, "Hardening".
#
#   deploy/install-units.sh [--prefix P] [--units DIR] [--root DIR] [--no-reload]
#   --prefix P   where cmake --install put mpog (default /opt/mpog): the units in P/share/mpog/systemd
#   --units DIR  the generated units (default: P/share/mpog/systemd; the script's own directory
#                when it is the installed copy there and no --prefix is given)
#   --root DIR   install below DIR (a staging or test root; default /): units into
#                DIR/etc/systemd/system, the user into DIR/etc/passwd and DIR/etc/group
#   --no-reload  no systemctl daemon-reload (it runs only for the real root with systemd as PID 1)
# Exit: 0 done, 1 a missing unit, binary or sysusers file (or templates instead of generated
# units), or systemd-sysusers failed; 2 usage.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
prefix=/opt/mpog
prefix_given=0
root=""
units=""
reload=1
usage() { sed -n '2,16p' "$0" | sed 's/^# \{0,1\}//'; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    --prefix) [[ $# -ge 2 ]] || { echo "install-units.sh: --prefix needs a value" >&2; exit 2; }; prefix=$2; prefix_given=1; shift 2 ;;
    --root) [[ $# -ge 2 ]] || { echo "install-units.sh: --root needs a value" >&2; exit 2; }; root=$2; shift 2 ;;
    --units) [[ $# -ge 2 ]] || { echo "install-units.sh: --units needs a value" >&2; exit 2; }; units=$2; shift 2 ;;
    --no-reload) reload=0; shift ;;
    -h|--help) usage; exit 0 ;;
    *) echo "install-units.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
  esac
done
[[ $prefix == /* ]] || { echo "install-units.sh: --prefix must be an absolute path, got '$prefix'" >&2; exit 2; }
prefix=${prefix%/}
if [[ -z "$units" ]]; then
  if [[ $prefix_given -eq 0 && -f "$here/mpog-car@.target" && -f "$here/mpog-tracker@.service" ]]; then
    units="$here"
  else
    units="$prefix/share/mpog/systemd"
  fi
fi
if [[ ! -f "$units/mpog-tracker@.service" ]]; then
  if [[ -f "$units/mpog-tracker@.service.in" ]]; then
    echo "install-units.sh: '$units' holds the templates; cmake --install build --prefix P generates the units into P/share/mpog/systemd" >&2
  else
    echo "install-units.sh: no units in '$units' (cmake --install build --prefix $prefix first)" >&2
  fi
  exit 1
fi

# The sysusers file cmake --install put in P/lib/sysusers.d (P: --prefix, or three levels above the
# units, P/share/mpog/systemd, when they are the installed copy's own directory).
if [[ $prefix_given -eq 0 && $units == "$here" ]]; then
  sysusers="$(cd "$units/../../.." && pwd)/lib/sysusers.d/mpog.conf"
else
  sysusers="$prefix/lib/sysusers.d/mpog.conf"
fi
[[ -f "$sysusers" || -f "$root$sysusers" ]] || {
  echo "install-units.sh: no $sysusers (the services' user; cmake --install first)" >&2
  exit 1
}
[[ -f "$sysusers" ]] || sysusers="$root$sysusers"
command -v systemd-sysusers >/dev/null || {
  echo "install-units.sh: systemd-sysusers is missing (Debian package systemd)" >&2
  exit 1
}

unit_dir="$root/etc/systemd/system"
mkdir -p "$unit_dir"
for f in "$units"/mpog-*@.service; do
  # The binary each unit starts, as cmake --install wrote its path (under --root when staged).
  bin=$(sed -n 's/^ExecStart=\([^ ]*\).*/\1/p' "$f")
  [[ -x "$bin" || -x "$root$bin" ]] || {
    echo "install-units.sh: $(basename "$f") starts $bin, which is missing (cmake --install first)" >&2
    exit 1
  }
done
for f in "$units"/mpog-*@.service "$units"/mpog-car@.target; do
  install -m 0644 "$f" "$unit_dir/$(basename "$f")"
  echo "installed $unit_dir/$(basename "$f")"
done
# The user the units run as (idempotent: an existing mpog user is kept as it is).
if [[ -n "$root" ]]; then
  mkdir -p "$root/etc"
  systemd-sysusers --root="$root" "$sysusers" || { echo "install-units.sh: systemd-sysusers --root=$root $sysusers failed" >&2; exit 1; }
else
  systemd-sysusers "$sysusers" || { echo "install-units.sh: systemd-sysusers $sysusers failed" >&2; exit 1; }
fi
echo "user: $(grep '^mpog:' "$root/etc/passwd" | cut -d: -f1,3,4,6,7) (from $sysusers)"
confdir=$(sed -n 's/^EnvironmentFile=-\(.*\)\/car%i\.env$/\1/p' "$units/mpog-tracker@.service")
echo "settings: $confdir/car0.env (from $confdir/car.env.example; every line optional)"

if [[ $reload -eq 1 && -z "$root" && -d /run/systemd/system ]] && command -v systemctl >/dev/null; then
  systemctl daemon-reload
  echo "systemctl daemon-reload done; start a car with: systemctl start mpog-car@0.target"
fi
