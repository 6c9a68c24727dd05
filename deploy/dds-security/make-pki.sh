#!/usr/bin/env bash
# DDS Security material for clearcert with openssl: an identity CA, a permissions CA, one
# identity (key + certificate) per participant, the governance document and one permissions
# document per participant, both S/MIME-signed by the permissions CA — what Fast DDS's
# builtin PKI-DH, Access-Permissions and AES-GCM-GMAC plugins read.
#
#   deploy/dds-security/make-pki.sh [--key-group GROUP] [OUT_DIR] [PARTICIPANT...]
#     OUT_DIR      default deploy/dds-security/out
#     PARTICIPANT  default "evaluator planner"; a name containing "evaluator" may publish
#                  certificates and residual reports and read queries and outcomes, any other
#                  name is a planner (the reverse).
#     --key-group  each participant's <name>_key.pem becomes 0640 and group GROUP, so that a
#                  service running as a member of it (the evaluator unit's clearcert,
#                  deploy/systemd/clearcert.sysusers) can read it; without it the keys are 0600,
#                  readable by their owner only. The CA keys stay 0600 either way.
# Governance: unauthenticated participants are refused, join access control is on, and
# discovery, liveliness, RTPS messages and every clearcert topic are encrypted.
#
# Which files go where. Whoever holds a CA key can mint identities and permissions for any
# topic, and a participant's key is that participant: so no host gets more than its own.
#   OUT_DIR/ca/      the CAs' keys and certificates and the unsigned documents: stay on the
#                    machine that runs this script (the CA host), never on a vehicle.
#   OUT_DIR/<name>/  one participant's bundle, copied to that participant's host only:
#                    identity_ca.pem, permissions_ca.pem, governance.p7s, <name>_cert.pem,
#                    <name>_key.pem, <name>_permissions.p7s (what deploy/evaluator.yaml and
#                    clearcert-replay-planner --security-dir read).
# A second run reuses the CAs and each existing identity, and adds the participants named.
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
usage="usage: make-pki.sh [--key-group GROUP] [OUT_DIR] [PARTICIPANT...]"
key_group=
while [[ ${1:-} == -* ]]; do
  case $1 in
    --key-group)
      [[ $# -ge 2 && -n $2 ]] || { echo "make-pki: --key-group needs a group; $usage" >&2; exit 2; }
      key_group=$2; shift 2 ;;
    -h | --help) sed -n '2,27p' "$0"; exit 0 ;;
    --) shift; break ;;
    *) echo "make-pki: unknown option $1; $usage" >&2; exit 2 ;;
  esac
done
# Checked before anything is written: a typo must not leave keys the service cannot read.
if [[ -n $key_group ]] && ! getent group "$key_group" >/dev/null; then
  echo "make-pki: no group $key_group (for clearcert: systemd-sysusers, deploy/systemd/clearcert.sysusers)" >&2
  exit 2
fi
out=${1:-$here/out}
shift || true
participants=("$@")
((${#participants[@]})) || participants=(evaluator planner)
# A name is a directory beside ca/ and part of file names: checked before anything is written.
for name in "${participants[@]}"; do
  [[ $name =~ ^[A-Za-z0-9_][A-Za-z0-9_.-]*$ && $name != ca ]] ||
    { echo "make-pki: bad participant name '$name' (letters, digits, _ . -; not ca)" >&2; exit 2; }
done
# Before ca/ existed, the CA keys lay beside every participant's files in OUT_DIR itself.
if [[ -f $out/identity_ca_key.pem || -f $out/permissions_ca_key.pem ]]; then
  echo "make-pki: $out holds CA keys beside the participants' files (the layout before ca/)." >&2
  echo "  Keep the CAs: mkdir $out/ca && mv $out/{identity,permissions}_ca{,_key}.pem $out/ca/" >&2
  echo "  then run again and copy each host its own bundle; or use a new OUT_DIR." >&2
  exit 1
fi
mkdir -p "$out/ca"
chmod 700 "$out/ca"
cd "$out/ca"
days=3650
subject_base="/C=DE/ST=BY/O=clearcert"

make_ca() {  # name
  openssl ecparam -name prime256v1 -genkey -noout -out "$1_key.pem"
  openssl req -x509 -new -key "$1_key.pem" -sha256 -days "$days" -subj "$subject_base/CN=clearcert $1" \
    -out "$1.pem" 2>/dev/null
}
[[ -f identity_ca.pem ]] || make_ca identity_ca
[[ -f permissions_ca.pem ]] || make_ca permissions_ca
chmod 600 identity_ca_key.pem permissions_ca_key.pem

sign() {  # in out
  openssl smime -sign -in "$1" -text -out "$2" -signer permissions_ca.pem -inkey permissions_ca_key.pem
}

cat >governance.xml <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains><id_range><min>0</min><max>232</max></id_range></domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>ENCRYPT</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>clearcert/v2/*</topic_expression>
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
XML
sign governance.xml governance.p7s

topics() {  # publish|subscribe role
  local evaluator_pub=(clearcert/v2/certificate clearcert/v2/residual)
  local planner_pub=(clearcert/v2/query clearcert/v2/outcome)
  local list
  if [[ ($1 == publish && $2 == evaluator) || ($1 == subscribe && $2 == planner) ]]; then
    list=("${evaluator_pub[@]}")
  else
    list=("${planner_pub[@]}")
  fi
  for t in "${list[@]}"; do printf '            <topic>%s</topic>\n' "$t"; done
}

for name in "${participants[@]}"; do
  role=planner
  [[ $name == *evaluator* ]] && role=evaluator
  bundle=../$name
  mkdir -p "$bundle"
  if [[ ! -f $bundle/${name}_cert.pem ]]; then
    # Created unreadable to others, not made so afterwards.
    (umask 077; openssl ecparam -name prime256v1 -genkey -noout -out "$bundle/${name}_key.pem")
    openssl req -new -key "$bundle/${name}_key.pem" -subj "$subject_base/CN=$name" -out "$name.csr" 2>/dev/null
    openssl x509 -req -in "$name.csr" -CA identity_ca.pem -CAkey identity_ca_key.pem -CAcreateserial \
      -days "$days" -sha256 -out "$bundle/${name}_cert.pem" 2>/dev/null
    rm -f "$name.csr"
  fi
  # Set on every run, so that a second run with or without --key-group says who reads the key.
  if [[ -n $key_group ]]; then
    chgrp "$key_group" "$bundle/${name}_key.pem"
    chmod 640 "$bundle/${name}_key.pem"
  else
    chmod 600 "$bundle/${name}_key.pem"
  fi
  # The subject exactly as Fast DDS compares it (RFC 2253 order).
  subject=$(openssl x509 -in "$bundle/${name}_cert.pem" -noout -subject -nameopt RFC2253 | sed 's/^subject=//')
  # The grant is valid as long as the identity it is for: it was fixed to 2020–2035 while
  # identities got $days days, so a grant could expire years before its identity, or be
  # expired already when made. Fast DDS reads these times without a zone, in its local time
  # (mktime): not_before a day early keeps a fresh grant valid in every zone, and the
  # identity's own notBefore still bounds when it authenticates.
  cert_date() { openssl x509 -in "$bundle/${name}_cert.pem" -noout "-$1" | cut -d= -f2; }
  not_before=$(date -u -d "@$(($(date -u -d "$(cert_date startdate)" +%s) - 86400))" +%Y-%m-%dT%H:%M:%S)
  not_after=$(date -u -d "$(cert_date enddate)" +%Y-%m-%dT%H:%M:%S)
  cat >"${name}_permissions.xml" <<XML
<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"
     xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="${name}">
      <subject_name>${subject}</subject_name>
      <validity>
        <not_before>${not_before}</not_before>
        <not_after>${not_after}</not_after>
      </validity>
      <allow_rule>
        <domains><id_range><min>0</min><max>232</max></id_range></domains>
        <publish>
          <topics>
$(topics publish "$role")
          </topics>
        </publish>
        <subscribe>
          <topics>
$(topics subscribe "$role")
          </topics>
        </subscribe>
      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
XML
  sign "${name}_permissions.xml" "$bundle/${name}_permissions.p7s"
  # The public half of the trust anchors, and the domain's rules: every participant needs them.
  cp identity_ca.pem permissions_ca.pem governance.p7s "$bundle/"
done
echo "make-pki: wrote $out"
echo "  $out/ca/: the CA keys; keep them on this machine, never copy them to a vehicle"
for name in "${participants[@]}"; do
  echo "  $out/$name/: copy to the host of $name only (${name}_cert.pem, ${name}_key.pem, ${name}_permissions.p7s, identity_ca.pem, permissions_ca.pem, governance.p7s)"
done
if [[ -n $key_group ]]; then echo "  each <name>_key.pem: mode 0640, group $key_group"; fi
