# Helpers the integration scripts share; source it after defining $bin (the binaries), $tmp (the
# script's scratch directory) and fail() (how the script reports a failure and exits).
mon() { "$bin/mpog-monitor" "$@"; }
expect_exit() {  # code, pattern, command...: the command exits with code and says pattern
  local code=$1 pattern=$2; shift 2
  local rc=0
  "$@" >"$tmp/out" 2>&1 || rc=$?
  [[ $rc -eq $code ]] || fail "$*: exit $rc, expected $code: $(cat "$tmp/out")"
  grep -q -- "$pattern" "$tmp/out" || fail "$*: no '$pattern' in: $(cat "$tmp/out")"
}
