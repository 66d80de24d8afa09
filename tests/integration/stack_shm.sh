#!/bin/bash
# Clean shutdown of the whole stack leaves nothing in /dev/shm: deploy/launch.sh (mpog-plant, per car
# mpog-ne-farm, mpog-planner, mpog-tracker, and mpog-monitor) runs one merge with every participant on
# the "shm_loopback" profile (Fast DDS's shared-memory transport beside loopback UDP), then SIGTERMs
# every process. While it runs, the Fast DDS files (fastrtps_*, sem.fastrtps_*, fast_datasharing*)
# that the run's processes (those with this run's MPOG_DDS_DOMAIN in their environment) map or hold
# open are collected, plus the SHM port files of this run's domain (numbered like UDP ports: 7400 +
# 250 x domain + offset < 250). The check: the run used shared memory (some were seen), every
# process exited 0 on SIGTERM (launch.sh), the monitor saw both cars, and afterwards none of those
# files is left. Files of other tests running in parallel are never judged (other domains, other
# processes).
# With "loopback" (the default profile) it checks the other half: the run creates no such file.
#   tests/integration/stack_shm.sh BIN_DIR shm_loopback|loopback
set -euo pipefail
bin="$1"; profile="$2"
[[ -n ${MPOG_DDS_DOMAIN:-} ]] || exec "$bin/mpog-monitor" claim-domain -- bash "$0" "$@"  # a DDS domain of its own
here=$(cd "$(dirname "$0")" && pwd)
logs=$(mktemp -d /tmp/mpog-stack-shm.XXXXXX)
seen="$logs/seen.txt"
: >"$seen"
trap 'kill "${poll:-}" 2>/dev/null || true; rm -rf "$logs"' EXIT
domain=$MPOG_DDS_DOMAIN
lo=$(( 7400 + 250 * domain )); hi=$(( lo + 250 ))
fastdds_name() { [[ $1 == fastrtps_* || $1 == sem.fastrtps_* || $1 == fast_datasharing* ]]; }
ours() {  # the /dev/shm Fast DDS files of this run's processes and this run's domain
  local p f n port
  for p in /proc/[0-9]*; do
    { tr '\0' '\n' <"$p/environ"; } 2>/dev/null | grep -qx "MPOG_DDS_DOMAIN=$domain" || continue
    { grep -o '/dev/shm/[^ ]*' "$p/maps" 2>/dev/null || true
      for f in "$p"/fd/*; do readlink "$f" 2>/dev/null || true; done; } |
      sed -n 's|^/dev/shm/||p'
  done
  for f in /dev/shm/*; do
    n=${f#/dev/shm/}
    fastdds_name "$n" || continue
    port=$(echo "$n" | sed -n 's/^\(sem\.\)\{0,1\}fastrtps_port\([0-9]*\).*/\2/p')
    [[ -n $port ]] && (( port >= lo && port < hi )) && echo "$n"
  done
  return 0  # (the loop's last test may be false: that is not a failure)
}
( while :; do ours >>"$seen" || true; sleep 0.2; done ) &
poll=$!
out=$(MPOG_DDS_DOMAIN=$domain MPOG_DDS_PARTICIPANT_PROFILE=$profile "$here/../../deploy/launch.sh" \
  --bin "$bin" --ego mpogames --other yield --duration-s 12 --logs "$logs") ||
  { echo "stack_shm: FAIL: launch.sh failed" >&2; tail -n 20 "$logs"/*.log >&2; exit 1; }
kill "$poll"; wait "$poll" 2>/dev/null || true; poll=
ours >>"$seen"
sort -u "$seen" | while read -r n; do fastdds_name "$n" && echo "$n"; done >"$logs/files.txt" || true
printf '%.300s\n' "$out"  # (no pipe: head exiting early must not fail the script under pipefail)
# The run happened over DDS (the monitor saw both cars' states); whether the merge succeeded is
# stack_merge_*'s check, not this one's.
[[ $(echo "$out" | grep -oE '"samples":[1-9][0-9]*' | wc -l) -ge 2 ]] ||
  { echo "stack_shm: FAIL: the monitor did not receive both cars' states" >&2; exit 1; }
count=$(wc -l <"$logs/files.txt")
if [[ $profile == shm_loopback ]]; then
  [[ $count -gt 0 ]] || { echo "stack_shm: FAIL: no shared-memory file seen: SHM not used" >&2; exit 1; }
  left=$(while read -r n; do [[ -e /dev/shm/$n ]] && echo "$n"; done <"$logs/files.txt" || true)
  [[ -z $left ]] || { echo "stack_shm: FAIL: left in /dev/shm after SIGTERM:" >&2; echo "$left" >&2; exit 1; }
  echo "stack_shm: $count Fast DDS files used in /dev/shm during the run, none left"
else
  [[ $count -eq 0 ]] || { echo "stack_shm: FAIL: profile $profile created:" >&2; cat "$logs/files.txt" >&2; exit 1; }
  echo "stack_shm: profile $profile: no file in /dev/shm"
fi
