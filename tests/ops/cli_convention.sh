#!/usr/bin/env bash
# tests/ops/cli_convention.sh BIN_DIR MAN_DIR COMPLETION VERSION: the command-line convention of
# every tool (README.md, "Command lines"; cli/app.h): --version with the project version, exit 0;
# --flag=value and --flag value alike; an unknown option and an overflowing integer exit 2 naming
# the value; a subcommand's --help; the man pages render; the bash completion completes a
# subcommand and an option in a bash subshell.
set -uo pipefail
bin=$1 man_dir=$2 completion=$3 version=$4
failures=0
fail() { echo "FAIL: $*" >&2; failures=$((failures + 1)); }

# run CMD...: sets $out (stdout and stderr, the services' log timestamps dropped) and $rc.
run() { out=$("$@" 2>&1); rc=$?; out=$(sed -E 's/^\[[0-9:.]+\] //' <<<"$out"); }
expect() {  # expect RC PATTERN CMD...: exit code RC and PATTERN (fixed string) in the output
  local want=$1 pattern=$2
  shift 2
  run "$@"
  [[ $rc -eq $want ]] || fail "$* exited $rc, expected $want: $out"
  grep -F -q -e "$pattern" <<<"$out" || fail "$* printed no '$pattern': $out"
}
same() {  # same CMD_A -- CMD_B: the same exit code and output
  local a=() b=()
  while [[ $1 != -- ]]; do a+=("$1"); shift; done
  shift
  b=("$@")
  run "${a[@]}"; local out_a=$out rc_a=$rc
  run "${b[@]}"
  [[ $rc -eq $rc_a && "$out" == "$out_a" ]] ||
    fail "'${a[*]}' (exit $rc_a) and '${b[*]}' (exit $rc) differ: $out_a /// $out"
}

tools=(mpog-can mpog-monitor mpog-ne-farm mpog-plan-replay mpog-planner mpog-plant mpog-sim mpog-toy
  mpog-tracker mpog-vesc-drive)
benches=(mpog-bench mpog-cars-bench mpog-sim-bench)
for t in "${tools[@]}" "${benches[@]}"; do
  [[ -x $bin/$t ]] || { [[ " ${benches[*]} " == *" $t "* ]] && continue; fail "$t not built"; continue; }
  expect 0 "$t $version" "$bin/$t" --version
done
for t in "${tools[@]}"; do
  expect 2 "--no-such-option" "$bin/$t" --no-such-option
done

# --flag=value against --flag value (and dashes against underscores for the services' keys).
same "$bin/mpog-sim" merge --latency-ms=-5 -- "$bin/mpog-sim" merge --latency-ms -5
same "$bin/mpog-toy" --eps=0.5 --json -- "$bin/mpog-toy" --eps 0.5 --json
same "$bin/mpog-plant" --print-cars --cars=1 -- "$bin/mpog-plant" --print-cars --cars 1
same "$bin/mpog-can" dump mem:x --count=abc -- "$bin/mpog-can" dump mem:x --count abc
same "$bin/mpog-vesc-drive" mem:x --id=300 -- "$bin/mpog-vesc-drive" mem:x --id 300
for t in mpog-planner mpog-tracker mpog-ne-farm; do
  same "$bin/$t" --dds.domain=999 -- "$bin/$t" --dds.domain 999
done
same "$bin/mpog-monitor" hz mpog/vehicle_state --window=1 -- "$bin/mpog-monitor" hz mpog/vehicle_state --window 1
same "$bin/mpog-monitor" record -o=/nonexistent/x.mcap --loop -- "$bin/mpog-monitor" record -o /nonexistent/x.mcap --loop
same "$bin/mpog-tracker" --plan-timeout-s=x -- "$bin/mpog-tracker" --plan_timeout_s x
expect 2 "'x'" "$bin/mpog-tracker" --plan-timeout-s=x

# Integers checked for overflow: exit 2 naming the value.
big=99999999999999999999
expect 2 "$big" "$bin/mpog-sim" merge --seed "$big"
expect 2 "$big" "$bin/mpog-sim" matrix --trials "$big"
expect 2 "$big" "$bin/mpog-sim" study cars --seeds "$big"
expect 2 "$big" "$bin/mpog-plant" --seed "$big"
expect 2 "$big" "$bin/mpog-can" dump mem:x --count "$big"
expect 2 "$big" "$bin/mpog-vesc-drive" mem:x --id 1 --rtt "$big"
expect 2 "$big" "$bin/mpog-planner" --dds.domain "$big"
expect 2 "unknown command 'bogus'" "$bin/mpog-sim" bogus

# A subcommand's --help.
expect 0 "--latency-ms" "$bin/mpog-sim" merge --help
expect 0 "--noise" "$bin/mpog-sim" study ambiguous --help
expect 0 "--filter" "$bin/mpog-can" dump --help
expect 0 "--half-width" "$bin/mpog-toy" merge1d --help
expect 0 "--window" "$bin/mpog-monitor" hz --help
expect 0 "--compression" "$bin/mpog-monitor" record --help
expect 2 "$big" "$bin/mpog-monitor" echo mpog/vehicle_state --count "$big"

# Man pages: one per tool, and man (or groff) renders one.
for t in "${tools[@]}"; do
  [[ -s $man_dir/$t.1 ]] || fail "no man page $man_dir/$t.1"
done
if command -v man >/dev/null; then
  run env MANWIDTH=80 man -l "$man_dir/mpog-sim.1"
else
  run groff -man -Tutf8 "$man_dir/mpog-sim.1"
fi
grep -q "latency-ms" <<<"$out" && grep -q "NAME" <<<"$out" || fail "mpog-sim.1 does not render: $out"

# Bash completion: a subcommand and an option, in a bash subshell with the tools on PATH.
complete_words() {  # complete_words WORD...: COMPREPLY for the last word
  PATH="$bin:$PATH" bash -c '
    source "$0"
    COMP_WORDS=("${@}"); COMP_CWORD=$((${#COMP_WORDS[@]} - 1))
    _mpog_complete
    printf "%s\n" "${COMPREPLY[@]}"' "$completion" "$@"
}
grep -qx merge <<<"$(complete_words mpog-sim me)" || fail "mpog-sim me<TAB> lacks merge"
grep -qx -e --latency-ms <<<"$(complete_words mpog-sim merge --lat)" ||
  fail "mpog-sim merge --lat<TAB> lacks --latency-ms"
grep -qx ambiguous <<<"$(complete_words mpog-sim study am)" || fail "mpog-sim study am<TAB>"
grep -qx -e --plan-timeout-s <<<"$(complete_words mpog-tracker --plan-t)" ||
  fail "mpog-tracker --plan-t<TAB> lacks --plan-timeout-s"
grep -qx dump <<<"$(complete_words mpog-can d)" || fail "mpog-can d<TAB> lacks dump"
# mpog-monitor dispatches its commands itself (services/monitor/main.cc): its top level offers
# every one of them beside the merge's options, and each command its own options.
words=$(complete_words mpog-monitor '')
for c in merge list echo hz delay record play serve; do
  grep -qx "$c" <<<"$words" || fail "mpog-monitor <TAB> lacks $c"
done
grep -qx -e --duration-s <<<"$words" || fail "mpog-monitor <TAB> lacks the merge's --duration-s"
[[ $(complete_words mpog-monitor l) == list ]] || fail "mpog-monitor l<TAB>: '$(complete_words mpog-monitor l)', not list"
grep -qx -e --window <<<"$(complete_words mpog-monitor hz --win)" ||
  fail "mpog-monitor hz --win<TAB> lacks --window"
grep -qx -e --decode-vesc <<<"$(complete_words mpog-can dump mem:x --dec)" ||
  fail "mpog-can dump mem:x --dec<TAB> lacks --decode-vesc"

if ((failures > 0)); then
  echo "cli_convention: $failures failure(s)" >&2
  exit 1
fi
echo "cli_convention: ok"
