#!/usr/bin/env bash
# Makes the DDS Security credentials of one mpog deployment (Fast DDS's builtin plugins
# DDS:Auth:PKI-DH, DDS:Access:Permissions, DDS:Crypto:AES-GCM-GMAC; docs/operations.md, "DDS
# Security"), with openssl:
#   DIR/ca.pem, DIR/ca/key.pem   the CA (ECDSA P-256, self-signed): identity CA and permissions CA
#   DIR/governance.xml, .p7s     the domain's rules, signed by the CA: no unauthenticated
#                                participant, discovery and liveliness encrypted, every topic
#                                with read and write access control, its data and submessages
#                                encrypted (AES-GCM, which authenticates: signed and encrypted)
#   DIR/NAME/cert.pem, key.pem   one identity per participant (CN=NAME, O=mpog), signed by the CA;
#                                its grant names it as Fast DDS compares it, in RFC 2253 form
#   DIR/NAME/permissions.xml, .p7s  what NAME may publish and subscribe to, signed by the CA
# NAME: carK-ne-farm, carK-planner, carK-tracker for K = 0 .. CARS-1, plant, monitor.
# A participant is configured with DIR and NAME (MPOG_DDS_SECURITY_DIR or --dds.security.dir, and
# --dds.security.identity, whose default is the service's own NAME).
#
#   deploy/security/make-pki.sh DIR [--cars N] [--days D] [--domains MIN-MAX]
#   deploy/security/make-pki.sh DIR --reissue NAME [--days D | --not-before T --not-after T]
#   --cars N: identities for cars 0 .. N-1 (default 4, the most cars a game plays).
#   --days D: the certificates' and permissions' validity from now (default 365).
#   --domains MIN-MAX: the DDS domains the governance and permissions cover (default 0-232).
#   --reissue NAME: a new certificate for an existing identity (same key, permissions kept), e.g.
#   before it expires; T as openssl ca takes it, YYYYMMDDHHMMSSZ.
# A DIR that already holds a CA keeps it: identities present are kept, missing ones are made, so a
# rerun with more cars adds them. Exit 0; 2 on usage; 1 when openssl fails.
set -euo pipefail

usage() { awk 'NR > 1 { if (!/^#/) exit; sub(/^# ?/, ""); print }' "$0"; }
[[ $# -ge 1 && $1 != -* ]] || { [[ ${1:-} == -h || ${1:-} == --help ]] && { usage; exit 0; }; usage >&2; exit 2; }
dir=$1
shift
cars=4
days=365
domains=0-232
reissue=""
not_before=""
not_after=""
while [[ $# -gt 0 ]]; do
  [[ $# -ge 2 ]] || { echo "make-pki.sh: $1 needs a value" >&2; exit 2; }
  case "$1" in
    --cars) cars=$2 ;;
    --days) days=$2 ;;
    --domains) domains=$2 ;;
    --reissue) reissue=$2 ;;
    --not-before) not_before=$2 ;;
    --not-after) not_after=$2 ;;
    *) echo "make-pki.sh: unknown argument '$1'" >&2; usage >&2; exit 2 ;;
  esac
  shift 2
done
[[ $cars =~ ^[1-9][0-9]?$ ]] || { echo "make-pki.sh: --cars '$cars' is not an integer 1..99" >&2; exit 2; }
[[ $days =~ ^[1-9][0-9]*$ ]] || { echo "make-pki.sh: --days '$days' is not an integer >= 1" >&2; exit 2; }
[[ $domains =~ ^([0-9]+)-([0-9]+)$ ]] && (( BASH_REMATCH[1] <= BASH_REMATCH[2] && BASH_REMATCH[2] <= 232 )) ||
  { echo "make-pki.sh: --domains '$domains' is not MIN-MAX within 0-232" >&2; exit 2; }
dmin=${BASH_REMATCH[1]}
dmax=${BASH_REMATCH[2]}
for t in "$not_before" "$not_after"; do
  [[ -z $t || $t =~ ^[0-9]{14}Z$ ]] || { echo "make-pki.sh: time '$t' is not YYYYMMDDHHMMSSZ" >&2; exit 2; }
done
[[ -z $not_before && -z $not_after ]] || [[ -n $reissue && -n $not_before && -n $not_after ]] ||
  { echo "make-pki.sh: --not-before and --not-after go together, with --reissue" >&2; exit 2; }
command -v openssl >/dev/null || { echo "make-pki.sh: openssl not found (deploy/install-deps.sh)" >&2; exit 1; }

mkdir -p "$dir/ca"
dir=$(cd "$dir" && pwd)
umask 077  # private keys readable by their owner only
ca="$dir/ca"
cat >"$ca/openssl.cnf" <<EOF
[ ca ]
default_ca = mpog
[ mpog ]
dir = $ca
database = $ca/index.txt
serial = $ca/serial
new_certs_dir = $ca/issued
certificate = $dir/ca.pem
private_key = $ca/key.pem
default_md = sha256
policy = anything
unique_subject = no
copy_extensions = none
[ anything ]
commonName = supplied
organizationName = optional
[ identity ]
basicConstraints = critical, CA:false
keyUsage = critical, digitalSignature, keyAgreement
[ req ]
distinguished_name = dn
[ dn ]
[ ca_ext ]
basicConstraints = critical, CA:true
keyUsage = critical, keyCertSign, cRLSign, digitalSignature
subjectKeyIdentifier = hash
EOF
if [[ ! -s $dir/ca.pem ]]; then
  mkdir -p "$ca/issued"
  : >"$ca/index.txt"
  echo 01 >"$ca/serial"
  openssl ecparam -name prime256v1 -genkey -noout -out "$ca/key.pem"
  openssl req -new -x509 -key "$ca/key.pem" -sha256 -days $(( days * 10 )) -subj "/CN=mpog CA/O=mpog" \
    -config "$ca/openssl.cnf" -extensions ca_ext -out "$dir/ca.pem"
fi

# The date form of the permissions' validity (XML dateTime) from openssl's.
xml_time() { date -u -d "@$1" +%Y-%m-%dT%H:%M:%S; }

sign_xml() {  # FILE.xml -> FILE.p7s, S/MIME signed by the CA (clear text, as the plugins read it)
  openssl smime -sign -in "$1.xml" -text -out "$1.p7s" -signer "$dir/ca.pem" -inkey "$ca/key.pem"
}

issue_cert() {  # NAME: DIR/NAME/cert.pem for DIR/NAME/key.pem (made if absent)
  local name=$1 d="$dir/$1"
  mkdir -p "$d"
  [[ -s $d/key.pem ]] || openssl ecparam -name prime256v1 -genkey -noout -out "$d/key.pem"
  openssl req -new -key "$d/key.pem" -subj "/CN=$name/O=mpog" -config "$ca/openssl.cnf" -out "$d/req.pem"
  local dates=(-days "$days")
  [[ -z $not_before ]] || dates=(-startdate "$not_before" -enddate "$not_after")
  openssl ca -batch -notext -config "$ca/openssl.cnf" -extensions identity "${dates[@]}" \
    -in "$d/req.pem" -out "$d/cert.pem" 2>"$d/ca.log" ||
    { cat "$d/ca.log" >&2; echo "make-pki.sh: openssl ca failed for $name" >&2; exit 1; }
  rm -f "$d/req.pem" "$d/ca.log"
}

topics_xml() {  # TOPIC... -> <topic> lines
  local t
  for t in "$@"; do printf '            <topic>%s</topic>\n' "$t"; done
}

# The topic names (common/dds/topics.h): car K's EgoPlan has a topic of its own, so that the
# permissions can give it to car K's planner and tracker alone.
state=mpog/vehicle_state
modes=mpog/game_modes
belief=mpog/belief
status=mpog/tracker_status
plan_of() { echo "mpog/ego_plan/car$1"; }

write_permissions() {  # NAME "PUBLISHED TOPICS" "SUBSCRIBED TOPICS"
  local name=$1 d="$dir/$1" now end
  now=$(date -u +%s)
  end=$(( now + days * 86400 ))
  # shellcheck disable=SC2086  # the topic lists split on spaces
  {
    cat <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- mpog DDS permissions of $name (deploy/security/make-pki.sh; docs/operations.md). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="$name">
      <subject_name>O=mpog,CN=$name</subject_name>
      <validity>
        <not_before>$(xml_time $(( now - 3600 )))</not_before>
        <not_after>$(xml_time "$end")</not_after>
      </validity>
      <allow_rule>
        <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>
EOF
    if [[ -n $2 ]]; then
      printf '        <publish>\n          <topics>\n'; topics_xml $2; printf '          </topics>\n        </publish>\n'
    fi
    if [[ -n $3 ]]; then
      printf '        <subscribe>\n          <topics>\n'; topics_xml $3; printf '          </topics>\n        </subscribe>\n'
    fi
    cat <<EOF
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
EOF
  } >"$d/permissions.xml"
  sign_xml "$d/permissions"
}

if [[ -n $reissue ]]; then
  [[ -s $dir/$reissue/key.pem && -s $dir/$reissue/permissions.p7s ]] ||
    { echo "make-pki.sh: --reissue '$reissue': no such identity in $dir" >&2; exit 2; }
  issue_cert "$reissue"
  echo "make-pki.sh: reissued $dir/$reissue/cert.pem" >&2
  exit 0
fi

cat >"$dir/governance.xml" <<EOF
<?xml version="1.0" encoding="UTF-8"?>
<!-- mpog DDS governance (deploy/security/make-pki.sh; docs/operations.md, "DDS Security"). -->
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>$dmin</min><max>$dmax</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>NONE</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>ENCRYPT</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
EOF
sign_xml "$dir/governance"

made=0
identity() {  # NAME "PUBLISHED" "SUBSCRIBED"
  if [[ ! -s $dir/$1/cert.pem ]]; then
    issue_cert "$1"
    made=$((made + 1))
  fi
  write_permissions "$@"
}
identity plant "$state" ""
identity monitor "" "mpog/*"
for (( k = 0; k < cars; k++ )); do
  identity "car$k-ne-farm" "$modes" "$state $status"
  identity "car$k-planner" "$(plan_of "$k") $belief" "$state $modes $status"
  identity "car$k-tracker" "$status" "$state $(plan_of "$k") $status"
done
echo "make-pki.sh: $dir: CA, governance, $((cars * 3 + 2)) identities ($made new)" >&2
