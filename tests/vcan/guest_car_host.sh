#!/bin/bash
# The car host of stack_guest_host.sh, run inside the qemu guest by
#   run-in-guest.sh --setup-vcan 2 --net tap:NS:IFNAME:GUEST_ADDR --rw WORK -- guest_car_host.sh ...
# (tests/vcan/README.md, "The guest as a car host"): steps the guest's clock to the host's
# (clock_sync.py), then runs mpog-plant (both cars' dynamics and VESCs: car 0's on socketcan:vcan0,
# car 1's on CAR1_URI, a cannelloni link to car 1's tracker on the host), mpog-tracker for car 0
# on vcan0 (DDS with the host over eth0: the participant profile host_guest of
# WORK/dds_hosts.xml) and candump -L vcan0. The plant holds the cars until every reader of the
# state matched and both cars' trackers commanded their VESCs. Ends when the host creates
# WORK/stop (its monitor has finished) or the plant's duration has passed: SIGTERM to the plant
# and the tracker, their exit codes into WORK/guest_exits. Everything goes to WORK.
#   guest_car_host.sh BIN_DIR WORK HOST_ADDR CLOCK_PORT CAR1_URI READERS PLANT_DURATION_S
set -uo pipefail
bin=$1 work=$2 host_addr=$3 clock_port=$4 car1_can=$5 readers=$6 duration=$7
here=$(cd "$(dirname "$0")" && pwd)
cfg="$here/../../deploy/config"
pids=()
end_all() { local p; for p in "${pids[@]}"; do kill -9 "$p" 2>/dev/null; done; }
trap end_all EXIT
say() { echo "guest_car_host: $*" >&2; }
die() { say "$*"; echo "$*" >"$work/guest_error"; exit 1; }

/usr/bin/python3 "$here/clock_sync.py" step "$host_addr" "$clock_port" >"$work/clock_start.txt" 2>&1 ||
  die "clock_sync.py step failed: $(cat "$work/clock_start.txt")"
export MPOG_DDS_PROFILES_FILE="$work/dds_hosts.xml" MPOG_DDS_PARTICIPANT_PROFILE=host_guest
candump -L vcan0 >"$work/candump0.log" 2>&1 &
dump=$!
pids+=("$dump")
for _ in $(seq 200); do  # candump's raw socket is bound
  awk '$NF == "raw" { f = 1 } END { exit !f }' /proc/net/can/rcvlist_all && break
  sleep 0.05
done
# The tracker's staleness limits, widened from tracker.conf's 0.2 s (plan) and 0.1 s (state): under
# TCG a guest process is often not scheduled for 100-300 ms on the loaded 2-core host (the farms
# and planners share it), and one such gap must not stop a car. The plant's VESC timeout (the
# scenario's 0.2 s, brake) stays: it is the emulated firmware's.
"$bin/mpog-tracker" --config "$cfg/tracker.conf" --car 0 --can socketcan:vcan0 \
  --plan_timeout_s 0.5 --state_timeout_s 0.5 >"$work/tracker_0.log" 2>&1 &
tracker=$!
pids+=("$tracker")
plant_cars=(--scenario merge2 --car 0:socketcan:vcan0 --car "1:$car1_can")
# What the checks judge by (check_guest_host.py): the merge point, the contact distance, each
# VESC's ERPM gain and speed lag, as this plant runs them.
"$bin/mpog-plant" "${plant_cars[@]}" --print-cars >"$work/cars.json"
"$bin/mpog-plant" "${plant_cars[@]}" \
  --wait-readers "$readers" --wait-commands --wait-timeout-s 40 --duration-s "$duration" \
  --stats --trace "$work/trace.csv" >"$work/plant.log" 2>&1 &
plant=$!
pids+=("$plant")
: >"$work/guest_up"
# Until the host says stop, or the plant ends on its own (its duration; then it exited already).
while [[ ! -e $work/stop ]] && kill -0 "$plant" 2>/dev/null; do sleep 0.1; done
: >"$work/guest_exits"
how=SIGTERM
kill -0 "$plant" 2>/dev/null || how=ended  # its duration passed before the host said stop
kill -TERM "$plant" "$tracker" 2>/dev/null
rc=0; wait "$plant" || rc=$?
echo "plant $rc $how" >>"$work/guest_exits"
rc=0; wait "$tracker" || rc=$?
echo "tracker_0 $rc SIGTERM" >>"$work/guest_exits"
sleep 0.3  # the last frames into candump's file
kill -INT "$dump" 2>/dev/null; wait "$dump" 2>/dev/null
pids=()
/usr/bin/python3 "$here/clock_sync.py" query "$host_addr" "$clock_port" >"$work/clock_end.txt" 2>&1
exit 0
