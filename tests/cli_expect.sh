#!/bin/sh
# cli_expect.sh RC PATTERN COMMAND [ARGS...]: runs COMMAND, passes when it exits with RC and its
# output (stdout and stderr) contains PATTERN (a fixed string).
want_rc=$1
pattern=$2
shift 2
out=$("$@" 2>&1)
rc=$?
printf '%s\n' "$out"
if [ "$rc" -ne "$want_rc" ]; then
  echo "cli_expect: exit code $rc, expected $want_rc" >&2
  exit 1
fi
if ! printf '%s\n' "$out" | grep -F -q -e "$pattern"; then
  echo "cli_expect: output lacks '$pattern'" >&2
  exit 1
fi
exit 0
