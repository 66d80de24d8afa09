#!/bin/busybox sh
# /init of the tiny initramfs that run-in-guest.sh boots (busybox ash, PID 1 in the qemu guest).
# Loads the virtio/9p/overlay modules, mounts the host root read-only (9p) under a tmpfs overlay,
# mounts the writable results share, loads the CAN modules and chroots into the host root to run
# guest-run.sh (host bash), then powers off. Every failure powers off too: the host then reports
# the failure with the tail of the serial console.
/bin/busybox mkdir -p /bin /proc /sys /dev
/bin/busybox --install -s /bin
export PATH=/bin

mount -t devtmpfs devtmpfs /dev
exec </dev/console >/dev/console 2>&1
mount -t proc proc /proc
mount -t sysfs sysfs /sys

say() { echo "mpog-guest: $*"; }
off() { sync; poweroff -f; sleep 5; }   # panic=-1 + qemu -no-reboot also stop qemu if init dies
fail() {
  say "FAILED: $*"
  if [ -n "$R" ]; then echo "$*" >"$R/guest-error"; fi
  off
}
mark() { read -r up _ </proc/uptime; echo "$1 $up" >>"$R/timing"; }
R=""   # where the results share is mounted, once it is

for m in $(cat /modules/order); do
  insmod "/modules/$m" || fail "insmod $m"
done

# The results share (writable): guest.conf from the host, rc/stdout/stderr/timing back to it.
p9="trans=virtio,version=9p2000.L,msize=512000"
mkdir -p /results
mount -t 9p -o "$p9" results /results || fail "mount of the 9p results share"
R=/results
mark modules
. /results/guest.conf || fail "no guest.conf in the results share"

# The host root, read-only, under a tmpfs overlay: host binaries run unchanged, writes stay here.
mkdir -p /lower /rw /newroot
mount -t 9p -o "$p9,ro,cache=$MPOG_ROOT_CACHE" hostroot /lower || fail "mount of the 9p host root"
mount -t tmpfs -o mode=0755 tmpfs /rw || fail "tmpfs for the overlay"
mkdir -p /rw/upper /rw/work
mount -t overlay overlay -o lowerdir=/lower,upperdir=/rw/upper,workdir=/rw/work /newroot \
  || fail "overlay of the host root"
mkdir -p /newroot/mpog-results
mount --move /results /newroot/mpog-results || fail "moving the results share into the new root"
R=/newroot/mpog-results

mount -t proc proc /newroot/proc || fail "proc in the new root"
mount -t sysfs sysfs /newroot/sys || fail "sysfs in the new root"
mount -t devtmpfs devtmpfs /newroot/dev || fail "devtmpfs in the new root"
mkdir -p /newroot/dev/pts /newroot/dev/shm
mount -t devpts -o gid=5,mode=620,ptmxmode=666 devpts /newroot/dev/pts || fail "devpts in the new root"

# The guest kernel's modules, from the extracted tree (before /tmp is covered: the build tree may be
# under it). Bound to /lib/modules/<release> so that the kernel's own autoloading works too.
KMODS="/newroot$MPOG_KROOT/lib/modules/$MPOG_KVER"
[ -d "$KMODS" ] || fail "no guest modules at $MPOG_KROOT/lib/modules/$MPOG_KVER"
mkdir -p "/newroot/lib/modules/$MPOG_KVER"
mount --bind "$KMODS" "/newroot/lib/modules/$MPOG_KVER" || fail "bind of the guest modules"
chroot /newroot /sbin/modprobe -a $MPOG_CAN_MODULES || fail "modprobe $MPOG_CAN_MODULES"

# Writable scratch the tests need (Fast DDS uses /dev/shm and /run; tests use /tmp). Entries of the
# host's /tmp that the command needs (its working directory, the build tree, arguments under /tmp)
# stay visible: bound back over the fresh /tmp from the overlay's view of the host /tmp.
if [ "$MPOG_TMP_BIND_COUNT" -gt 0 ]; then
  mkdir -p /hosttmp
  mount --bind /newroot/tmp /hosttmp || fail "bind of the host /tmp"
fi
for spec in /tmp:1777 /dev/shm:1777 /run:0755; do
  mount -t tmpfs -o "mode=${spec#*:}" tmpfs "/newroot${spec%%:*}" || fail "tmpfs on ${spec%%:*}"
done
i=0
while [ "$i" -lt "$MPOG_TMP_BIND_COUNT" ]; do
  eval "name=\$MPOG_TMP_BIND_$i"
  if [ -d "/hosttmp/$name" ]; then mkdir -p "/newroot/tmp/$name"; else : >"/newroot/tmp/$name"; fi
  mount --bind "/hosttmp/$name" "/newroot/tmp/$name" || fail "bind of the host's /tmp/$name"
  i=$((i + 1))
done
i=0
while [ "$i" -lt "$MPOG_RW_COUNT" ]; do
  eval "dir=\$MPOG_RW_$i"
  mkdir -p "/newroot$dir"
  mount -t 9p -o "$p9" "rw$i" "/newroot$dir" || fail "mount of the writable share $dir"
  i=$((i + 1))
done

# A backstop behind the command's own timeout (guest-run.sh): power off whatever happens.
( sleep "$MPOG_WATCHDOG_S"; say "watchdog: no result after ${MPOG_WATCHDOG_S} s, powering off"
  echo "guest watchdog fired after ${MPOG_WATCHDOG_S} s" >"$R/guest-error"; off ) &
mark mounted
chroot /newroot /usr/bin/env -i PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin \
  HOME=/root /bin/bash /mpog-results/guest-run.sh
say "guest-run.sh exited with $?; powering off"
off
