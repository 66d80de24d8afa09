# shellcheck shell=bash
# Shared by prepare-kernel.sh and run-in-guest.sh (sourced, not run).

vcan_log() { echo "vcan: $*" >&2; }
vcan_die() { echo "vcan: error: $*" >&2; exit 2; }

# True when the running (host) kernel can create a vcan interface: then commands run natively.
# Needs CAP_NET_ADMIN; without it the answer is "no" and the guest is used.
vcan_host_has_vcan() {
  local probe="vcp$$"
  command -v ip >/dev/null 2>&1 || return 1
  if ip link add dev "$probe" type vcan >/dev/null 2>&1; then
    ip link delete dev "$probe" >/dev/null 2>&1 || true
    return 0
  fi
  return 1
}

# The kernel image package that linux-image-amd64 (its candidate version) depends on, and the
# version it pins, e.g. "linux-image-6.1.0-58-amd64 6.1.194-1"; the version is empty when the
# dependency is unversioned. Prints nothing when apt has no lists that know linux-image-amd64.
vcan_pinned_kernel_package() {
  apt-cache show --no-all-versions linux-image-amd64 2>/dev/null \
    | sed -n 's/^Depends: .*\(linux-image-[0-9][^ ,|]*\)\( (= \([^)]*\))\)\{0,1\}.*$/\1 \3/p' \
    | head -n 1
}
