#!/usr/bin/env bash
# Installs every Debian package mpog needs to build, test and run. Idempotent: packages already
# present are left alone, so a second run installs nothing and takes about a second.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libnlopt-dev libnlopt-cxx-dev libspdlog-dev libfmt-dev
  libtomlplusplus-dev  # scenario files (common/scenario.h)
  libcli11-dev  # every executable's command line (cli/app.h)
  help2man  # the tools' man pages, generated at build time from --help and --version
  bash-completion  # tests/ops: the completion (deploy/completion/mpog.bash) in a bash subshell
  googletest libgtest-dev libgmock-dev libbenchmark-dev
  gnuplot-nox
  libfastrtps-dev libfastcdr-dev fastddsgen fastdds-tools
  openssl libssl-dev  # DDS Security: deploy/security/make-pki.sh, the credentials checks (common/dds/security.h)
  can-utils iproute2
  nftables  # deploy/launch.sh --hosts netns: the dds_blackout and can_outage faults (nft rules in a car's namespace)
  clang libclang-rt-14-dev
  qemu-system-x86 busybox-static kmod
  systemd python3  # tests/ops: systemd-analyze verify of the units; JSON checks of mpog-monitor
  libzstd-dev zlib1g-dev  # mpog-monitor record / play: MCAP chunks (zstd) and CRC-32 (zlib)
  nodejs  # tests/mcap: the official MCAP reader and Foxglove's IDL decoder (npm packages, below)
  libwebsockets-dev nlohmann-json3-dev  # mpog-monitor serve: HTTP + WebSocket, the protocol's JSON
  chromium  # tests: mpog-monitor serve's page in headless Chromium (puppeteer-core drives it)
)
# npm comes with Debian's package "npm", or inside another distribution's nodejs package (which
# conflicts with Debian's npm): wanted only when the npm command is missing.
if ! command -v npm >/dev/null 2>&1; then packages+=(npm); fi
# Wanted, not needed: the build runs without them (and says so).
optional=(
  ccache  # the compiler cache (CMakeLists.txt, MPOG_CCACHE)
)

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

missing_optional=()
for p in "${optional[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing_optional+=("$p")
  fi
done

# The npm packages of tests/mcap (the MCAP checks) and of services/monitor/web (serve's page, its
# bundler and its tests), each from its package.json pinned by its package-lock.json, into its
# node_modules with `npm ci`; again only when the lock file changed since.
npm_packages() {
  local root dir
  root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
  for dir in "$root/tests/mcap" "$root/services/monitor/web"; do
    if cmp -s "$dir/package-lock.json" "$dir/node_modules/.mpog-installed-lock" 2>/dev/null; then
      echo "install-deps: the npm packages of ${dir#"$root"/} are installed"
      continue
    fi
    echo "install-deps: npm ci in $dir"
    (cd "$dir" && npm ci --no-audit --no-fund --loglevel=error)
    cp "$dir/package-lock.json" "$dir/node_modules/.mpog-installed-lock"
  done
}

if [ "${#missing[@]}" -eq 0 ] && [ "${#missing_optional[@]}" -eq 0 ]; then
  echo "install-deps: all $(( ${#packages[@]} + ${#optional[@]} )) packages already installed"
  npm_packages
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
if [ "${#missing[@]}" -gt 0 ]; then
  echo "install-deps: installing ${missing[*]}"
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
  # fastddsgen runs on Java; --no-install-recommends can leave it without a runtime.
  if ! command -v java >/dev/null 2>&1; then
    $SUDO apt-get install -y -qq --no-install-recommends default-jre-headless
  fi
fi
if [ "${#missing_optional[@]}" -gt 0 ]; then
  echo "install-deps: installing the optional ${missing_optional[*]}"
  $SUDO apt-get install -y -qq --no-install-recommends "${missing_optional[@]}" ||
    echo "install-deps: could not install ${missing_optional[*]}; continuing without" >&2
fi
npm_packages
