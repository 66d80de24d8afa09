#!/bin/bash
# The stack_guest_host check (tests/vcan/README.md, "The guest as a car host"): one merge2, car 0
# mpogames against car 1 yield, with the game on the host and the qemu guest as car 0's computer,
# its VESC on real kernel CAN, DDS between them over the guest's virtio network.
#   host, network namespace NS (this test's), tap IFNAME 10.77.0.1/24: mpog-ne-farm and
#     mpog-planner for both cars, car 1's mpog-tracker (its VESC's CAN a cannelloni link over the
#     tap, udp://10.77.0.1:20001/10.77.0.2:20001), mpog-monitor, clock_sync.py serve, qemu
#   guest (guest_car_host.sh), eth0 10.77.0.2/24: its clock stepped to the host's, then
#     mpog-plant (car 0's VESC on socketcan:vcan0, car 1's on the link), car 0's mpog-tracker on
#     socketcan:vcan0, candump -L vcan0
#   DDS: UDPv4 unicast only, each side's address as the only interface and both as initial peers
#   (deploy/dds/hosts_profiles.py, as deploy/launch.sh --hosts netns), no SHM, no multicast.
# Asserts (check_guest_host.py): the monitor's outcome (success, no collision, no freeze, car 0
# first, above contact, no skewed sample); the plant's trace (both cars past the merge point,
# car 0 first, the closest centre distance above contact); candump: SET_RPM, SET_SERVO_POS and
# STATUS frames of VESC 0 and nothing for another id, the STATUS ERPM values within the trace's,
# the SET_RPM commands through the emulator's lag reproducing the trace's ERPM; here: every
# process exits 0 on SIGTERM, and the namespace (the tap with it) is gone afterwards, also on
# failure (trap). Prints the guest's figures: the clocks' offset, the trackers' loop rate and
# compute, the state -> command latency, the plant's rates and CPU. Needs root (ip netns, a tap);
# skipped (77) without. MPOG_KEEP_LOGS=1 keeps the run's files (printed).
#   tests/vcan/stack_guest_host.sh BIN_DIR BUILD_DIR     (BUILD_DIR: the guest kernel's, vcan-kernel/)
# --sigterm-check (ctest stack_guest_host_sigterm): instead, runs the check in the background,
# sends it SIGTERM once qemu and the host's services run in its namespace, and asserts exit 143,
# the namespace gone and none of the processes that were in it (qemu among them) alive.
#   tests/vcan/stack_guest_host.sh BIN_DIR BUILD_DIR --sigterm-check
set -euo pipefail
bin=$1
build=$2
[[ -n ${MPOG_DDS_DOMAIN:-} ]] || exec "$bin/mpog-monitor" claim-domain -- bash "$0" "$@"  # a DDS domain of its own
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
cfg="$root/deploy/config"
if [[ $(id -u) -ne 0 ]] || ! ip netns list >/dev/null 2>&1; then
  echo "stack_guest_host: needs root and ip netns: skipped"; exit 77
fi
if [[ ${3:-} == --sigterm-check ]]; then
  out=$(mktemp /tmp/mpog-guest-host-term.XXXXXX)
  "$0" "$bin" "$build" >"$out" 2>&1 &
  child=$!
  trap 'kill -TERM "$child" 2>/dev/null || true; wait "$child" 2>/dev/null || true; rm -f "$out"' EXIT
  child_ns="mpog-guest-$child"  # the child's $$
  inside=""
  for _ in $(seq 600); do  # qemu and the 7 processes the child starts beside it (60 s at most)
    inside=$( (ip netns pids "$child_ns" 2>/dev/null || true) | tr '\n' ' ')
    if [[ $(wc -w <<<"$inside") -ge 8 ]]; then
      for p in $inside; do [[ $(cat "/proc/$p/comm" 2>/dev/null) == qemu-system-* ]] && break 2; done
    fi
    kill -0 "$child" 2>/dev/null || break
    sleep 0.1
  done
  [[ $(wc -w <<<"$inside") -ge 8 ]] ||
    { cat "$out" >&2; rm -f "$out"; echo "stack_guest_host: FAIL: the run never had qemu and its services up in $child_ns" >&2; exit 1; }
  kill -TERM "$child"
  rc=0; wait "$child" || rc=$?
  trap - EXIT
  cat "$out"; rm -f "$out"
  [[ $rc -eq 143 ]] || { echo "stack_guest_host: FAIL: SIGTERM mid-run: exit $rc, not 143" >&2; exit 1; }
  ip netns exec "$child_ns" true 2>/dev/null && { echo "stack_guest_host: FAIL: namespace $child_ns left after SIGTERM" >&2; exit 1; }
  for p in $inside; do
    kill -0 "$p" 2>/dev/null && { echo "stack_guest_host: FAIL: process $p ($(ps -o comm= -p "$p")) alive after SIGTERM" >&2; exit 1; }
  done
  echo "stack_guest_host: SIGTERM mid-run: exit 143, namespace $child_ns gone, its $(wc -w <<<"$inside") processes (qemu among them) ended"
  exit 0
fi
ns="mpog-guest-$$"
tap=mpogtap0
host_addr=10.77.0.1
guest_addr=10.77.0.2
clock_port=12300
work=$(mktemp -d /tmp/mpog-guest-host.XXXXXX)
chmod 0777 "$work"
declare -A pid
guest=""
cleanup() {
  local p
  for p in "${pid[@]}" $guest; do kill -TERM "$p" 2>/dev/null || true; done
  if ip netns exec "$ns" true 2>/dev/null; then
    for _ in $(seq 40); do [[ -z $(ip netns pids "$ns" 2>/dev/null) ]] && break; sleep 0.05; done
    for p in $(ip netns pids "$ns" 2>/dev/null); do kill -9 "$p" 2>/dev/null || true; done
    ip netns delete "$ns" 2>/dev/null || true
  fi
  if [[ ${MPOG_KEEP_LOGS:-0} == 1 ]]; then echo "stack_guest_host: logs kept in $work" >&2; else rm -rf "$work"; fi
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
fail() {
  echo "stack_guest_host: FAIL: $*" >&2
  local f
  for f in guest.err plant.log tracker_0.log tracker_1.log monitor.log planner_0.log planner_1.log \
           ne_farm_0.log ne_farm_1.log clock_start.txt guest_error; do
    [[ -s $work/$f ]] && { echo "--- $f" >&2; tail -n 15 "$work/$f" >&2; }
  done
  exit 1
}

# The host's side of the link: a namespace of this test's, a tap in it (qemu's NIC's other end).
ip netns add "$ns" || fail "ip netns add $ns"
ip -n "$ns" link set lo up
ip netns exec "$ns" sysctl -qw net.ipv6.conf.all.disable_ipv6=1 net.ipv6.conf.default.disable_ipv6=1
ip -n "$ns" tuntap add dev "$tap" mode tap || fail "ip tuntap add $tap"
ip -n "$ns" addr add "$host_addr/24" dev "$tap"
ip -n "$ns" link set "$tap" up
/usr/bin/python3 "$root/deploy/dds/hosts_profiles.py" "$root/deploy/dds/mpog_qos.xml" "$work/dds_hosts.xml" \
  "host=$host_addr" "guest=$guest_addr" || fail "hosts_profiles.py"
export MPOG_DDS_PROFILES_FILE="$work/dds_hosts.xml"

on_host() {  # name, command...: in the namespace with the host's profile, in the background
  local n=$1; shift
  ip netns exec "$ns" env MPOG_DDS_PARTICIPANT_PROFILE=host_host "$@" >"$work/$n.log" 2>&1 &
  pid[$n]=$!
}
on_host clock /usr/bin/python3 "$here/clock_sync.py" serve "$host_addr" "$clock_port"

# The guest: the readers the plant waits for are the 2 farms, 2 planners, 2 trackers, the monitor.
# Car 1's CAN link: cannelloni over UDP unicast across the tap (port 20001 on both ends).
car1_port=20001
t0=$SECONDS
"$here/run-in-guest.sh" --build-dir "$build" --guest --setup-vcan 1 \
  --net "tap:$ns:$tap:$guest_addr/24" --rw "$work" --timeout 170 -- \
  "$here/guest_car_host.sh" "$bin" "$work" "$host_addr" "$clock_port" \
  "udp://$guest_addr:$car1_port/$host_addr:$car1_port" 7 60 \
  >"$work/guest.out" 2>"$work/guest.err" &
guest=$!
# The host's services once qemu has opened the tap (carrier up): Fast DDS leaves an interface
# without carrier out of its whitelist ("All whitelist interfaces were filtered out"), for good.
for _ in $(seq 600); do
  ip -n "$ns" link show dev "$tap" | grep -q LOWER_UP && break
  kill -0 "$guest" 2>/dev/null || break
  sleep 0.1
done
ip -n "$ns" link show dev "$tap" | grep -q LOWER_UP || fail "qemu did not open the tap $tap within 60 s"
# The monitor waits for the guest's boot (10-40 s here) and the plant's hold: start_timeout_s 150.
on_host monitor "$bin/mpog-monitor" --config "$cfg/monitor.conf" --scenario merge2 --duration_s 12 \
  --end_after_merged_s 0.5 --start_timeout_s 150 --out "$work/outcome.json"
for k in 0 1; do
  s=mpogames; [[ $k -eq 1 ]] && s=yield
  on_host "ne_farm_$k" "$bin/mpog-ne-farm" --config "$cfg/ne_farm.conf" --car "$k" --strategy "$s"
  on_host "planner_$k" "$bin/mpog-planner" --config "$cfg/planner.conf" --car "$k" --strategy "$s"
done
# Car 1's tracker waits for the guest's states: state_timeout_s 0.5 instead of 0.1, as car 0's
# (guest_car_host.sh): the plant under TCG publishes them with gaps of up to ~200 ms.
on_host tracker_1 "$bin/mpog-tracker" --config "$cfg/tracker.conf" --car 1 \
  --can "udp://$host_addr:$car1_port/$guest_addr:$car1_port" --state_timeout_s 0.5
while kill -0 "${pid[monitor]}" 2>/dev/null && kill -0 "$guest" 2>/dev/null; do sleep 0.2; done
: >"$work/stop"
grc=0; wait "$guest" || grc=$?
mrc=0; wait "${pid[monitor]}" || mrc=$?
unset 'pid[monitor]'
echo "stack_guest_host: guest ended after $((SECONDS - t0)) s (exit $grc): $(grep -h 'run-in-guest: guest' "$work/guest.err" || true)"
[[ $grc -eq 0 ]] || fail "run-in-guest.sh exited with $grc"
[[ $mrc -eq 0 ]] || fail "mpog-monitor exited with $mrc"
for n in "${!pid[@]}"; do kill -TERM "${pid[$n]}" 2>/dev/null || true; done
for n in "${!pid[@]}"; do
  rc=0; wait "${pid[$n]}" || rc=$?
  [[ $rc -eq 0 ]] || fail "$n (host) exited with $rc after SIGTERM"
  unset "pid[$n]"
done
[[ -s $work/guest_exits ]] || fail "the guest wrote no exit codes"
while read -r n rc how; do
  [[ $how == SIGTERM ]] || fail "$n (guest) had ended before the host's stop ($how)"
  [[ $rc -eq 0 ]] || fail "$n (guest) exited with $rc after SIGTERM"
done <"$work/guest_exits"
echo "stack_guest_host: every process exited 0 on SIGTERM (host: clock, monitor, 2 farms, 2 planners, tracker 1; guest: $(awk '{ printf "%s ", $1 }' "$work/guest_exits"))"

# What the guest measured: the clocks, the trackers' loop and latency, the plant's loop.
cat "$work/clock_start.txt" "$work/clock_end.txt" 2>/dev/null | sed 's/^/stack_guest_host: /'
for k in 0 1; do
  where=guest; [[ $k -eq 1 ]] && where=host
  echo "stack_guest_host: tracker $k ($where): $(grep 'loop ' "$work/tracker_$k.log" | tail -n 1 | sed 's/.*\] //')"
done
grep -E '^(plant: wall|cpu:|timing:|hold:)' "$work/plant.log" | sed 's/^/stack_guest_host: plant (guest): /' || true
cat "$work/outcome.json"; echo
/usr/bin/python3 - "$work/outcome.json" <<'PY'
import json, sys
o = json.load(open(sys.argv[1]))
s = o.get("stack") or {}
l = s.get("state_to_command") or {}
print(f"stack_guest_host: state -> command (both cars): p50 {l.get('p50_ms')} ms, p99 {l.get('p99_ms')} ms, "
      f"max {l.get('max_ms')} ms over {l.get('samples')} samples")
for k, t in enumerate(s.get("tracker") or []):
    c = o["cars"][k]
    print(f"stack_guest_host: tracker {k} ({'guest' if k == 0 else 'host'}): {t['rate_hz']:.1f} Hz, "
          f"deadline misses {t['deadline_misses']}/{t['ticks']}, compute p50 {t['compute_p50_ms']:.2f} ms "
          f"p99 {t['compute_p99_ms']:.2f} ms; watchdog stops {c['watchdog_stops']}, skewed samples "
          f"{c['skewed_samples']}")
PY

/usr/bin/python3 "$here/check_guest_host.py" "$work" || fail "the checks above"
cleanup
trap - EXIT
ip netns exec "$ns" true 2>/dev/null && { echo "stack_guest_host: FAIL: namespace $ns left" >&2; exit 1; }
echo "stack_guest_host: OK (namespace $ns and its tap removed)"
