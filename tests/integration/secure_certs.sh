#!/bin/bash
# Bad DDS Security credentials stop a process at start with exit 2 and a message naming the file
# and the fault: a tampered certificate (car 0's tracker's, edited to claim another name), an
# expired one (car 0's planner's), a missing one (car 0's farm's), the plant without its key, an
# identity the PKI does not hold. The services take the PKI from MPOG_DDS_SECURITY_DIR, as the
# systemd units do from the car's env file.
#   tests/integration/secure_certs.sh BIN_DIR
set -euo pipefail
bin="$1"
[[ -n ${MPOG_DDS_DOMAIN:-} ]] || exec "$bin/mpog-monitor" claim-domain -- bash "$0" "$@"  # a DDS domain of its own
here=$(cd "$(dirname "$0")" && pwd)
pki=$(mktemp -d /tmp/mpog-secure-certs.XXXXXX)
trap 'rm -rf "$pki"' EXIT
"$here/../../deploy/security/make-pki.sh" "$pki" --cars 2 2>/dev/null
cert="$pki/car0-tracker/cert.pem"
openssl x509 -in "$cert" -outform DER |
  python3 -c "import sys; sys.stdout.buffer.write(sys.stdin.buffer.read().replace(b'car0-tracker', b'car1-tracker'))" |
  openssl x509 -inform DER -out "$cert.t"
mv "$cert.t" "$cert"
"$here/../../deploy/security/make-pki.sh" "$pki" --reissue car0-planner \
  --not-before 20200101000000Z --not-after 20200102000000Z 2>/dev/null
rm "$pki/car0-ne-farm/cert.pem" "$pki/plant/key.pem"
export MPOG_DDS_SECURITY_DIR="$pki"
can="udp://239.0.0.1:$(( 61000 + 10#$MPOG_DDS_DOMAIN ))"  # the claimed domain's bus, as launch.sh's
failed=0
expect() {  # WHAT PATTERN COMMAND...: exit 2 and PATTERN in its output
  local what=$1 pattern=$2 rc=0 out
  shift 2
  out=$(timeout 30 "$@" 2>&1) || rc=$?
  if [[ $rc -ne 2 ]] || ! grep -qF -- "$pattern" <<<"$out"; then
    echo "secure_certs: FAIL: $what: exit $rc, expected 2 and '$pattern' in: $out" >&2
    failed=1
  else
    echo "secure_certs: $what: exit 2: $(grep -F -- "$pattern" <<<"$out" | head -1)"
  fi
}
expect "tampered certificate" "$pki/car0-tracker/cert.pem' does not verify against the CA" \
  "$bin/mpog-tracker" --car 0 --can "$can"
expect "expired certificate" "certificate has expired" "$bin/mpog-planner" --car 0
expect "missing certificate" "$pki/car0-ne-farm/cert.pem' cannot be read" "$bin/mpog-ne-farm" --car 0
expect "missing key" "$pki/plant/key.pem' cannot be read" "$bin/mpog-plant" --car "0:$can" --duration-s 1
expect "unknown identity" "$pki/car7-planner/cert.pem" \
  "$bin/mpog-plan-replay" --car 1 --dds.security.identity car7-planner
exit $failed
