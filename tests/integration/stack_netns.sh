#!/bin/bash
# deploy/launch.sh --hosts netns (docs/operations.md, "Hosts"): the plant and each car on a network
# namespace of their own.
#   1. A run killed with SIGTERM mid-way removes its namespaces and leaves none of its processes.
#   2. A run killed with SIGKILL cannot: its namespaces stay (the test ends the processes it
#      started, by pid), and the next run removes them (they hold no process, their launcher is
#      gone).
#   3. A merge2 (mpogames vs yield) succeeds; each car's DDS traffic crossed its veth (bytes both
#      ways on each host's eth0, no multicast received on any), each car's CAN link carried frames
#      both ways between the plant's namespace and the car's, the stack figures are there, and
#      afterwards no namespace of the run is left and the root namespace's links are unchanged.
# --secure: only 3, with DDS Security (launch.sh --hosts netns --secure: one participant profile
# per host with the run's unicast peers, the credentials on top), and "secure" in the outcome;
# meanwhile a participant without credentials on car 0's host (its namespace, its profile)
# publishes car 0's plans: it discovers no one, so it never sees a state and publishes nothing.
# Needs root (ip netns); skipped (exit 77) without it.
#   tests/integration/stack_netns.sh BIN_DIR [--secure]
set -euo pipefail
bin="$1"
secure=0
[[ ${2:-} == --secure ]] && secure=1
# --secure: the rogue joins the run's domain, claimed here (the other runs' launchers claim theirs).
[[ $secure -eq 0 || -n ${MPOG_DDS_DOMAIN:-} ]] ||
  exec "$bin/mpog-monitor" claim-domain -- bash "$0" "$@"
here=$(cd "$(dirname "$0")" && pwd)
launch="$here/../../deploy/launch.sh"
fail() { echo "stack_netns: FAIL: $*" >&2; exit 1; }
if [[ $(id -u) -ne 0 ]] || ! ip netns list >/dev/null 2>&1; then
  echo "stack_netns: needs root and ip netns: skipped"; exit 77
fi
work=$(mktemp -d /tmp/mpog-stack-netns.XXXXXX)
started=()  # pids of processes this test's launchers started (ended here if still alive)
cleanup() {
  for p in ${started[@]+"${started[@]}"}; do kill -9 "$p" 2>/dev/null || true; done
  rm -rf "$work"
}
trap cleanup EXIT
root_links() { ip -o link show | awk -F': ' '{ print $2 }' | sort; }
links_before=$(root_links)
ns_of_launcher() { ip netns list | awk -v p="mpog-r$1-" 'index($1, p) == 1 { print $1 }'; }
# Starts a launcher in the background and waits until its plant runs in its namespace.
start_and_wait() {  # logs dir -> $lpid
  "$launch" --bin "$bin" --hosts netns --duration-s 12 --logs "$1" >"$1.out" 2>"$1.err" &
  lpid=$!
  for _ in $(seq 400); do
    [[ -s $1/plant.log ]] && [[ $(ns_of_launcher "$lpid" | wc -l) -eq 4 ]] && return 0
    kill -0 "$lpid" 2>/dev/null || { cat "$1.err" >&2; fail "the launcher ended before its plant ran"; }
    sleep 0.05
  done
  fail "no plant in 20 s ($1.err)"
}
run_pids() {  # every process in the launcher's namespaces
  local ns
  for ns in $(ns_of_launcher "$1"); do ip netns pids "$ns"; done
}

if [[ $secure -eq 0 ]]; then
# 1. SIGTERM mid-way.
start_and_wait "$work/term"
sleep 1
pids=$(run_pids "$lpid")
[[ $(echo "$pids" | wc -w) -ge 8 ]] || fail "SIGTERM run: only $(echo "$pids" | wc -w) processes in its namespaces"
started+=($pids)
kill -TERM "$lpid"
rc=0; wait "$lpid" || rc=$?
[[ $rc -ne 0 ]] || fail "SIGTERM run: the launcher exited 0"
[[ -z $(ns_of_launcher "$lpid") ]] || fail "SIGTERM run: namespaces left: $(ns_of_launcher "$lpid")"
for p in $pids; do kill -0 "$p" 2>/dev/null && fail "SIGTERM run: process $p still alive"; done
echo "stack_netns: SIGTERM mid-way: exit $rc, namespaces and $(echo "$pids" | wc -w) processes gone"

# 2. SIGKILL mid-way: the namespaces stay until the next run.
start_and_wait "$work/kill"
pids="$(run_pids "$lpid") $(pgrep -P "$lpid" || true)"  # and its notify listener, in this namespace
started+=($pids)
kill -9 "$lpid"
wait "$lpid" 2>/dev/null || true
stale=$(ns_of_launcher "$lpid")
[[ $(echo "$stale" | wc -w) -eq 4 ]] || fail "SIGKILL run: expected its 4 namespaces, got '$stale'"
for p in $pids; do kill -9 "$p" 2>/dev/null || true; done
for _ in $(seq 100); do [[ -z $(for ns in $stale; do ip netns pids "$ns"; done) ]] && break; sleep 0.05; done
killed=$lpid
echo "stack_netns: SIGKILL mid-way: its 4 namespaces stay, emptied by the test"
fi

# 3. The merge.
if [[ $secure -eq 0 ]]; then
  out=$("$launch" --bin "$bin" --hosts netns --ego mpogames --other yield --duration-s 12 \
    --logs "$work/merge" 2>"$work/merge.err") ||
    { tail -n 20 "$work/merge.err" "$work"/merge/*.log >&2; fail "launch.sh --hosts netns failed"; }
  [[ -z $(ns_of_launcher "$killed") ]] || fail "the SIGKILLed run's namespaces were not removed by the next run"
else
  m="$work/merge"
  "$launch" --bin "$bin" --hosts netns --secure --ego mpogames --other yield --duration-s 12 \
    --logs "$m" >"$m.out" 2>"$m.err" &
  lpid=$!
  for _ in $(seq 600); do [[ -s $m/plant.log ]] && break; sleep 0.05; done
  [[ -s $m/plant.log ]] || { kill -TERM "$lpid"; fail "no plant within 30 s ($m.err)"; }
  car0_ns=$(ns_of_launcher "$lpid" | grep -- '-car0$') || fail "no namespace of car 0"
  # It publishes for --duration_s from its first state of car 0: it would, without security.
  ip netns exec "$car0_ns" env -u MPOG_DDS_SECURITY_DIR MPOG_DDS_PROFILES_FILE="$m/dds_hosts.xml" \
    MPOG_DDS_PARTICIPANT_PROFILE=host_car0 "$bin/mpog-plan-replay" --car 0 --speed_mps 0.5 \
    --duration_s 2 >"$work/rogue.log" 2>&1 &
  rogue=$!
  started+=("$rogue")
  sleep 4
  kill -TERM "$rogue" 2>/dev/null || true
  wait "$rogue" || true
  rc=0; wait "$lpid" || rc=$?
  [[ $rc -eq 0 ]] || { tail -n 20 "$m.err" >&2; fail "launch.sh --hosts netns --secure exited $rc"; }
  out=$(tail -n 1 "$m.out")
  grep -q "published 0 plans" "$work/rogue.log" ||
    fail "the participant without credentials on car 0's host: $(tail -n 2 "$work/rogue.log")"
  echo "stack_netns: a participant without credentials on car 0's host published nothing"
fi
echo "$out"
if [[ $secure -eq 0 ]]; then
  [[ -z $(ip netns list | awk '$1 ~ /^mpog-r[0-9]+-/') ]] || fail "namespaces left: $(ip netns list)"
else  # its own (it knows its launcher's pid)
  [[ -z $(ns_of_launcher "$lpid") ]] || fail "namespaces left: $(ns_of_launcher "$lpid")"
fi
[[ $(root_links) == "$links_before" ]] ||
  fail "the root namespace's links changed: $(diff <(echo "$links_before") <(root_links) || true)"
python3 - "$out" "${MPOG_STACK_CHECK:-outcome}" "$secure" <<'PY' || fail "the outcome (above)"
import json, sys
o, check = json.loads(sys.argv[1]), sys.argv[2]
h = o["hosts"]
problems = []
if o.get("secure") is not (sys.argv[3] == "1"):
    problems.append(f"secure {o.get('secure')}")
if h.get("mode") != "netns":
    problems.append(f"hosts.mode {h.get('mode')}")
cars = o["num_cars"]
names = ["plant"] + [f"car{k}" for k in range(cars)]
for n in names:
    s = h["hosts"].get(n, {})
    # A car's farm, planner and tracker exchange states, modes, plans and statuses with the other
    # hosts: well over 100 KB each way in 12 s (about 2-3 MB seen).
    for key in ("rx_bytes", "tx_bytes"):
        if not (s.get(key) or 0) > 100_000:
            problems.append(f"{n}: {key} {s.get(key)} (its traffic did not cross its veth)")
    if s.get("rx_multicast") != 0:
        problems.append(f"{n}: {s.get('rx_multicast')} multicast packets received")
for k in range(cars):
    s = h["hosts"][f"car{k}"]
    # The plant's side of car k's link: its tracker's commands in, its VESC's STATUS frames out.
    for key in ("plant_can_rx_frames", "plant_can_tx_frames"):
        if not (s.get(key) or 0) > 50:
            problems.append(f"car{k}: {key} {s.get(key)} on {s.get('can')}")
st = o["stack"]
if not st["state_to_command"]["samples"] > 0:
    problems.append("no state -> command latency samples")
for svc in ("ne_farm", "planner", "tracker"):
    if len(st[svc]) != cars or not all((x.get("rate_hz") or 0) > 0 for x in st[svc]):
        problems.append(f"stack.{svc}: {st[svc]}")
if check != "health":
    for key, want in (("success", True), ("collision", False), ("freeze", False)):
        if o[key] is not want:
            problems.append(f"{key} {o[key]}")
for p in problems:
    print("stack_netns:", p, file=sys.stderr)
sys.exit(1 if problems else 0)
PY
echo "stack_netns: merge over netns$([[ $secure -eq 1 ]] && echo " (secure)"): $(echo "$out" | grep -o '"success":[a-z]*'), traffic crossed every veth, namespaces gone"
