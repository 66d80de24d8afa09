#!/usr/bin/env bash
# cmake --install as a user does it, into temporary places only (no root needed; the real /etc and
# /usr are not touched):
#  1. DESTDIR=TMP/dest cmake --install BUILD --prefix /usr: the configs in TMP/dest/etc/mpog (not
#     usr/etc), every tool the build makes in usr/bin (bench/'s excepted), and the units in
#     usr/share/mpog/systemd naming /usr/bin, /etc/mpog and /usr/share/mpog, each of those paths
#     present under TMP/dest;
#  2. cmake --install BUILD --prefix TMP/prefix: the same layout under the prefix (configs in
#     TMP/prefix/etc/mpog), every installed tool runs (--help), the installed install-units.sh
#     copies the units and creates the mpog user, and mpog-ne-farm runs as its unit starts it (the
#     unit's Environment= lines, an env file in the installed config directory, its ExecStart with
#     %i = 0: tests/ops/unit_lib.sh) from /, with
#     NOTIFY_SOCKET and JOURNAL_STREAM as systemd gives them: READY=1 and WATCHDOG=1 arrive, its
#     log lines carry syslog priorities, it maps no page writable and executable (the units'
#     MemoryDenyWriteExecute=), and SIGTERM ends it with exit 0.
#   tests/ops/install.sh BUILD_DIR SOURCE_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
src=$(cd "$2" && pwd)
[[ -n ${MPOG_DDS_DOMAIN:-} ]] || exec "$build/bin/mpog-monitor" claim-domain -- bash "$0" "$@"  # a DDS domain of its own
tmp=$(mktemp -d /tmp/mpog-install-test.XXXXXX)
pids=()
cleanup() {
  for p in "${pids[@]}"; do kill "$p" 2>/dev/null || true; done
  rm -rf "$tmp"
}
trap cleanup EXIT
fail() { echo "FAIL: $*" >&2; exit 1; }
# shellcheck source=tests/ops/unit_lib.sh
source "$src/tests/ops/unit_lib.sh"

# The tools a user runs: every executable the build makes, but the benchmarks and bench/'s
# developer tool mpog-solution-dump (bench/solution_delta.sh's; none of them is installed).
tools=()
for f in "$build"/bin/mpog-*; do
  n=$(basename "$f")
  [[ $n == *-bench || $n == mpog-bench || $n == mpog-solution-dump ]] && continue
  tools+=("$n")
done
[[ ${#tools[@]} -ge 10 ]] || fail "only ${#tools[@]} tools in $build/bin: ${tools[*]}"
services=(mpog-ne-farm mpog-planner mpog-tracker mpog-plant)
confs=(ne_farm.conf planner.conf tracker.conf monitor.conf car.env.example)

# The absolute paths a unit names: ExecStart's binary, --config, the env file's directory, the QoS
# XML and the scenario directory (one per line).
unit_paths() {
  sed -n -e 's/^ExecStart=\([^ ]*\).*/\1/p' -e 's/^ExecStart=.* --config \([^ ]*\).*/\1/p' \
    -e 's/^EnvironmentFile=-\(.*\)\/car%i\.env$/\1/p' \
    -e 's/^Environment=MPOG_DDS_PROFILES_FILE=\(.*\)/\1/p' \
    -e 's/^Environment=MPOG_SCENARIO_DIR=\(.*\)/\1/p' "$1"
}
# check_units DIR ROOT BIN CONF DATA: the units in DIR name only BIN/, CONF/ and DATA/ paths, every
# one exists under ROOT (empty: as it is), and no template placeholder is left.
check_units() {
  local dir=$1 root=$2 bin=$3 conf=$4 data=$5 u p n
  for u in "${services[@]}"; do
    [[ -f "$dir/$u@.service" ]] || fail "no $u@.service in $dir"
    ! grep -n '@MPOG_\|/opt/mpog' "$dir/$u@.service" || fail "$u@.service: a placeholder or /opt/mpog path is left"
    grep -q "^ExecStart=$bin/$u " "$dir/$u@.service" || fail "$u@.service: ExecStart not $bin/$u: $(grep ExecStart "$dir/$u@.service")"
    grep -qx "Environment=MPOG_DDS_PROFILES_FILE=$data/mpog_qos.xml" "$dir/$u@.service" ||
      fail "$u@.service: the QoS XML is not $data/mpog_qos.xml"
    grep -qx "Environment=MPOG_SCENARIO_DIR=$data/scenarios" "$dir/$u@.service" ||
      fail "$u@.service: the scenarios are not $data/scenarios"
    grep -qx "EnvironmentFile=-$conf/car%i.env" "$dir/$u@.service" ||
      fail "$u@.service: the env file is not in $conf"
    n=0
    while read -r p; do
      [[ $p == "$bin"/* || $p == "$conf"/* || $p == "$conf" || $p == "$data"/* ]] ||
        fail "$u@.service names $p, outside $bin, $conf and $data"
      [[ -e "$root$p" ]] || fail "$u@.service names $p, which is not installed ($root$p)"
      n=$((n + 1))
    done < <(unit_paths "$dir/$u@.service")
    [[ $n -ge 4 ]] || fail "$u@.service: only $n paths found"
  done
  [[ -f "$dir/mpog-car@.target" ]] || fail "no mpog-car@.target in $dir"
}

# 1. DESTDIR and the prefix /usr: what a package build does.
etc_before=$( [[ -e /etc/mpog ]] && echo yes || echo no)
DESTDIR="$tmp/dest" cmake --install "$build" --prefix /usr >"$tmp/install-usr.log" 2>&1 ||
  fail "DESTDIR=... cmake --install --prefix /usr: $(cat "$tmp/install-usr.log")"
d="$tmp/dest"
for c in "${confs[@]}"; do
  [[ -f "$d/etc/mpog/$c" ]] || fail "prefix /usr: $c is not in /etc/mpog"
done
[[ ! -e "$d/usr/etc" ]] || fail "prefix /usr: something went to /usr/etc: $(find "$d/usr/etc")"
for t in "${tools[@]}"; do
  [[ -x "$d/usr/bin/$t" ]] || fail "prefix /usr: $t is not installed in /usr/bin"
done
for f in usr/share/mpog/mpog_qos.xml usr/share/mpog/scenarios/merge2.toml \
         usr/share/mpog/systemd/install-units.sh usr/share/doc/mpog/LICENSE \
         usr/share/man/man1/mpog-sim.1 usr/share/man/man1/mpog-tracker.1 \
         usr/share/bash-completion/completions/mpog-sim \
         usr/share/bash-completion/completions/mpog-tracker usr/lib/sysusers.d/mpog.conf; do
  [[ -f "$d/$f" ]] || fail "prefix /usr: /$f is not installed"
done
check_units "$d/usr/share/mpog/systemd" "$d" /usr/bin /etc/mpog /usr/share/mpog
# Nothing outside DESTDIR: every file the install step lists is under it.
while read -r f; do
  [[ -e "$d$f" ]] || fail "prefix /usr: $f is in the install manifest but not under DESTDIR"
done <"$build/install_manifest.txt"
if [[ $etc_before == no && -e /etc/mpog ]]; then fail "the install with DESTDIR created the real /etc/mpog"; fi
echo "install.sh: DESTDIR + /usr ok (configs in /etc/mpog, ${#tools[@]} tools in /usr/bin)"

# 2. A temporary prefix: the layout, then a service started from it as its unit does.
p="$tmp/prefix"
cmake --install "$build" --prefix "$p" >"$tmp/install-prefix.log" 2>&1 ||
  fail "cmake --install --prefix $p: $(cat "$tmp/install-prefix.log")"
for c in "${confs[@]}"; do
  [[ -f "$p/etc/mpog/$c" ]] || fail "prefix $p: $c is not in $p/etc/mpog"
done
for t in "${tools[@]}"; do
  [[ -x "$p/bin/$t" ]] || fail "prefix $p: $t is not installed"
  (cd / && "$p/bin/$t" --help >"$tmp/help.txt" 2>&1) || fail "installed $t --help: exit $?: $(head -3 "$tmp/help.txt")"
done
check_units "$p/share/mpog/systemd" "" "$p/bin" "$p/etc/mpog" "$p/share/mpog"
# The installed install-units.sh (no --prefix: the units next to it) copies them unchanged.
"$p/share/mpog/systemd/install-units.sh" --root "$tmp/root" --no-reload >"$tmp/units.log" 2>&1 ||
  fail "installed install-units.sh: $(cat "$tmp/units.log")"
for u in "${services[@]}"; do
  cmp -s "$p/share/mpog/systemd/$u@.service" "$tmp/root/etc/systemd/system/$u@.service" ||
    fail "install-units.sh changed $u@.service"
done
# ... and created the services' user from P/lib/sysusers.d/mpog.conf: a system user without login.
grep -Eq '^mpog:x:[0-9]+:[0-9]+:[^:]*:/:/usr/sbin/nologin$' "$tmp/root/etc/passwd" ||
  fail "installed install-units.sh created no mpog user: $(cat "$tmp/root/etc/passwd" 2>&1)"
grep -Eq '^mpog:x:[0-9]+:' "$tmp/root/etc/group" || fail "no mpog group: $(cat "$tmp/root/etc/group" 2>&1)"

# mpog-ne-farm@0 as systemd would start it: the unit's Environment=, then the env file (what the
# operator writes in the config directory: here a DDS domain of the test's own), then ExecStart.
unit="$p/share/mpog/systemd/mpog-ne-farm@.service"
domain=$MPOG_DDS_DOMAIN
printf '# the test'"'"'s\nMPOG_DDS_DOMAIN=%s\nMPOG_STRATEGY=yield\nMPOG_ARGS=--threads 2\n' "$domain" \
  >"$p/etc/mpog/car0.env"
unit_command "$unit" "$p/etc/mpog/car0.env" 0
[[ -f ${unit_env[MPOG_DDS_PROFILES_FILE]} ]] || fail "the unit's QoS XML ${unit_env[MPOG_DDS_PROFILES_FILE]} does not exist"
[[ -f ${unit_env[MPOG_SCENARIO_DIR]}/${unit_env[MPOG_SCENARIO]}.toml ]] ||
  fail "the unit's scenario ${unit_env[MPOG_SCENARIO_DIR]}/${unit_env[MPOG_SCENARIO]}.toml does not exist"
[[ ${cmd[0]} == "$p/bin/mpog-ne-farm" ]] || fail "ExecStart starts ${cmd[0]}"
# The installed scenarios, as the unit points there, are the ones the installed tools read.
(cd / && env "${envs[@]}" "$p/bin/mpog-sim" scenario "${unit_env[MPOG_SCENARIO]}" >"$tmp/scenario.txt" 2>&1) ||
  fail "installed mpog-sim scenario with the unit's environment: $(cat "$tmp/scenario.txt")"
grep -q "(${unit_env[MPOG_SCENARIO_DIR]}/${unit_env[MPOG_SCENARIO]}.toml)" "$tmp/scenario.txt" ||
  fail "the unit's environment does not give the installed scenario: $(head -1 "$tmp/scenario.txt")"

mkdir -p "$tmp/notify"
python3 "$src/deploy/notify_listen.py" "$tmp/notify" farm >"$tmp/notify.log" 2>&1 &
pids+=($!)
for _ in $(seq 100); do [[ -e $tmp/notify/listening ]] && break; sleep 0.05; done
[[ -e $tmp/notify/listening ]] || fail "notify_listen.py did not start: $(cat "$tmp/notify.log")"
log="$tmp/farm.log"
: >"$log"
journal=$(stat -c '%d:%i' "$log")  # JOURNAL_STREAM: stderr is this file, as journald's stream
(cd / && exec env "${envs[@]}" NOTIFY_SOCKET="$tmp/notify/farm.sock" WATCHDOG_USEC=2000000 \
   JOURNAL_STREAM="$journal" "${cmd[@]}" 2>>"$log" >/dev/null) &
farm=$!
pids+=($farm)
for _ in $(seq 200); do [[ -e $tmp/notify/farm.alive ]] && break; sleep 0.1; done
[[ -e $tmp/notify/farm.alive ]] || fail "the installed mpog-ne-farm sent no READY=1 in 20 s: $(tail -5 "$log")"
ready=$(stat -c %.6Y "$tmp/notify/farm.alive" 2>/dev/null || true)
sleep 2
kill -0 "$farm" 2>/dev/null || fail "the installed mpog-ne-farm died: $(tail -5 "$log")"
# The units' MemoryDenyWriteExecute=yes refuses a mapping both writable and executable: the running
# service (its DDS participant, solver threads and loop) holds none.
wx=$(awk '$2 ~ /w/ && $2 ~ /x/' "/proc/$farm/maps")
[[ -z $wx ]] || fail "mpog-ne-farm has writable+executable mappings (MemoryDenyWriteExecute=yes would refuse them): $wx"
[[ $(stat -c %.6Y "$tmp/notify/farm.alive") != "$ready" ]] || fail "no WATCHDOG=1 in 2 s after READY=1"
kill -TERM "$farm"
rc=0
wait "$farm" || rc=$?
[[ $rc -eq 0 ]] || fail "the installed mpog-ne-farm exited $rc on SIGTERM: $(tail -5 "$log")"
grep -q '^<6>\[info\] car 0 strategy yield (.*), 10 Hz, 2 threads$' "$log" ||
  fail "no '<6>[info] car 0 strategy yield ... 2 threads' line (the env file's MPOG_STRATEGY, MPOG_ARGS): $(head -3 "$log")"
grep -q '^<6>\[info\] stopping: ' "$log" || fail "no stopping line: $(tail -3 "$log")"
! grep -v '^<[2-7]>' "$log" || fail "a log line without a syslog priority prefix (above)"
! grep -q '^<[23]>' "$log" || fail "errors logged: $(grep '^<[23]>' "$log")"
echo "install.sh: prefix ok ($p: configs in etc/mpog, every tool runs; mpog-ne-farm@0 started from its unit, READY, WATCHDOG, exit 0 on SIGTERM)"
