#!/usr/bin/env bash
# Fetches Debian's own kernel (which has can, can_raw and vcan as modules) into the build tree
# without installing anything into the host system, for run-in-guest.sh to boot under qemu.
#
#   tests/vcan/prepare-kernel.sh [--auto] BUILD_DIR
#
# The kernel version is pinned from linux-image-amd64's dependency; the image package is fetched
# with `apt-get download` into BUILD_DIR/vcan-kernel/, unpacked with `dpkg-deb -x` into
# BUILD_DIR/vcan-kernel/root and indexed with `depmod -b`. Idempotent: a second run only asks apt
# which version is pinned (~1-2 s). --auto: do nothing when the host kernel can create vcan
# interfaces itself (run-in-guest.sh then runs commands natively).
set -euo pipefail
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
# shellcheck source=common.sh
. "$here/common.sh"

args=("$@")
auto=0
build_dir=""
while [ $# -gt 0 ]; do
  case "$1" in
    --auto) auto=1 ;;
    -h|--help) sed -n '2,11p' "${BASH_SOURCE[0]}" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) vcan_die "prepare-kernel.sh: unknown option '$1' (use --auto BUILD_DIR)" ;;
    *) [ -z "$build_dir" ] || vcan_die "prepare-kernel.sh: one BUILD_DIR only, got '$build_dir' and '$1'"
       build_dir="$1" ;;
  esac
  shift
done
[ -n "$build_dir" ] || vcan_die "usage: prepare-kernel.sh [--auto] BUILD_DIR"

if [ "$auto" -eq 1 ] && vcan_host_has_vcan; then
  echo "prepare-kernel: the host kernel has vcan; commands run natively, no guest kernel needed"
  exit 0
fi

for tool in apt-cache apt-get dpkg-deb depmod flock; do
  command -v "$tool" >/dev/null 2>&1 || vcan_die "prepare-kernel: '$tool' not found (Debian tools: apt, dpkg, kmod; see deploy/install-deps.sh)"
done

mkdir -p "$build_dir/vcan-kernel"
kdir="$(cd "$build_dir/vcan-kernel" && pwd)"
# One preparation at a time per build tree (ctest -j, or two shells).
exec 9>"$kdir/.lock"
flock 9

SUDO=""
if [ "$(id -u)" -ne 0 ] && command -v sudo >/dev/null 2>&1; then SUDO="sudo"; fi
apt_updated="${MPOG_VCAN_APT_UPDATED:-0}"
apt_update() {
  [ "$apt_updated" -eq 0 ] || return 0
  apt_updated=1
  vcan_log "prepare-kernel: apt-get update (package lists missing or stale)"
  $SUDO apt-get update -qq >&2 || vcan_log "prepare-kernel: apt-get update failed"
}

pinned="$(vcan_pinned_kernel_package)"
if [ -z "$pinned" ]; then
  apt_update
  pinned="$(vcan_pinned_kernel_package)"
fi
if [ -z "$pinned" ]; then
  # Offline, no lists: keep using a kernel prepared earlier rather than failing.
  if [ -f "$kdir/root/.mpog-complete" ]; then
    vcan_log "prepare-kernel: apt does not know linux-image-amd64; keeping the kernel prepared earlier"
    pinned="$(cat "$kdir/root/.mpog-complete")"
  else
    vcan_die "prepare-kernel: apt-cache does not know linux-image-amd64 (no package lists? network to the Debian mirror needed)"
  fi
fi
pkg="${pinned%% *}"
ver="${pinned#* }"
kver="${pkg#linux-image-}"
if [ -z "$ver" ] || [ "$ver" = "$pinned" ]; then
  # An unversioned dependency: take the image package's candidate version.
  ver="$(apt-cache show --no-all-versions "$pkg" 2>/dev/null | sed -n 's/^Version: //p' | head -n 1 || true)"
fi
[ -n "$ver" ] || vcan_die "prepare-kernel: apt-cache show $pkg gives no version"
stamp="$pkg $ver"

# The bzImage decompresses itself, which under TCG costs ~3-4 s of every boot. The kernel has a
# PVH entry point (CONFIG_PVH), so qemu can start the plain ELF vmlinux directly: unpack it once.
# Output: boot/vmlinux-<release>; nothing (and the bzImage is booted) when that is not possible.
extract_vmlinux() {
  local tree="$1" img="$1/boot/vmlinuz-$kver" out="$1/boot/vmlinux-$kver"
  [ -f "$out" ] && return 0
  grep -q '^CONFIG_PVH=y' "$tree/boot/config-$kver" 2>/dev/null || return 0
  local magic tool off
  for spec in 'xz:\xfd7zXZ\x00:xz -dc --single-stream' 'gzip:\x1f\x8b\x08:gzip -dc' 'zstd:\x28\xb5\x2f\xfd:zstd -dc'; do
    magic="${spec#*:}"; tool="${magic#*:}"; magic="${magic%%:*}"
    command -v "${tool%% *}" >/dev/null 2>&1 || continue
    for off in $(LC_ALL=C grep -obUaP "$magic" "$img" 2>/dev/null | head -n 3 | cut -d: -f1); do
      tail -c +"$((off + 1))" "$img" 2>/dev/null | $tool >"$out.tmp" 2>/dev/null || true   # tail: SIGPIPE
      if [ "$(head -c 4 "$out.tmp" | od -An -tx1 | tr -d ' ')" = "7f454c46" ]; then
        mv "$out.tmp" "$out"
        return 0
      fi
    done
  done
  rm -f "$out.tmp"
  vcan_log "prepare-kernel: could not unpack vmlinux from the bzImage; the guest boots the bzImage (~4 s slower)"
}

print_paths() {
  echo "prepare-kernel: $stamp"
  echo "  kernel release: $kver"
  echo "  vmlinuz:        $kdir/root/boot/vmlinuz-$kver"
  if [ -f "$kdir/root/boot/vmlinux-$kver" ]; then
    echo "  vmlinux (PVH):  $kdir/root/boot/vmlinux-$kver (what run-in-guest.sh boots)"
  fi
  echo "  modules:        $kdir/root/lib/modules/$kver (modprobe -d $kdir/root)"
}

if [ -f "$kdir/root/.mpog-complete" ] && [ "$(cat "$kdir/root/.mpog-complete")" = "$stamp" ] \
   && [ -f "$kdir/root/boot/vmlinuz-$kver" ] && [ -f "$kdir/root/lib/modules/$kver/modules.dep.bin" ]; then
  extract_vmlinux "$kdir/root"
  print_paths
  exit 0
fi

# The .deb: reuse one already downloaded if its version matches.
mkdir -p "$kdir/debs"
deb=""
for f in "$kdir/debs/${pkg}_"*.deb; do
  [ -f "$f" ] || continue
  if [ "$(dpkg-deb -f "$f" Version 2>/dev/null)" = "$ver" ]; then deb="$f"; break; fi
done
if [ -z "$deb" ]; then
  dl="$kdir/debs/.download"
  rm -rf "$dl" && mkdir -p "$dl"
  apt_opts=()
  # As root apt would drop to the _apt user, which cannot write here: stay root (a warning otherwise).
  if [ "$(id -u)" -eq 0 ]; then apt_opts=(-o APT::Sandbox::User=root); fi
  vcan_log "prepare-kernel: apt-get download $pkg=$ver (about 70 MB)"
  if ! (cd "$dl" && apt-get download -q "${apt_opts[@]}" "$pkg=$ver" >&2); then
    [ "$apt_updated" -eq 0 ] \
      || vcan_die "prepare-kernel: apt-get download $pkg=$ver failed (network to the Debian mirror needed)"
    # Stale lists name a version the mirror no longer has: update, then pin again from the start.
    apt_update
    exec env MPOG_VCAN_APT_UPDATED=1 "${BASH_SOURCE[0]}" "${args[@]}"
  fi
  got=("$dl"/*.deb)
  [ -f "${got[0]}" ] || vcan_die "prepare-kernel: apt-get download left no .deb in $dl"
  dpkg-deb --info "${got[0]}" >/dev/null || vcan_die "prepare-kernel: ${got[0]} is not a valid .deb"
  deb="$kdir/debs/$(basename "${got[0]}")"
  mv -f "${got[0]}" "$deb"
  rm -rf "$dl"
fi

# Unpack next to the old tree, index, then swap, so an interrupted run never leaves a half tree.
vcan_log "prepare-kernel: unpacking $(basename "$deb")"
tmp="$kdir/root.tmp"
rm -rf "$tmp"
dpkg-deb -x "$deb" "$tmp"
# Kernel packages ship /lib/modules; a merged-/usr package would ship /usr/lib/modules.
if [ ! -d "$tmp/lib/modules/$kver" ] && [ -d "$tmp/usr/lib/modules/$kver" ]; then
  mkdir -p "$tmp/lib/modules"
  ln -s "../../usr/lib/modules/$kver" "$tmp/lib/modules/$kver"
fi
[ -f "$tmp/boot/vmlinuz-$kver" ] || vcan_die "prepare-kernel: $deb has no boot/vmlinuz-$kver"
[ -d "$tmp/lib/modules/$kver/kernel" ] || vcan_die "prepare-kernel: $deb has no lib/modules/$kver"
depmod -b "$tmp" "$kver"
for m in can can_raw vcan 9p overlay; do
  modprobe -d "$tmp" -S "$kver" --show-depends "$m" >/dev/null 2>&1 \
    || grep -q "/$m.ko" "$tmp/lib/modules/$kver/modules.builtin" \
    || vcan_die "prepare-kernel: kernel $kver has no module '$m'"
done
extract_vmlinux "$tmp"
echo "$stamp" >"$tmp/.mpog-complete"
rm -rf "$kdir/root"
mv "$tmp" "$kdir/root"
echo "$kver" >"$kdir/KVER"
# Older kernels' packages are no longer needed.
for f in "$kdir/debs/"*.deb; do
  [ "$f" = "$deb" ] || rm -f "$f"
done
print_paths
