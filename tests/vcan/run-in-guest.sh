#!/usr/bin/env bash
# Runs a command where real kernel vcan interfaces exist.
#
#   tests/vcan/run-in-guest.sh [options] -- COMMAND [ARG...]
#
#   --setup-vcan N    create and bring up vcan0..vcan(N-1) before the command (default 0)
#   --timeout S       the command's time limit in seconds (default 300); exit code 124 on expiry
#   --boot-timeout S  guest only: what the boot and power-off may add to S before the host kills
#                     qemu (default 90; boots take ~4 s idle, ~10-20 s on a busy machine)
#   --build-dir DIR   build tree holding vcan-kernel/ and vcan-guest/ (default $MPOG_VCAN_BUILD_DIR,
#                     else <repo>/build); the kernel is prepared there on first use
#   --guest           always boot the guest, even when the host kernel has vcan
#   --native          never boot the guest (fail when the host kernel cannot create vcan)
#   --rw DIR          also make host directory DIR writable in the guest, at the same path (repeatable)
#   --mem MB          guest memory (default 2048)       --smp N   guest CPUs (default: host CPUs, max 4)
#   --keep            keep the run directory (console log, results) even on success
#   --quiet           no timing line on stderr
#   --net tap:NS:IFNAME:ADDR/LEN
#                     guest only: a virtio network card, its host end the existing tap device IFNAME
#                     in network namespace NS (qemu runs inside NS), the guest's eth0 at ADDR/LEN
#                     (IPv4). The caller creates NS and the tap and removes them. Default: no card
#
# Bad options or values are usage errors: a message naming the value, exit 2.
# If the host kernel can create vcan interfaces (`ip link add dev vcp<pid> type vcan` works, which
# needs root), the command runs natively: the interfaces are created (existing ones are reused),
# the command runs, and the interfaces this script created are deleted. Otherwise (this machine:
# CONFIG_CAN unset) Debian's kernel boots under qemu (TCG) with a busybox initramfs, the host root
# shared read-only under a tmpfs overlay, and the command runs there as root, in the same working
# directory and environment, with stdin /dev/null. Its stdout and stderr are printed after the
# guest powers off; the exit code is the command's. Harness failures (boot, setup, host timeout)
# print the console tail and exit 125. MPOG_VCAN_MODE=auto|guest|native sets the default mode.
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck source=common.sh
. "$here/common.sh"
harness_fail() { echo "run-in-guest: error: $*" >&2; exit 125; }
usage_fail() { echo "run-in-guest: usage error: $*" >&2; exit 2; }

nvcan=0
timeout_s=300
boot_timeout_s="${MPOG_VCAN_BOOT_TIMEOUT_S:-90}"
build_dir="${MPOG_VCAN_BUILD_DIR:-}"
mode="${MPOG_VCAN_MODE:-auto}"
mem_mb=2048
smp="$(nproc 2>/dev/null || echo 1)"
[ "$smp" -le 4 ] || smp=4
keep=0
quiet=0
rw_dirs=()
is_uint() { [[ "$1" =~ ^[0-9]+$ ]]; }
need_arg() { [ $# -ge 2 ] || usage_fail "$1 needs a value"; }
net=""

while [ $# -gt 0 ]; do
  case "$1" in
    --setup-vcan) need_arg "$@"; nvcan="$2"; shift 2 ;;
    --timeout) need_arg "$@"; timeout_s="$2"; shift 2 ;;
    --boot-timeout) need_arg "$@"; boot_timeout_s="$2"; shift 2 ;;
    --build-dir) need_arg "$@"; build_dir="$2"; shift 2 ;;
    --rw) need_arg "$@"; rw_dirs+=("$2"); shift 2 ;;
    --net) need_arg "$@"; net="$2"; shift 2 ;;
    --mem) need_arg "$@"; mem_mb="$2"; shift 2 ;;
    --smp) need_arg "$@"; smp="$2"; shift 2 ;;
    --guest) mode=guest; shift ;;
    --native) mode=native; shift ;;
    --keep) keep=1; shift ;;
    --quiet) quiet=1; shift ;;
    -h|--help) sed -n '2,31p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    --) shift; break ;;
    *) usage_fail "unknown option '$1' (the command goes after --; see --help)" ;;
  esac
done
[ $# -gt 0 ] || usage_fail "no command (usage: run-in-guest.sh [options] -- COMMAND [ARG...])"
is_uint "$nvcan" && [ "$nvcan" -le 64 ] || usage_fail "--setup-vcan takes 0..64, got '$nvcan'"
is_uint "$timeout_s" && [ "$timeout_s" -ge 1 ] || usage_fail "--timeout takes whole seconds >= 1, got '$timeout_s'"
is_uint "$boot_timeout_s" && [ "$boot_timeout_s" -ge 30 ] || usage_fail "--boot-timeout takes whole seconds >= 30, got '$boot_timeout_s'"
is_uint "$mem_mb" && [ "$mem_mb" -ge 256 ] || usage_fail "--mem takes MB >= 256, got '$mem_mb'"
is_uint "$smp" && [ "$smp" -ge 1 ] || usage_fail "--smp takes a CPU count >= 1, got '$smp'"
case "$mode" in auto|guest|native) ;; *) usage_fail "MPOG_VCAN_MODE must be auto, guest or native, got '$mode'" ;; esac
# --net tap:NS:IFNAME:ADDR/LEN: checked here (a usage error names the part), the namespace and the
# tap's existence below, before the boot.
net_ns="" net_if="" net_addr=""
if [ -n "$net" ]; then
  IFS=: read -r net_kind net_ns net_if net_addr net_rest <<<"$net"
  [ "$net_kind" = tap ] || usage_fail "--net '$net': the kind must be tap (tap:NS:IFNAME:ADDR/LEN), got '$net_kind'"
  [ -z "${net_rest:-}" ] || usage_fail "--net '$net': too many ':' parts (tap:NS:IFNAME:ADDR/LEN)"
  [[ "$net_ns" =~ ^[A-Za-z0-9_.-]+$ ]] || usage_fail "--net '$net': bad namespace name '$net_ns'"
  [[ "$net_if" =~ ^[A-Za-z0-9_.-]{1,15}$ ]] || usage_fail "--net '$net': bad interface name '$net_if'"
  octet='(25[0-5]|2[0-4][0-9]|1[0-9][0-9]|[1-9]?[0-9])'
  [[ "$net_addr" =~ ^$octet\.$octet\.$octet\.$octet/([0-9]|[12][0-9]|3[0-2])$ ]] \
    || usage_fail "--net '$net': the guest address '$net_addr' is not IPV4/LEN (e.g. 10.77.0.2/24)"
  [ "$mode" != native ] || usage_fail "--net '$net' needs the guest (--native runs no guest)"
  mode=guest
fi

# ---------------------------------------------------------------------------------------------
# Native: the host kernel has vcan.
if [ "$mode" = native ] || { [ "$mode" = auto ] && vcan_host_has_vcan; }; then
  [ "$mode" = auto ] || vcan_host_has_vcan \
    || harness_fail "--native: the host kernel cannot create vcan interfaces (CONFIG_CAN_VCAN, root)"
  created=()
  cleanup_native() {
    local dev
    for dev in "${created[@]}"; do ip link delete dev "$dev" >/dev/null 2>&1 || true; done
  }
  trap cleanup_native EXIT
  for ((k = 0; k < nvcan; k++)); do
    if ! ip link show dev "vcan$k" >/dev/null 2>&1; then
      ip link add dev "vcan$k" type vcan || harness_fail "ip link add dev vcan$k type vcan"
      created+=("vcan$k")
    fi
    ip link set up "vcan$k" || harness_fail "ip link set up vcan$k"
  done
  [ "$quiet" -eq 1 ] || echo "run-in-guest: host kernel has vcan; running natively" >&2
  set +e
  timeout --kill-after=5 "$timeout_s" "$@" </dev/null
  rc=$?
  set -e
  [ "$rc" -ne 124 ] || echo "run-in-guest: error: the command timed out after $timeout_s s" >&2
  exit "$rc"
fi

# ---------------------------------------------------------------------------------------------
# Guest: boot Debian's kernel under qemu.
qemu_prefix=()
nic=(-nic none)
if [ -n "$net" ]; then
  ip netns exec "$net_ns" true 2>/dev/null \
    || usage_fail "--net '$net': no network namespace '$net_ns' (ip netns add $net_ns, as root)"
  ip -n "$net_ns" -details link show dev "$net_if" 2>/dev/null | grep -q 'tun type tap' \
    || usage_fail "--net '$net': no tap device '$net_if' in namespace '$net_ns' (ip -n $net_ns tuntap add dev $net_if mode tap)"
  qemu_prefix=(ip netns exec "$net_ns")
  nic=(-netdev "tap,id=net0,ifname=$net_if,script=no,downscript=no" -device virtio-net-pci,netdev=net0)
fi
for tool in qemu-system-x86_64 busybox timeout flock; do
  command -v "$tool" >/dev/null 2>&1 \
    || harness_fail "'$tool' not found (packages qemu-system-x86 busybox-static; deploy/install-deps.sh)"
done
busybox_bin="$(command -v busybox)"
file -L "$busybox_bin" 2>/dev/null | grep -q 'statically linked' \
  || ldd "$busybox_bin" 2>&1 | grep -q 'not a dynamic' \
  || harness_fail "$busybox_bin is not statically linked (install busybox-static)"

[ -n "$build_dir" ] || build_dir="$here/../../build"
mkdir -p "$build_dir" || harness_fail "cannot create build dir '$build_dir'"
build_dir="$(cd "$build_dir" && pwd -P)"
kdir="$build_dir/vcan-kernel"
if [ ! -f "$kdir/root/.mpog-complete" ] || [ ! -s "$kdir/KVER" ]; then
  echo "run-in-guest: no guest kernel in $kdir yet; preparing it" >&2
  "$here/prepare-kernel.sh" "$build_dir" >&2 || harness_fail "prepare-kernel.sh $build_dir failed"
fi
kver="$(cat "$kdir/KVER")"
kroot="$kdir/root"
vmlinuz="$kroot/boot/vmlinuz-$kver"
kmods="$kroot/lib/modules/$kver"
[ -f "$vmlinuz" ] || harness_fail "no $vmlinuz (rerun tests/vcan/prepare-kernel.sh $build_dir)"
# The plain ELF vmlinux (PVH entry) when prepare-kernel.sh could unpack it: ~4 s faster under TCG
# than the self-decompressing bzImage. MPOG_VCAN_KERNEL_IMAGE=bzimage boots the bzImage anyway.
kernel_image="$vmlinuz"
if [ -f "$kroot/boot/vmlinux-$kver" ] && [ "${MPOG_VCAN_KERNEL_IMAGE:-vmlinux}" != bzimage ]; then
  kernel_image="$kroot/boot/vmlinux-$kver"
fi

# The initramfs: busybox, /init and the modules that 9p and overlay need, in load order. Rebuilt
# when the kernel, busybox or guest-init.sh change (the key names the file).
init_modules=(virtio_ring virtio virtio_pci_modern_dev virtio_pci_legacy_dev virtio_pci
              netfs fscache 9pnet 9pnet_virtio 9p overlay)
gdir="$build_dir/vcan-guest"
mkdir -p "$gdir"
key="$( { echo "$kver ${init_modules[*]}"; cat "$here/guest-init.sh" "$busybox_bin"; } | sha256sum | cut -c1-16)"
initrd="$gdir/initramfs-$key.cpio"
if [ ! -f "$initrd" ]; then
  exec 8>"$gdir/.lock"
  flock 8
  if [ ! -f "$initrd" ]; then
    stage="$(mktemp -d "$gdir/stage.XXXXXX")"
    mkdir -p "$stage/bin" "$stage/modules" "$stage/dev" "$stage/proc" "$stage/sys"
    cp "$busybox_bin" "$stage/bin/busybox"
    cp "$here/guest-init.sh" "$stage/init"
    chmod 0755 "$stage/init" "$stage/bin/busybox"
    : >"$stage/modules/order"
    for m in "${init_modules[@]}"; do
      # The file name as modules.dep has it (a module "a_b" may be the file a-b.ko).
      rel="$(sed -n "s@^\(\([^:]*/\)\{0,1\}\(${m}\|${m//_/-}\)\.ko\(\.[a-z]*\)\{0,1\}\):.*@\1@p" "$kmods/modules.dep" | head -n 1)"
      if [ -z "$rel" ]; then
        grep -Eq "/(${m}|${m//_/-})\.ko" "$kmods/modules.builtin" && continue
        rm -rf "$stage"
        harness_fail "kernel $kver has neither a module nor a built-in '$m'"
      fi
      case "$rel" in *.ko) ;; *) rm -rf "$stage"; harness_fail "module $rel is compressed; the initramfs insmods plain .ko" ;; esac
      cp "$kmods/$rel" "$stage/modules/"
      basename "$rel" >>"$stage/modules/order"
    done
    (cd "$stage" && find . -mindepth 1 | LC_ALL=C sort | busybox cpio -o -H newc -R 0:0 >"$initrd.tmp" 2>/dev/null) \
      || { rm -rf "$stage" "$initrd.tmp"; harness_fail "building the initramfs failed"; }
    mv "$initrd.tmp" "$initrd"
    rm -rf "$stage"
    find "$gdir" -maxdepth 1 -name 'initramfs-*.cpio' ! -name "$(basename "$initrd")" -delete
  fi
  exec 8>&-
fi

for i in "${!rw_dirs[@]}"; do
  [ -d "${rw_dirs[$i]}" ] || harness_fail "--rw ${rw_dirs[$i]}: not a directory"
  rw_dirs[$i]="$(cd "${rw_dirs[$i]}" && pwd -P)"
  [ "${rw_dirs[$i]}" != / ] || harness_fail "--rw /: the host root is shared read-only on purpose"
done

# The guest's /tmp is a fresh tmpfs; the top-level entries of the host's /tmp that the command
# needs (working directory, build tree, absolute arguments under /tmp) are bound back into it.
tmp_binds=()
add_tmp_bind() {
  local p="$1" name
  case "$p" in /tmp/?*) ;; *) return 0 ;; esac
  name="${p#/tmp/}"; name="${name%%/*}"
  [ -n "$name" ] && [ -e "/tmp/$name" ] || return 0
  local have
  for have in "${tmp_binds[@]}"; do [ "$have" != "$name" ] || return 0; done
  tmp_binds+=("$name")
}
add_tmp_bind "$(pwd -P)"
add_tmp_bind "$PWD"
add_tmp_bind "$build_dir"
for a in "$@"; do add_tmp_bind "$a"; done

# The run directory: the results share (share/) plus the console and qemu logs.
run_dir="$(mktemp -d "${TMPDIR:-/tmp}/mpog-guest.XXXXXX")" \
  || harness_fail "cannot create a run directory under ${TMPDIR:-/tmp}"
share="$run_dir/share"
mkdir -p "$share"
chmod 0777 "$share"
cleanup_guest() {
  if [ "$keep" -eq 1 ]; then echo "run-in-guest: run directory kept: $run_dir" >&2; else rm -rf "$run_dir"; fi
}
trap cleanup_guest EXIT
sq() { local s="${1//\'/\'\\\'\'}"; printf "'%s'" "$s"; }   # single-quoted for sh and bash

# Three limits, innermost first: timeout(1) around the command in the guest (TERM, KILL 5 s later);
# the guest's watchdog, which powers off 15 s after the command should have ended; timeout(1)
# around qemu on the host, which kills it after --timeout + --boot-timeout seconds.
watchdog_s=$((timeout_s + 15))
host_timeout_s=$((timeout_s + boot_timeout_s))

{
  echo "MPOG_KVER=$(sq "$kver")"
  echo "MPOG_KROOT=$(sq "$kroot")"
  echo "MPOG_CAN_MODULES='can can_raw can_bcm vcan'"
  echo "MPOG_NVCAN=$nvcan"
  echo "MPOG_NET_ADDR=$(sq "$net_addr")"
  echo "MPOG_TIMEOUT_S=$timeout_s"
  echo "MPOG_WATCHDOG_S=$watchdog_s"
  echo "MPOG_ROOT_CACHE=${MPOG_VCAN_ROOT_CACHE:-loose}"
  echo "MPOG_TMP_BIND_COUNT=${#tmp_binds[@]}"
  for i in "${!tmp_binds[@]}"; do
    echo "MPOG_TMP_BIND_$i=$(sq "${tmp_binds[$i]}")"
  done
  echo "MPOG_RW_COUNT=${#rw_dirs[@]}"
  for i in "${!rw_dirs[@]}"; do
    echo "MPOG_RW_$i=$(sq "${rw_dirs[$i]}")"
  done
} >"$share/guest.conf"
cp "$here/guest-run.sh" "$share/guest-run.sh"

# job.sh: the caller's environment and working directory, then the command exactly as given.
{
  echo "# generated by run-in-guest.sh"
  while IFS= read -r name; do
    case "$name" in
      PWD|OLDPWD|SHLVL|_|BASHOPTS|SHELLOPTS|BASH_*|COLUMNS|LINES) continue ;;
    esac
    [[ "$name" =~ ^[A-Za-z_][A-Za-z0-9_]*$ ]] || continue
    echo "export $name=$(sq "${!name}")"
  done < <(compgen -e)
  echo "export MPOG_IN_VCAN_GUEST=1"
  # /tmp and /run are empty in the guest: recreate the scratch directories the caller points at.
  echo 'for d in "${TMPDIR:-}" "${XDG_RUNTIME_DIR:-}"; do [ -z "$d" ] || mkdir -p "$d" 2>/dev/null || true; done'
  echo "cd $(sq "$PWD") || { echo \"run-in-guest: cannot cd to $(sq "$PWD") in the guest\" >&2; exit 126; }"
  printf 'exec'
  for a in "$@"; do printf ' %s' "$(sq "$a")"; done
  printf '\n'
} >"$share/job.sh"

qemu_esc() { printf '%s' "${1//,/,,}"; }   # a comma inside a qemu option value is written ",,"
virtfs=(-virtfs "local,path=/,mount_tag=hostroot,security_model=none,readonly=on,multidevs=remap"
        -virtfs "local,path=$(qemu_esc "$share"),mount_tag=results,security_model=none,multidevs=remap")
for i in "${!rw_dirs[@]}"; do
  virtfs+=(-virtfs "local,path=$(qemu_esc "${rw_dirs[$i]}"),mount_tag=rw$i,security_model=none,multidevs=remap")
done

# One boot. Sets qemu_rc, and boot_failure to "boot" (the command had not started after
# --boot-timeout s), "total" (no power-off after --timeout + --boot-timeout s) or "" (it powered off).
qemu_pid=""
stop_qemu() {
  [ -n "$qemu_pid" ] || return 0
  kill -TERM "$qemu_pid" 2>/dev/null || true
  for _ in $(seq 1 20); do kill -0 "$qemu_pid" 2>/dev/null || break; sleep 0.25; done
  kill -KILL "$qemu_pid" 2>/dev/null || true
}
trap 'stop_qemu; cleanup_guest' EXIT
trap 'exit 130' INT
trap 'exit 143' TERM
boot_once() {
  rm -f "$share/rc" "$share/timing" "$share/stdout" "$share/stderr" "$share/guest-error"
  : >"$run_dir/console.log"
  ${qemu_prefix[@]+"${qemu_prefix[@]}"} qemu-system-x86_64 -accel tcg,thread=multi -machine pc \
    -cpu max -smp "$smp" -m "$mem_mb" -nodefaults -no-user-config -display none "${nic[@]}" -no-reboot \
    -serial "file:$(qemu_esc "$run_dir/console.log")" \
    -kernel "$kernel_image" -initrd "$initrd" \
    -append "console=ttyS0 panic=-1 no_timer_check quiet loglevel=4 mitigations=off ${MPOG_VCAN_KERNEL_ARGS:-}" \
    "${virtfs[@]}" </dev/null >"$run_dir/qemu.log" 2>&1 &
  qemu_pid=$!
  local t0=$SECONDS
  boot_failure=""
  while kill -0 "$qemu_pid" 2>/dev/null; do
    if [ $((SECONDS - t0)) -ge "$boot_timeout_s" ] && ! grep -qs '^ready ' "$share/timing"; then
      boot_failure=boot; break
    fi
    if [ $((SECONDS - t0)) -ge "$host_timeout_s" ]; then boot_failure=total; break; fi
    sleep 0.5
  done
  [ -z "$boot_failure" ] || stop_qemu
  qemu_rc=0
  wait "$qemu_pid" || qemu_rc=$?
  qemu_pid=""
}

# A boot that fails before the command starts (no "ready" mark, no setup error) is retried once:
# the command has not run, and rare TCG boot hangs on a loaded host are not the test's fault.
attempts="${MPOG_VCAN_BOOT_ATTEMPTS:-2}"
start_ns="$(date +%s%N)"
for ((attempt = 1; attempt <= attempts; attempt++)); do
  boot_once
  if [ -f "$share/rc" ] || [ -s "$share/guest-error" ] || grep -qs '^ready ' "$share/timing" \
     || [ "$attempt" -eq "$attempts" ]; then
    break
  fi
  echo "run-in-guest: warning: boot attempt $attempt failed before the command started (${boot_failure:-powered off}, qemu exit $qemu_rc); console tail:" >&2
  tail -n 8 "$run_dir/console.log" | sed 's/^/    /' >&2
  cp "$run_dir/console.log" "$run_dir/console.attempt$attempt.log"
done
end_ns="$(date +%s%N)"
total_s="$(awk -v a="$start_ns" -v b="$end_ns" 'BEGIN { printf "%.1f", (b - a) / 1e9 }')"

show_console() {
  echo "---- last 40 lines of the guest console ($run_dir/console.log) ----" >&2
  if [ -s "$run_dir/console.log" ]; then tail -n 40 "$run_dir/console.log" >&2; else echo "(nothing on the console)" >&2; fi
  if [ -s "$run_dir/qemu.log" ]; then
    echo "---- qemu ----" >&2
    tail -n 20 "$run_dir/qemu.log" >&2
  fi
  echo "----" >&2
  keep=1
}
print_output() {
  [ -f "$share/stdout" ] && cat "$share/stdout"
  [ -f "$share/stderr" ] && cat "$share/stderr" >&2
  return 0
}

if [ ! -f "$share/rc" ]; then
  print_output
  if [ "$boot_failure" = boot ]; then
    msg="the guest did not start the command within --boot-timeout $boot_timeout_s s (attempts: $attempts); qemu killed"
  elif [ "$boot_failure" = total ]; then
    msg="the guest did not power off within $host_timeout_s s (--timeout $timeout_s + --boot-timeout $boot_timeout_s); qemu killed"
  elif [ -s "$share/guest-error" ]; then
    msg="guest setup failed: $(cat "$share/guest-error")"
  elif [ ! -s "$run_dir/console.log" ]; then
    msg="qemu exited ($qemu_rc) before the guest printed anything"
  else
    msg="the guest powered off without a result (boot failure or kernel panic; qemu exit $qemu_rc)"
  fi
  echo "run-in-guest: error: $msg" >&2
  show_console
  exit 125
fi

rc="$(cat "$share/rc")"
print_output
if [ "$quiet" -eq 0 ]; then
  cmd_s="$(awk '$1 == "ready" { r = $2 } $1 == "end" { d = $2 } END { if (r && d) printf "%.1f", d - r; else print "?" }' "$share/timing" 2>/dev/null)"
  echo "run-in-guest: guest $kver: command ${cmd_s} s, boot and power-off $(awk -v t="$total_s" -v c="$cmd_s" 'BEGIN { if (c == "?") print "?"; else printf "%.1f", t - c }') s, total ${total_s} s; exit $rc" >&2
fi
if [ "$rc" -eq 124 ]; then
  echo "run-in-guest: error: the command timed out after $timeout_s s in the guest" >&2
fi
exit "$rc"
