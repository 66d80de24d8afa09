#!/usr/bin/env bash
# Runs one merge on this machine the way the vehicle runs it: mpog-plant (every car's dynamics,
# their VESCs on a CAN bus, VehicleState over DDS) and per car of the scenario the three services
# (mpog-ne-farm, mpog-planner, mpog-tracker), plus mpog-monitor, which records the merge from the
# topics. Stops everything with SIGTERM and prints the monitor's JSON: mpog-sim merge --json's
# fields (success, collision, freeze, min_dist_m, merge_order, time_to_merge_s, ego_accel_tv,
# other_accel_tv, belief_final), then per car and the stack's statistics. docs/stack.md.
#
#   deploy/launch.sh [--scenario NAME|PATH] [--seed N] [--ego S] [--other S] [--strategy CAR:S]...
#                    [--duration-s D] [--can URI] [--bin DIR] [--logs DIR] [--fault F]...
#                    [--kill-planner CAR:T] [--restart on-failure|no] [--restart-sec S]
#                    [--watchdog-sec S] [--end-after-merged-s T] [--start-distance-m D]
#                    [--start-speed-mps V] [--secure] [--hosts loopback|netns]
#                    [--planner-delay-ms D] [--actuation-delay-ms D]
#   --scenario: the scenario file every process loads (default merge2, deploy/scenarios/;
#   docs/scenarios.md): lanes, the cars (2 to 4: merge2, merge3, merge4), their starts,
#   strategies and VESC ids, rates, the vehicle. The number of cars is the scenario's (as
#   mpog-plant --print-cars reads it): one ne-farm, planner and tracker per car.
#   --seed N: the starts jittered by the scenario's amplitudes (default 0: as written).
#   S: mpogames | ml | noinf | yield | noyield (default: the scenario's; merge2 mpogames, yield).
#   --ego S is --strategy 0:S, --other S is --strategy 1:S; the last one given for a car wins.
#   --start-distance-m, --start-speed-mps: every car's start instead of the scenario's.
#   --can URI: the cars' CAN bus (default udp://239.0.0.1:PORT, PORT 61000 + the run's DDS domain; socketcan:vcan0
#   where the kernel has vcan). Not with --hosts netns, whose CAN links are the launcher's.
#   --hosts netns (root; docs/operations.md, "Hosts"): each car's three services on a host of their
#   own, the plant and the monitor on a third: one network namespace each (mpog-RUN-plant,
#   mpog-RUN-carK; RUN = this run's id), joined by veth pairs to a bridge in mpog-RUN-lan, on
#   10.213.0.0/24, which exists only inside those namespaces (nothing is configured in the root
#   namespace). DDS over UDPv4 unicast with each host's peers listed (a profiles file generated
#   into LOGS, deploy/dds/hosts_profiles.py; no shared memory, no multicast); car K's CAN link to
#   the plant is cannelloni over UDP unicast (udp://CAR:PORT/PLANT:PORT). The namespaces are
#   removed at exit, on error and on SIGINT/SIGTERM/SIGHUP; the outcome JSON gains "hosts" (each
#   host's address and veth byte counts, the frames the plant exchanged on each car's link).
#   Default loopback: every process in this namespace, DDS on 127.0.0.1, one multicast CAN bus.
#   --fault F, T s after the plant releases the cars: kill:SERVICE:CAR:T (kill -9; SERVICE ne_farm, planner
#   or tracker; CAR 0 to the scenario's cars - 1), kill:plant:T, stop:SERVICE:CAR:T:D (SIGSTOP
#   for D s, then SIGCONT); with --hosts netns also dds_blackout:CAR:T:D (car CAR's DDS traffic to
#   and from every other host dropped for D s: the LAN's bridge drops the UDP datagrams from and
#   to the car's veth whose port is the run's DDS domain's, 7400 + 250 * domain + 0..249, the
#   car's CAN link's port excepted; its services still talk to each other on the host) and
#   can_outage:CAR:T:D (the datagrams of car CAR's CAN link dropped both ways for D s); nftables,
#   a timed set element per fault (docs/operations.md, "Faults across hosts"). Each fault's start
#   and end are logged ("fault: ...", "fault end: ...") and listed in the outcome JSON's "faults"
#   (with the datagrams a network fault dropped).
#   --kill-planner CAR:T is --fault kill:planner:CAR:T.
#   --planner-delay-ms D, --actuation-delay-ms D: every planner's plan_delay_ms (each EgoPlan
#   published D ms after it was built) and every tracker's command_delay_ms (each VESC command
#   sent D ms late); docs/study.md, "ML under latency". Numbers >= 0; the services refuse one
#   longer than the scenario's horizon (exit 2 naming it).
#   --secure: DDS Security (docs/operations.md, "DDS Security"): every process authenticates with
#   its own identity, under the permissions of deploy/security/make-pki.sh, and the topics are
#   encrypted. The PKI is LOGS/pki: made there, or reused when it exists (identities for missing
#   cars are added). The outcome JSON gains "secure": true.
# The plant holds the cars at their starts until every reader of VehicleState has matched it
# (mpog-plant --wait-readers) and then until every car's tracker has sent its VESC a motor
# command, i.e. every car's stack has planned (--wait-commands; both at most 25 s together):
# --fault times count from that release (the plant's log line "...: starting"; t = 0 of its
# trace), so that a fault lands in the merge however long the handshakes and the first solves
# took (with --secure over netns on a loaded machine, 1-2.5 s). The monitor records from the
# release too (it skips the held states).
# Supervision, as the systemd units do it (deploy/systemd/): every service gets NOTIFY_SOCKET and
# WATCHDOG_USEC; one that exits non-zero, or after its READY=1 stops sending WATCHDOG=1 for
# --watchdog-sec (default $MPOG_WATCHDOG_SEC or 2; SIGABRT then SIGKILL; before READY=1 it has
# systemd's default 90 s), is restarted after --restart-sec (default 1)
# unless --restart no, or it exited 2 (a usage or configuration error: the units'
# RestartPreventExitStatus=). The plant dying ends the run with an error. The outcome JSON gains
# "supervision" (exits, watchdog kills, restarts per service) and "incidents"; "clean" is success
# without any incident.
# Each run uses its own DDS domain (MPOG_DDS_DOMAIN, default: one claimed for the run with
# mpog-monitor claim-domain, free on this host) so runs do not mix; it is the outcome's
# "dds_domain", and the launcher says it at the start.
# Exit: 0 when the run completed (whatever its outcome), 1 when a process failed (other than by an
# injected fault) or the plant died, 2 on usage.
set -euo pipefail

here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/.." && pwd)
bin="$root/build/bin"
scenario=merge2
seed=0
declare -A strategy_of  # car -> strategy given by --ego, --other or --strategy
duration=12
can=""
logs=""
start_distance=""  # empty: the scenario's starts
start_speed=""
end_after_merged=0.5
secure=0
hosts=loopback
plan_delay_ms=0
command_delay_ms=0

restart=on-failure
restart_sec=1
watchdog_sec=${MPOG_WATCHDOG_SEC:-2}  # the units' WatchdogSec=2; sanitized builds need longer
faults=()

launch_args=("$@")  # as given: a run without MPOG_DDS_DOMAIN restarts itself in a claimed one
usage() { awk 'NR > 1 { if (!/^#/) exit; sub(/^# ?/, ""); print }' "$0"; }
while [[ $# -gt 0 ]]; do
  case "$1" in
    --scenario) scenario=$2; shift 2 ;;
    --seed) seed=$2; shift 2 ;;
    --ego) strategy_of[0]=$2; shift 2 ;;
    --other) strategy_of[1]=$2; shift 2 ;;
    --strategy)
      [[ $2 =~ ^(0|[1-9][0-9]?):.*$ ]] ||
        { echo "launch.sh: --strategy '$2' is not CAR:STRATEGY" >&2; usage >&2; exit 2; }
      strategy_of[${2%%:*}]=${2#*:}; shift 2 ;;
    --duration-s) duration=$2; shift 2 ;;
    --can) can=$2; shift 2 ;;
    --bin) bin=$2; shift 2 ;;
    --logs) logs=$2; shift 2 ;;
    --kill-planner) faults+=("kill:planner:$2"); shift 2 ;;
    --fault) faults+=("$2"); shift 2 ;;
    --restart) restart=$2; shift 2 ;;
    --restart-sec) restart_sec=$2; shift 2 ;;
    --watchdog-sec) watchdog_sec=$2; shift 2 ;;
    --start-distance-m) start_distance=$2; shift 2 ;;
    --start-speed-mps) start_speed=$2; shift 2 ;;
    --end-after-merged-s) end_after_merged=$2; shift 2 ;;
    --secure) secure=1; shift ;;
    --hosts) hosts=$2; shift 2 ;;
    --planner-delay-ms) plan_delay_ms=$2; shift 2 ;;
    --actuation-delay-ms) command_delay_ms=$2; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    *) echo "launch.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
  esac
done
for s in ${strategy_of[@]+"${strategy_of[@]}"}; do
  case "$s" in ""|mpogames|ml|noinf|yield|noyield) ;;
    *) echo "launch.sh: strategy '$s' is not one of mpogames, ml, noinf, yield, noyield" >&2; exit 2 ;;
  esac
done
is_num() { [[ $1 =~ ^[0-9]+([.][0-9]+)?$ ]]; }
case "$hosts" in loopback|netns) ;;
  *) echo "launch.sh: --hosts '$hosts' is not loopback or netns" >&2; exit 2 ;;
esac
if [[ $hosts == netns && -n $can ]]; then
  echo "launch.sh: --can '$can' with --hosts netns: each car's CAN link is the launcher's (udp unicast)" >&2
  exit 2
fi
[[ $seed =~ ^[0-9]+$ ]] || { echo "launch.sh: --seed '$seed' is not an integer >= 0" >&2; exit 2; }
case "$restart" in on-failure|no) ;;
  *) echo "launch.sh: --restart '$restart' is not on-failure or no" >&2; exit 2 ;;
esac
is_num "$plan_delay_ms" ||
  { echo "launch.sh: --planner-delay-ms '$plan_delay_ms' is not a number >= 0" >&2; exit 2; }
is_num "$command_delay_ms" ||
  { echo "launch.sh: --actuation-delay-ms '$command_delay_ms' is not a number >= 0" >&2; exit 2; }
is_num "$restart_sec" || { echo "launch.sh: --restart-sec '$restart_sec' is not a number >= 0" >&2; exit 2; }
{ is_num "$watchdog_sec" && awk -v w="$watchdog_sec" 'BEGIN { exit !(w > 0) }'; } ||
  { echo "launch.sh: --watchdog-sec '$watchdog_sec' is not a number > 0" >&2; exit 2; }
for f in ${faults[@]+"${faults[@]}"}; do
  IFS=: read -r fkind fsvc fa fb fc <<<"$f"
  ok=0
  case "$fkind:$fsvc" in
    kill:plant) is_num "${fa:-}" && [[ -z ${fb:-} ]] && ok=1 ;;
    kill:ne_farm|kill:planner|kill:tracker)
      [[ ${fa:-} =~ ^(0|[1-9][0-9]?)$ ]] && is_num "${fb:-}" && [[ -z ${fc:-} ]] && ok=1 ;;
    stop:ne_farm|stop:planner|stop:tracker)
      [[ ${fa:-} =~ ^(0|[1-9][0-9]?)$ ]] && is_num "${fb:-}" && is_num "${fc:-}" && ok=1 ;;
    dds_blackout:*|can_outage:*)
      [[ ${fsvc:-} =~ ^(0|[1-9][0-9]?)$ ]] && is_num "${fa:-}" && is_num "${fb:-}" && [[ -z ${fc:-} ]] && ok=1 ;;
  esac
  [[ $ok -eq 1 ]] || { echo "launch.sh: bad --fault '$f' (kill:SERVICE:CAR:T, kill:plant:T, stop:SERVICE:CAR:T:D, dds_blackout:CAR:T:D or can_outage:CAR:T:D)" >&2; exit 2; }
  if [[ $fkind == dds_blackout || $fkind == can_outage ]]; then
    # Over loopback every process shares one network stack: nothing to cut between hosts.
    [[ $hosts == netns ]] ||
      { echo "launch.sh: --fault '$f': $fkind needs --hosts netns (over loopback it runs in the simulator only: mpog-sim faults)" >&2; exit 2; }
    command -v nft >/dev/null ||
      { echo "launch.sh: --fault '$f' needs nftables' nft (deploy/install-deps.sh)" >&2; exit 1; }
  fi
done
for b in mpog-plant mpog-ne-farm mpog-planner mpog-tracker mpog-monitor; do
  [[ -x "$bin/$b" ]] || { echo "launch.sh: $bin/$b not built (cmake --build build)" >&2; exit 1; }
done
# A DDS domain of the run's own: without MPOG_DDS_DOMAIN, run again under a claim (mpog-monitor
# claim-domain: a domain no other run on this host holds or has sockets on), which this process
# and every service it starts hold until they exit.
[[ -n ${MPOG_DDS_DOMAIN:-} ]] ||
  exec "$bin/mpog-monitor" claim-domain -- bash "$0" ${launch_args[@]+"${launch_args[@]}"}
# The scenario loads (as every process will load it), or the run does not start: exit 2. Its cars
# as the plant will run them (mpog-plant --print-cars: one JSON line): how many there are.
cars_json=$("$bin/mpog-plant" --print-cars --scenario "$scenario" --seed "$seed") || exit 2
read -r num_cars < <(python3 -c 'import json, sys; print(json.loads(sys.argv[1])["num_cars"])' \
  "$cars_json") ||
  { echo "launch.sh: cannot read mpog-plant --print-cars: $cars_json" >&2; exit 1; }
[[ $num_cars =~ ^[0-9]+$ && $num_cars -ge 2 ]] ||
  { echo "launch.sh: mpog-plant --print-cars gave $num_cars cars" >&2; exit 1; }
for k in ${strategy_of[@]+"${!strategy_of[@]}"}; do
  (( k < num_cars )) || { echo "launch.sh: --strategy/--ego/--other for car $k: the scenario has $num_cars cars (0 to $((num_cars - 1)))" >&2; exit 2; }
done
for f in ${faults[@]+"${faults[@]}"}; do
  IFS=: read -r fkind fsvc fa _ <<<"$f"
  fcar=$fa
  [[ $fkind == dds_blackout || $fkind == can_outage ]] && fcar=$fsvc
  [[ $fsvc == plant ]] || (( fcar < num_cars )) ||
    { echo "launch.sh: bad --fault '$f': car $fcar, but the scenario has $num_cars cars (0 to $((num_cars - 1)))" >&2; exit 2; }
done
export MPOG_DDS_DOMAIN
echo "launch.sh: DDS domain $MPOG_DDS_DOMAIN (watch the run live: mpog-monitor list --domain $MPOG_DDS_DOMAIN)" >&2
# The loopback bus's port, one per domain (so a claimed domain's run has a bus of its own): above
# the ephemeral ports (32768-60999) and the ports of the domains runs claim (10..209: below 59900).
if [[ -z "$can" ]]; then
  if [[ $MPOG_DDS_DOMAIN =~ ^[0-9]+$ ]]; then can="udp://239.0.0.1:$(( 61000 + 10#$MPOG_DDS_DOMAIN ))"
  else can="udp://239.0.0.1:$(( 21000 + $$ % 20000 ))"; fi  # the services refuse such a domain
fi
if [[ -z "$logs" ]]; then logs=$(mktemp -d /tmp/mpog-launch.XXXXXX); fi
mkdir -p "$logs"
: >"$logs/faults.jsonl"
cfg="$here/config"
if [[ $secure -eq 1 ]]; then
  # Every process finds its identity in this directory by its own name (carK-planner, plant, ...).
  "$here/security/make-pki.sh" "$logs/pki" --cars "$num_cars" 2>"$logs/make-pki.log" ||
    { echo "launch.sh: deploy/security/make-pki.sh failed ($logs/make-pki.log)" >&2; exit 1; }
  export MPOG_DDS_SECURITY_DIR="$logs/pki"
else
  unset MPOG_DDS_SECURITY_DIR
fi

# --hosts netns: the hosts, their addresses, the run's namespaces (docs/operations.md, "Hosts").
subnet_prefix=10.213.0  # /24, only ever configured inside this run's namespaces
run_id="r$$-$(printf %x "$EPOCHSECONDS")"
netns_all=()      # every namespace this run made, the LAN's last
declare -A ns_of addr_of lan_if_of  # host (plant, car0, ...) -> its namespace, its address, its veth on the LAN
host_names=(plant)
for (( k = 0; k < num_cars; k++ )); do host_names+=("car$k"); done
netns_down_done=0
netns_down() {  # idempotent: ends what is left in the run's namespaces, then removes them
  [[ $netns_down_done -eq 0 && ${#netns_all[@]} -gt 0 ]] || return 0
  netns_down_done=1
  local ns p left
  for _ in $(seq 60); do  # the services had SIGTERM (stop_all): up to 3 s to exit
    left=0
    for ns in "${netns_all[@]}"; do [[ -n $(ip netns pids "$ns" 2>/dev/null) ]] && left=1; done
    [[ $left -eq 0 ]] && break
    sleep 0.05
  done
  for ns in "${netns_all[@]}"; do
    for p in $(ip netns pids "$ns" 2>/dev/null); do kill -9 "$p" 2>/dev/null || true; done
  done
  for ns in "${netns_all[@]}"; do ip netns delete "$ns" 2>/dev/null || true; done
}
netns_fail() { echo "launch.sh: --hosts netns: $* failed" >&2; exit 1; }
if [[ $hosts == netns ]]; then
  command -v ip >/dev/null || { echo "launch.sh: --hosts netns needs iproute2's ip" >&2; exit 1; }
  # A run killed with SIGKILL could not remove its namespaces: those of launchers no longer alive
  # that hold no process any more are removed (a name carries its launcher's pid).
  for ns in $(ip netns list 2>/dev/null | awk '$1 ~ /^mpog-r[0-9]+-[0-9a-f]+-/ { print $1 }'); do
    p=${ns#mpog-r}; p=${p%%-*}
    if ! kill -0 "$p" 2>/dev/null && [[ -z $(ip netns pids "$ns" 2>/dev/null) ]]; then
      ip netns delete "$ns" 2>/dev/null || true
    fi
  done
  trap 'netns_down' EXIT
  trap 'exit 130' INT; trap 'exit 143' TERM; trap 'exit 129' HUP
  lan="mpog-$run_id-lan"
  ip netns add "$lan" || netns_fail "ip netns add $lan (as root?)"
  netns_all+=("$lan")
  ip -n "$lan" link add br0 type bridge || netns_fail "the bridge in $lan"
  ip -n "$lan" link set br0 up || netns_fail "ip -n $lan link set br0 up"
  for (( i = 0; i < ${#host_names[@]}; i++ )); do
    h=${host_names[$i]}
    ns="mpog-$run_id-$h"
    ip netns add "$ns" || netns_fail "ip netns add $ns"
    netns_all=("$ns" "${netns_all[@]}")
    ns_of[$h]=$ns
    if [[ $h == plant ]]; then addr_of[$h]=$subnet_prefix.1; else addr_of[$h]=$subnet_prefix.$(( 11 + ${h#car} )); fi
    # No IPv6 (its autoconfiguration would only add chatter to the counters).
    ip netns exec "$ns" sysctl -qw net.ipv6.conf.all.disable_ipv6=1 net.ipv6.conf.default.disable_ipv6=1 ||
      netns_fail "sysctl in $ns"
    # The pair is made inside the namespaces (never in the root one): eth0 on the host, vK on the LAN.
    lan_if_of[$h]=v$i
    ip -n "$lan" link add "v$i" type veth peer name eth0 netns "$ns" || netns_fail "the veth pair of $h"
    ip -n "$lan" link set "v$i" master br0 up || netns_fail "v$i to br0"
    ip -n "$ns" addr add "${addr_of[$h]}/24" dev eth0 || netns_fail "the address of $h"
    ip -n "$ns" link set lo up || netns_fail "lo up in $ns"
    ip -n "$ns" link set eth0 up || netns_fail "eth0 up in $ns"
  done
  host_specs=()
  for h in "${host_names[@]}"; do host_specs+=("$h=${addr_of[$h]}"); done
  python3 "$here/dds/hosts_profiles.py" "$here/dds/mpog_qos.xml" "$logs/dds_hosts.xml" \
    "${host_specs[@]}" || netns_fail "deploy/dds/hosts_profiles.py"
  export MPOG_DDS_PROFILES_FILE="$logs/dds_hosts.xml"
  echo "launch.sh: hosts: $(for h in "${host_names[@]}"; do printf '%s %s (%s); ' "$h" "${addr_of[$h]}" "${ns_of[$h]}"; done)" >&2
fi
# What runs a process on a host: nothing (loopback) or ip netns exec with the host's DDS profile.
on_host() {  # host -> the array on_host_cmd
  on_host_cmd=()
  [[ $hosts == netns ]] || return 0
  on_host_cmd=(ip netns exec "${ns_of[$1]}" env "MPOG_DDS_PARTICIPANT_PROFILE=host_$1")
}
# Car K's CAN: its tracker's URI and the plant's side of it (netns: port can_port_base + K).
can_port_base=20000
tracker_can=() plant_can=()
for (( k = 0; k < num_cars; k++ )); do
  if [[ $hosts == netns ]]; then
    port=$(( can_port_base + k ))
    tracker_can+=("udp://${addr_of[car$k]}:$port/${addr_of[plant]}:$port")
    plant_can+=("udp://${addr_of[plant]}:$port/${addr_of[car$k]}:$port")
  else
    tracker_can+=("$can") plant_can+=("$can")
  fi
done

services=()
strategy=()  # per car: the strategy option of its farm and planner (empty: the scenario's)
for (( k = 0; k < num_cars; k++ )); do
  services+=("ne_farm_$k" "planner_$k" "tracker_$k")
  strategy+=("${strategy_of[$k]:-}")
done
notify="$logs/notify"
mkdir -p "$notify"

declare -A pid restarts exits wd_kills restart_at started_at injected fault_at fault_kind fault_len
monitor_pid=""
plant_pid=""
listener_pid=""
stop_all() {
  for n in "${!pid[@]}"; do [[ -n ${pid[$n]} ]] && kill -TERM "${pid[$n]}" 2>/dev/null; done
  for p in $monitor_pid $plant_pid $listener_pid; do kill -TERM "$p" 2>/dev/null || true; done
}
us() { awk -v s="$1" 'BEGIN { printf "%d", s * 1e6 }'; }  # seconds → integer microseconds
# Network faults (--hosts netns; docs/operations.md, "Faults across hosts"): an nft table in the
# LAN's namespace filters what its bridge forwards. Per dds_blackout or can_outage fault J, a set
# cut_J of the LAN's veths (timeout flag) and two rules that drop the car's datagrams while its
# veth is in the set: from the car (iifname, "fJ_out") and to it (oifname, "fJ_in"). The fault is
# one element, the car's veth, added with a timeout of its length: the kernel ends it on time,
# whatever the launcher's latency. Nothing on the car's host changes (its services still reach
# each other, its sends succeed: the datagrams are lost on the wire). Starts and ends, and every
# other fault's injection, go to LOGS/faults.jsonl (the outcome's "faults", with each rule's
# counter: the datagrams it dropped).
net_kind=() net_car=() net_at=() net_len=() net_end=()
dds_port_lo="" dds_port_hi=""
fault_record() { printf '%s\n' "$1" >>"$logs/faults.jsonl"; }
t_rel() {  # microseconds since the plant's start -> seconds, 3 decimals, into $t_rel_s (no fork)
  printf -v t_rel_s '%d.%03d' $(($1 / 1000000)) $(($1 % 1000000 / 1000))
}
# nft in the LAN's namespace: nsenter joins its network namespace only (ip netns exec also
# remounts /sys: tens of ms more on a busy machine).
nft_lan() { nsenter --net="/run/netns/$lan" nft "$@"; }
net_match() {  # kind car -> what its rules match: the domain's UDP ports but the car's CAN link's, or those
  local port=$(( can_port_base + $2 ))
  if [[ $1 == dds_blackout ]]; then echo "udp dport $dds_port_lo-$dds_port_hi udp dport != $port"
  else echo "udp dport $port"; fi
}
net_failed=0
if [[ $hosts == netns ]]; then
  if [[ $MPOG_DDS_DOMAIN =~ ^[0-9]+$ ]]; then  # else the services refuse it, naming it
    dds_port_lo=$(( 7400 + 250 * MPOG_DDS_DOMAIN ))  # Fast DDS's ports of a domain: PB + DG * domain + 0..249
    dds_port_hi=$(( dds_port_lo + 249 ))
  fi
  rules="" j=0
  for f in ${faults[@]+"${faults[@]}"}; do
    IFS=: read -r fkind fsvc _ <<<"$f"
    [[ $fkind == dds_blackout || $fkind == can_outage ]] || continue
    m=$(net_match "$fkind" "$fsvc")
    rules+="  set cut_$j { type ifname; flags timeout; }
  chain forward_$j { type filter hook forward priority $j; policy accept;
    iifname @cut_$j $m counter drop comment \"f${j}_out\"
    oifname @cut_$j $m counter drop comment \"f${j}_in\"
  }
"
    j=$((j + 1))
  done
  if [[ -n $rules ]]; then
    printf 'table bridge mpog_faults {\n%s}\n' "$rules" | nft_lan -f - 2>>"$logs/nft.log" ||
      { echo "launch.sh: the faults' nft table in $lan failed ($logs/nft.log)" >&2; exit 1; }
  fi
fi
net_fault_start() {  # index j: car K's veth into cut_j for the fault's length
  local j=$1 k=${net_car[$1]} t0 t1 ms
  ms=$(( $(us "${net_len[$j]}") / 1000 ))
  t0=$(( ${EPOCHREALTIME/./} - t_release ))
  if ! nft_lan add element bridge mpog_faults "cut_$j" "{ \"${lan_if_of[car$k]}\" timeout ${ms}ms }" 2>>"$logs/nft.log"; then
    note "fault: ${net_kind[$j]} car $k could not be made (nft; $logs/nft.log)"
    net_failed=1
    return 0
  fi
  t1=$(( ${EPOCHREALTIME/./} - t_release ))
  net_end[$j]=$(( t_release + t1 + ms * 1000 ))
  t_rel "$t1"
  note "fault: ${net_kind[$j]} car $k for ${net_len[$j]} s (t = $t_rel_s s; the LAN bridge drops $(net_match "${net_kind[$j]}" "$k") to and from ${lan_if_of[car$k]})"
  local s e l
  t_rel "$t1"; s=$t_rel_s; t_rel $(( t1 + ms * 1000 )); e=$t_rel_s; t_rel $(( t1 - t0 )); l=$t_rel_s
  # start_s: the element was in place (the command returned); end_s: its timeout from then (the
  # cut ends at most start_latency_s earlier, when the element went in).
  fault_record "{\"fault\":\"${net_kind[$j]}:$k\",\"kind\":\"${net_kind[$j]}\",\"car\":$k,\"index\":$j,\"start_s\":$s,\"end_s\":$e,\"start_latency_s\":$l}"
}
trap 'stop_all; netns_down' EXIT
restart_us=$(us "$restart_sec")
watchdog_us=$(us "$watchdog_sec")
start_timeout_us=90000000  # systemd's default TimeoutStartSec (the units do not set it)
# The units' RestartPreventExitStatus=: a usage or configuration error (cli/exit_codes.h,
# kExitUsage) is not restarted, the same config would fail again.
usage_exit=$(sed -n 's/^inline constexpr int kExitUsage = \([0-9]*\);$/\1/p' "$root/cli/exit_codes.h")
[[ $usage_exit =~ ^[0-9]+$ ]] || { echo "launch.sh: no kExitUsage in $root/cli/exit_codes.h" >&2; exit 1; }
start_service() {  # name: ne_farm_K, planner_K or tracker_K
  local n=$1 kind=${1%_*} car=${1##*_}
  local cmd=()
  case "$kind" in
    ne_farm) cmd=("$bin/mpog-ne-farm" --config "$cfg/ne_farm.conf" --car "$car") ;;
    planner) cmd=("$bin/mpog-planner" --config "$cfg/planner.conf" --car "$car"
                  --plan_delay_ms "$plan_delay_ms") ;;
    tracker) cmd=("$bin/mpog-tracker" --config "$cfg/tracker.conf" --car "$car"
                  --can "${tracker_can[$car]}" --command_delay_ms "$command_delay_ms") ;;
  esac
  on_host "car$car"
  cmd+=(--scenario "$scenario")
  if [[ $kind != tracker && -n ${strategy[$car]} ]]; then cmd+=(--strategy "${strategy[$car]}"); fi
  rm -f "$notify/$n.alive"
  NOTIFY_SOCKET="$notify/$n.sock" WATCHDOG_USEC=$watchdog_us \
    ${on_host_cmd[@]+"${on_host_cmd[@]}"} "${cmd[@]}" >>"$logs/$n.log" 2>&1 &
  pid[$n]=$!
  started_at[$n]=${EPOCHREALTIME/./}
}

python3 "$here/notify_listen.py" "$notify" "${services[@]}" >"$logs/notify_listen.log" 2>&1 &
listener_pid=$!
for _ in $(seq 100); do [[ -e $notify/listening ]] && break; sleep 0.05; done
[[ -e $notify/listening ]] || { echo "launch.sh: the notify listener did not start ($logs/notify_listen.log)" >&2; exit 1; }

on_host plant
${on_host_cmd[@]+"${on_host_cmd[@]}"} "$bin/mpog-monitor" --config "$cfg/monitor.conf" --scenario "$scenario" --duration_s "$duration" \
  --end_after_merged_s "$end_after_merged" --out "$logs/outcome.json" >"$logs/monitor.log" 2>&1 &
monitor_pid=$!
# With --secure the processes start 0.3 s apart: Fast DDS 2.9.1's handshake between two
# participants that start within milliseconds of each other sometimes never completes (no error;
# the pair never matches: 3 of 7 runs had such a pair, 0 of 10 with the gap; docs/operations.md,
# "DDS Security").
start_gap=0
[[ $secure -eq 1 ]] && start_gap=0.3
for n in "${services[@]}"; do
  restarts[$n]=0; exits[$n]=""; wd_kills[$n]=0; restart_at[$n]=""; injected[$n]=0; fault_at[$n]=""
  sleep "$start_gap"
  start_service "$n"
done
sleep 1.5  # discovery (announcements every 250 ms) and the first cold solves' set-up
plant_start=()
for (( k = 0; k < num_cars; k++ )); do plant_start+=(--car "$k:${plant_can[$k]}"); done  # loopback: one bus
# The cars stay at their starts until every reader of the state (each car's farm, planner and
# tracker, the monitor) has matched the plant: with --secure each is a handshake first (~1 s in
# Release; over 10 s for the sanitized build on a busy machine); then, publishing their held
# states, until each car's VESC has a motor command. The matched count alone can be fooled (any
# other reader of the state counts: stack_secure's rogue replay did), the commands cannot. At most
# 25 s together: within the monitor's 30 s for a first state of every car.
plant_start+=(--wait-readers $(( 3 * num_cars + 1 )) --wait-commands --wait-timeout-s 25)
on_host plant
[[ -n $start_distance ]] && plant_start+=(--start-distance-m "$start_distance")
[[ -n $start_speed ]] && plant_start+=(--start-speed-mps "$start_speed")
${on_host_cmd[@]+"${on_host_cmd[@]}"} "$bin/mpog-plant" --scenario "$scenario" --seed "$seed" \
  ${plant_start[@]+"${plant_start[@]}"} --duration-s "$(awk -v d="$duration" 'BEGIN { print d + 2 }')" --stats \
  --trace "$logs/plant_trace.csv" >"$logs/plant.log" 2>&1 &
plant_pid=$!
t_plant=${EPOCHREALTIME/./}
note() {
  local t=$(( ${EPOCHREALTIME/./} - t_plant ))
  printf 'launch.sh: %d.%02d s: %s\n' $((t / 1000000)) $((t % 1000000 / 10000)) "$*" >&2
}

# Faults, each at its time after the plant released the cars (its log's "...: starting", the
# plant trace's t = 0): until then their times are offsets, made absolute by arm_faults.
plant_kill_at=""
for f in ${faults[@]+"${faults[@]}"}; do
  IFS=: read -r fkind fsvc fa fb fc <<<"$f"
  if [[ $fsvc == plant ]]; then
    plant_kill_at=$fa
    continue
  fi
  if [[ $fkind == dds_blackout || $fkind == can_outage ]]; then
    net_kind+=("$fkind") net_car+=("$fsvc") net_at+=("$(us "$fa")") net_len+=("$fb")
    net_end+=("")
    continue
  fi
  n="${fsvc}_$fa"
  injected[$n]=1
  fault_at[$n]=$(us "$fb")
  fault_kind[$n]=$fkind
  fault_len[$n]=${fc:-0}
done
t_release=""
arm_faults() {  # once the plant's log says it released the cars
  local line rem
  line=$(grep -m 1 -- ': starting' "$logs/plant.log" 2>/dev/null) || return 0
  # "[YYYY-MM-DD HH:MM:SS.mmm] [info] 7 VehicleState readers matched after 1.275 s: starting"
  t_release=$(date -d "${line:1:23}" +%s%6N 2>/dev/null) || t_release=${EPOCHREALTIME/./}
  t_rel $(( t_release - t_plant ))
  note "the plant released the cars at $t_rel_s s (fault times count from here: the trace's t = 0)"
  for n in "${services[@]}"; do
    [[ -n ${fault_at[$n]} ]] && fault_at[$n]=$(( t_release + fault_at[$n] ))
  done
  for j in "${!net_kind[@]}"; do net_at[$j]=$(( t_release + net_at[$j] )); done
  if [[ -n $plant_kill_at ]]; then
    rem=$(( t_release + $(us "$plant_kill_at") - ${EPOCHREALTIME/./} ))
    (( rem > 0 )) || rem=0
    ( sleep "$(( rem / 1000000 )).$(printf %06d $(( rem % 1000000 )))"; note "fault: kill -9 the plant"
      kill -9 "$plant_pid" 2>/dev/null || true ) &
    fault_record "{\"fault\":\"kill:plant\",\"kind\":\"kill\",\"start_s\":$plant_kill_at,\"end_s\":null}"
  fi
}

# Supervision until the monitor ends the run (duration, every car merged, or its own limits). Integer
# microseconds from $EPOCHREALTIME: the loop forks only for the keep-alive files' times.
plant_died=0
tick=0
while kill -0 "$monitor_pid" 2>/dev/null; do
  sleep 0.05
  tick=$((tick + 1))
  now=${EPOCHREALTIME/./}
  if [[ -z $t_release ]]; then arm_faults; fi
  if ! kill -0 "$plant_pid" 2>/dev/null; then
    prc=0; wait "$plant_pid" || prc=$?
    note "the plant exited ($prc) before the run ended: ending the run"
    plant_died=1
    plant_pid=""
    break
  fi
  for j in "${!net_kind[@]}"; do
    [[ -n $t_release ]] || break
    if [[ -n ${net_at[$j]} && $now -ge ${net_at[$j]} ]]; then net_at[$j]=""; net_fault_start "$j"; fi
    if [[ -n ${net_end[$j]} && $now -ge ${net_end[$j]} ]]; then  # the kernel ended it: the log says so
      net_end[$j]=""; t_rel $(( now - t_release ))
      note "fault end: ${net_kind[$j]} car ${net_car[$j]} (its element's timeout; logged at $t_rel_s s)"
    fi
  done
  for n in "${services[@]}"; do
    if [[ -n $t_release && -n ${fault_at[$n]} && $now -ge ${fault_at[$n]} ]]; then
      fault_at[$n]=""
      t_rel $(( now - t_release )); t0=$t_rel_s
      if [[ ${fault_kind[$n]} == kill ]]; then
        note "fault: kill -9 $n (t = $t0 s)"; kill -9 "${pid[$n]}" 2>/dev/null || true
        fault_record "{\"fault\":\"kill:$n\",\"kind\":\"kill\",\"start_s\":$t0,\"end_s\":null}"
      else
        note "fault: SIGSTOP $n for ${fault_len[$n]} s (t = $t0 s)"; kill -STOP "${pid[$n]}" 2>/dev/null || true
        ( sleep "${fault_len[$n]}"; kill -CONT "${pid[$n]}" 2>/dev/null || true; note "fault end: SIGCONT $n" ) &
        fault_record "{\"fault\":\"stop:$n\",\"kind\":\"stop\",\"start_s\":$t0,\"end_s\":$(awk -v a="$t0" -v l="${fault_len[$n]}" 'BEGIN { printf "%.3f", a + l }')}"
      fi
    fi
    if [[ -n ${restart_at[$n]} ]]; then
      if [[ $now -ge ${restart_at[$n]} ]]; then
        restart_at[$n]=""
        restarts[$n]=$(( ${restarts[$n]} + 1 ))
        note "restarting $n (restart ${restarts[$n]})"
        start_service "$n"
      fi
      continue
    fi
    [[ -n ${pid[$n]} ]] || continue
    if ! kill -0 "${pid[$n]}" 2>/dev/null; then
      rc=0; wait "${pid[$n]}" || rc=$?
      exits[$n]="${exits[$n]}${exits[$n]:+,}$rc"
      pid[$n]=""
      if [[ $restart == on-failure && $rc -eq $usage_exit ]]; then
        note "$n exited with $rc, a usage or configuration error: not restarted, as the units' RestartPreventExitStatus= (log: $logs/$n.log)"
      elif [[ $restart == on-failure && $rc -ne 0 ]]; then
        note "$n exited with $rc; restarting in $restart_sec s (log: $logs/$n.log)"
        restart_at[$n]=$(( now + restart_us ))
      else
        note "$n exited with $rc (log: $logs/$n.log)"
      fi
      continue
    fi
    # The sd_notify watchdog as systemd judges it: until READY=1, TimeoutStartSec (its default,
    # 90 s); from READY=1 on, WatchdogSec= since the last READY=1 / WATCHDOG=1. Every 0.25 s.
    (( tick % 5 == 0 )) || continue
    last=${started_at[$n]}
    limit=$start_timeout_us
    why="sent no READY=1 within $(( start_timeout_us / 1000000 )) s"
    if [[ -e $notify/$n.alive ]]; then
      m=$(stat -c %.6Y "$notify/$n.alive" 2>/dev/null) && last=${m/./}
      (( last >= started_at[$n] )) || last=${started_at[$n]}
      limit=$watchdog_us
      why="sent no WATCHDOG=1 for $watchdog_sec s"
    fi
    if (( now - last > limit )); then
      note "$n $why: SIGABRT, then SIGKILL"
      wd_kills[$n]=$(( ${wd_kills[$n]} + 1 ))
      kill -ABRT "${pid[$n]}" 2>/dev/null || true
      kill -CONT "${pid[$n]}" 2>/dev/null || true  # a stopped process acts on SIGABRT only when continued
      ( sleep 0.5; kill -9 "${pid[$n]}" 2>/dev/null || true ) &
      started_at[$n]=$now
    fi
  done
done

# A network fault still on when the run ends goes with the LAN's namespace; one not yet begun
# never was. The rules' counters (the datagrams each dropped) go into the outcome's "faults".
for j in "${!net_kind[@]}"; do
  [[ -z ${net_end[$j]} ]] || note "fault: ${net_kind[$j]} car ${net_car[$j]} still on at the run's end"
  [[ -z ${net_at[$j]} ]] || note "fault: ${net_kind[$j]} car ${net_car[$j]} not injected: the run ended first"
done
if [[ ${#net_kind[@]} -gt 0 ]]; then
  nft_lan -j list table bridge mpog_faults >"$logs/nft_counters.json" 2>>"$logs/nft.log" || net_failed=1
fi
monitor_rc=0
if [[ $plant_died -eq 1 ]]; then
  # The monitor notices the silence itself (state_silence_s); give it that long, then stop it.
  for _ in $(seq 100); do kill -0 "$monitor_pid" 2>/dev/null || break; sleep 0.05; done
  kill -TERM "$monitor_pid" 2>/dev/null || true
fi
wait "$monitor_pid" || monitor_rc=$?
failed=0
for n in "${services[@]}"; do
  [[ -n ${pid[$n]} ]] && kill -TERM "${pid[$n]}" 2>/dev/null || true
done
[[ -n $plant_pid ]] && kill -TERM "$plant_pid" 2>/dev/null || true
for n in "${services[@]}"; do
  [[ -n ${pid[$n]} ]] || continue
  rc=0
  wait "${pid[$n]}" || rc=$?
  # A service restarted just before the end can meet the SIGTERM before its handler exists (still
  # loading its libraries): killed by the signal we sent, not a failure.
  if [[ $rc -eq 143 && $(( ${EPOCHREALTIME/./} - ${started_at[$n]} )) -lt 2000000 ]]; then
    echo "launch.sh: $n (restarted $(( (${EPOCHREALTIME/./} - ${started_at[$n]}) / 1000 )) ms before the end) stopped by SIGTERM during its start-up" >&2
    rc=0
  fi
  if [[ $rc -ne 0 ]]; then
    echo "launch.sh: $n exited with $rc at the end (log: $logs/$n.log)" >&2
    failed=1
  fi
done
for n in "${services[@]}"; do
  # A service that died without an injected fault is a failure of the run.
  if [[ -n ${exits[$n]} && ${injected[$n]} -eq 0 ]]; then
    echo "launch.sh: $n exited during the run (${exits[$n]}; log: $logs/$n.log)" >&2
    failed=1
  fi
done
[[ $net_failed -eq 0 ]] || { echo "launch.sh: a network fault could not be injected or its counters read ($logs/nft.log)" >&2; failed=1; }
if [[ -n $plant_pid ]]; then
  rc=0; wait "$plant_pid" || rc=$?
  [[ $rc -eq 0 ]] || { echo "launch.sh: mpog-plant exited with $rc (log: $logs/plant.log)" >&2; failed=1; }
fi
kill -TERM "$listener_pid" 2>/dev/null || true
wait "$listener_pid" 2>/dev/null || true
# The hosts as the outcome reports them: with netns each host's address and its veth's counters
# (read before the namespaces go).
hosts_json="{\"mode\":\"$hosts\"}"
if [[ $hosts == netns ]]; then
  links=()
  for h in "${host_names[@]}"; do
    links+=("$h" "${addr_of[$h]}" "$(ip -n "${ns_of[$h]}" -j -s link show dev eth0 2>/dev/null || echo '[]')")
  done
  hosts_json=$(python3 - "$run_id" "$subnet_prefix.0/24" "${links[@]}" <<'PY'
import json, sys
run_id, subnet, rest = sys.argv[1], sys.argv[2], sys.argv[3:]
out = {"mode": "netns", "run_id": run_id, "subnet": subnet, "hosts": {}}
for i in range(0, len(rest), 3):
    name, addr, link = rest[i], rest[i + 1], json.loads(rest[i + 2] or "[]")
    st = (link[0].get("stats64") if link else None) or {}
    out["hosts"][name] = {"address": addr,
                          "rx_bytes": st.get("rx", {}).get("bytes"),
                          "tx_bytes": st.get("tx", {}).get("bytes"),
                          "rx_packets": st.get("rx", {}).get("packets"),
                          "tx_packets": st.get("tx", {}).get("packets"),
                          "rx_multicast": st.get("rx", {}).get("multicast")}
print(json.dumps(out, separators=(",", ":")))
PY
  ) || hosts_json="{\"mode\":\"netns\",\"error\":\"counters not read\"}"
  netns_down
fi
trap - EXIT INT TERM HUP
if [[ ! -s "$logs/outcome.json" ]]; then
  echo "launch.sh: the monitor wrote no outcome ($monitor_rc; log: $logs/monitor.log)" >&2
  exit 1
fi
# The supervision's record goes into the outcome: exits, watchdog kills and restarts per service.
sup="{"
for n in "${services[@]}"; do
  sup+="\"$n\":{\"exits\":[${exits[$n]}],\"watchdog_kills\":${wd_kills[$n]},\"restarts\":${restarts[$n]}},"
done
sup+="\"plant_died\":$([[ $plant_died -eq 1 ]] && echo true || echo false)}"
python3 - "$logs/outcome.json" "$sup" "$logs/plant.log" "$num_cars" "$secure" "$hosts_json" \
  "${plant_can[@]}" <<'PY'
import json, os, re, sys
path, sup, plant_log, num_cars = sys.argv[1], json.loads(sys.argv[2]), sys.argv[3], int(sys.argv[4])
o = json.load(open(path))
o["secure"] = sys.argv[5] == "1"
d = os.environ["MPOG_DDS_DOMAIN"]
o["dds_domain"] = int(d) if d.isdigit() else d
hosts = json.loads(sys.argv[6])
# The frames the plant exchanged on each car's bus (mpog-plant --stats: "bus URI: rx N, tx M, ...").
bus_frames = {}
try:
    for line in open(plant_log, errors="replace"):
        m = re.search(r"bus (\S+): rx (\d+), tx (\d+)", line)
        if m:
            bus_frames[m.group(1)] = (int(m.group(2)), int(m.group(3)))
except OSError:
    pass
if "hosts" in hosts:
    for k, uri in enumerate(sys.argv[7:]):
        rx, tx = bus_frames.get(uri, (None, None))
        hosts["hosts"].setdefault(f"car{k}", {}).update(
            {"can": uri, "plant_can_rx_frames": rx, "plant_can_tx_frames": tx})
o["hosts"] = hosts
# VESC timeouts seen on the bus: the plant's emulated VESCs log each one (mpog-plant's events),
# counted while the monitor recorded (after it the services are being stopped).
timeouts = {}
try:
    for line in open(plant_log, errors="replace"):
        m = re.search(r"t=([0-9.]+) s event timeout_engaged: car (\d+)", line)
        if m and float(m.group(1)) <= (o.get("duration_s") or 0.0) + 0.1:
            timeouts[int(m.group(2))] = timeouts.get(int(m.group(2)), 0) + 1
except OSError:
    pass
for k, c in enumerate(o.get("cars", [])):
    c["vesc_timeouts"] = timeouts.get(k, 0)
o["supervision"] = sup
# The faults as injected: kind, start and end (s after the plant's start), datagrams dropped.
try:
    o["faults"] = [json.loads(l) for l in open(plant_log.rsplit("/", 1)[0] + "/faults.jsonl")
                   if l.strip()]
except (OSError, ValueError):
    o["faults"] = None
# The network faults' rules' counters (nft -j list of the LAN's table, "fJ_in" / "fJ_out").
counters = {}
try:
    for item in json.load(open(plant_log.rsplit("/", 1)[0] + "/nft_counters.json"))["nftables"]:
        rule = item.get("rule")
        if rule and rule.get("comment"):
            for ex in rule["expr"]:
                if "counter" in ex:
                    counters[rule["comment"]] = ex["counter"]["packets"]
except (OSError, ValueError, KeyError):
    pass
for f in o["faults"] or []:
    if "index" in f:
        f["dropped_in"] = counters.get(f"f{f['index']}_in")
        f["dropped_out"] = counters.get(f"f{f['index']}_out")
incidents = list(o.get("incidents", []))
for name, s in sup.items():
    if name == "plant_died":
        continue
    if s["exits"]: incidents.append(f"{name} exited ({', '.join(map(str, s['exits']))})")
    if s["watchdog_kills"]: incidents.append(f"{name} stopped answering its watchdog")
    if s["restarts"]: incidents.append(f"{name} restarted {s['restarts']}x")
if sup["plant_died"]: incidents.append("the plant died")
# Every car of the scenario ran a stack: one the outcome does not hold was not recorded.
for k in range(len(o.get("cars", [])), num_cars):
    incidents.append(f"car {k}: not in the outcome ({len(o.get('cars', []))} of {num_cars} cars)")
causes = {2: "stale plan", 4: "no fresh state"}
for k, c in enumerate(o.get("cars", [])):
    if c.get("watchdog_stops"):
        incidents.append(f"car {k}: {c['watchdog_stops']} watchdog stop(s), last cause "
                         f"{causes.get(c['last_stop_cause'], c['last_stop_cause'])}, "
                         f"{c['resumes']} resumed")
    if c.get("plan_seq_regressions"):
        incidents.append(f"car {k}: {c['plan_seq_regressions']} plan(s) out of sequence "
                         "(a restarted planner or a second plan writer)")
    if c.get("vesc_timeouts"):
        incidents.append(f"car {k}: its VESC timed out {c['vesc_timeouts']}x (no motor command "
                         "for the VESC's timeout: a silent tracker)")
    if c.get("foreign_plans"):
        incidents.append(f"car {k}: {c['foreign_plans']} plan(s) from a second writer, dropped")
    if c.get("safety_overrides"):
        incidents.append(f"car {k}: the safety layer braked {c['safety_overrides']}x")
    if c.get("skewed_samples"):
        incidents.append(f"car {k}: {c['skewed_samples']} sample(s) stamped beyond the declared "
                         "clock skew")
    last, dur = c.get("last_tracker_status_s"), o.get("duration_s") or 0.0
    if last is None or last < dur - 0.5:
        incidents.append(f"car {k}: no TrackerStatus after {last} s (run {dur} s)")
if o.get("ended"): incidents.append(f"the recording ended by {o['ended']}")
o["incidents"] = incidents
o["clean"] = bool(o["success"]) and not incidents
json.dump(o, open(path, "w"), separators=(",", ":"))
PY
cat "$logs/outcome.json"
echo
echo "launch.sh: logs in $logs" >&2
if [[ $plant_died -eq 1 ]]; then
  echo "launch.sh: FAILED: the plant died during the run (log: $logs/plant.log)" >&2
  exit 1
fi
if [[ $monitor_rc -ne 0 ]]; then
  echo "launch.sh: the monitor failed ($monitor_rc; log: $logs/monitor.log)" >&2
  exit 1
fi
exit $failed
