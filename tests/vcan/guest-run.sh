#!/bin/bash
# Second stage inside the qemu guest, run by guest-init.sh with the host's bash, chrooted into the
# overlaid host root. Brings up loopback and the vcan interfaces, runs the command (job.sh, written
# by run-in-guest.sh) under a timeout and writes its exit code, stdout and stderr into the results
# share. A copy of this file is placed in the results share, so it works whatever the host /tmp.
set -u
R=/mpog-results
# shellcheck source=/dev/null
. "$R/guest.conf"

fail() {
  echo "mpog-guest: FAILED: $*" >&2
  echo "$*" >"$R/guest-error"
  exit 1
}
mark() { local up _; read -r up _ </proc/uptime; echo "$1 $up" >>"$R/timing"; }

# Loopback (and eth0 with run-in-guest.sh --net, below). Multicast over lo as well, so DDS
# discovery, which multicasts to 239.255.0.1, works between processes of this guest.
ip link set lo up || fail "ip link set lo up"
ip link set lo multicast on 2>/dev/null || true
ip route add 224.0.0.0/4 dev lo 2>/dev/null || true

# run-in-guest.sh --net: the virtio network card (its host end a tap in the caller's namespace) as
# eth0 at the given address, IPv4 only (no IPv6 autoconfiguration chatter on the link).
if [ -n "${MPOG_NET_ADDR:-}" ]; then
  modprobe virtio_net || fail "modprobe virtio_net"
  ip link show dev eth0 >/dev/null 2>&1 || fail "--net: no eth0 after modprobe virtio_net"
  sysctl -qw net.ipv6.conf.all.disable_ipv6=1 net.ipv6.conf.default.disable_ipv6=1 2>/dev/null || true
  ip addr add "$MPOG_NET_ADDR" dev eth0 || fail "ip addr add $MPOG_NET_ADDR dev eth0"
  ip link set eth0 up || fail "ip link set eth0 up"
fi

k=0
while [ "$k" -lt "$MPOG_NVCAN" ]; do
  ip link add dev "vcan$k" type vcan || fail "ip link add dev vcan$k type vcan"
  ip link set up "vcan$k" || fail "ip link set up vcan$k"
  k=$((k + 1))
done
mark ready

# The command: its own process group under timeout(1); TERM at the limit, KILL 5 s later.
timeout --kill-after=5 "$MPOG_TIMEOUT_S" /bin/bash "$R/job.sh" </dev/null >"$R/stdout" 2>"$R/stderr"
rc=$?
mark end
echo "$rc" >"$R/rc.tmp" && mv "$R/rc.tmp" "$R/rc"
sync
exit 0
