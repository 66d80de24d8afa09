#!/usr/bin/env bash
# Installs mpog's systemd units (deploy/systemd/: mpog-ne-farm@, mpog-planner@, mpog-tracker@,
# mpog-plant@ and mpog-car@.target) with their paths rewritten for an install prefix, and the
# example environment file. Run it after cmake --install build --prefix P. docs/operations.md.
#
#   deploy/install-units.sh [--prefix P] [--root DIR] [--units DIR] [--no-reload]
#   --prefix P   where cmake --install put mpog (default /opt/mpog): P/bin/mpog-*, configs in
#                P/etc/mpog (/etc/mpog when P is /usr), P/share/mpog/mpog_qos.xml
#   --root DIR   install below DIR (a staging or test root; default /): units into
#                DIR/etc/systemd/system, the env example into DIR/etc/mpog/car.env.example
#   --units DIR  the unit templates (default: this script's directory's systemd/, or its own
#                directory when installed in P/share/mpog/systemd)
#   --no-reload  no systemctl daemon-reload (it runs only for the real root with systemd as PID 1)
# Exit: 0 done, 1 a missing binary or template, 2 usage.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
prefix=/opt/mpog
root=""
units=""
reload=1
usage() { sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    --prefix) [[ $# -ge 2 ]] || { echo "install-units.sh: --prefix needs a value" >&2; exit 2; }; prefix=$2; shift 2 ;;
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
  if [[ -f "$here/systemd/mpog-car@.target" ]]; then units="$here/systemd"; else units="$here"; fi
fi
[[ -f "$units/mpog-car@.target" ]] || { echo "install-units.sh: no unit templates in '$units'" >&2; exit 1; }
confdir="$prefix/etc/mpog"
[[ $prefix == /usr ]] && confdir=/etc/mpog
for b in mpog-ne-farm mpog-planner mpog-tracker mpog-plant; do
  [[ -x "$prefix/bin/$b" ]] || {
    echo "install-units.sh: $prefix/bin/$b is missing (cmake --install build --prefix $prefix first)" >&2
    exit 1
  }
done

unit_dir="$root/etc/systemd/system"
env_dir="$root/etc/mpog"
mkdir -p "$unit_dir" "$env_dir"
for f in "$units"/mpog-*@.service "$units"/mpog-car@.target; do
  sed -e "s#/opt/mpog/etc/mpog#$confdir#g" -e "s#/opt/mpog/#$prefix/#g" "$f" >"$unit_dir/$(basename "$f")"
  chmod 0644 "$unit_dir/$(basename "$f")"
  echo "installed $unit_dir/$(basename "$f")"
done
install -m 0644 "$units/car.env.example" "$env_dir/car.env.example"
echo "installed $env_dir/car.env.example (copy to $env_dir/car0.env and edit)"

if [[ $reload -eq 1 && -z "$root" && -d /run/systemd/system ]] && command -v systemctl >/dev/null; then
  systemctl daemon-reload
  echo "systemctl daemon-reload done; start a car with: systemctl start mpog-car@0.target"
fi
