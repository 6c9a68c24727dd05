#!/usr/bin/env bash
# Development CA and a server certificate for clearcert-calibration, with openssl.
#   deploy/certs/make-dev-certs.sh [--key-group GROUP] OUT_DIR [SERVER_NAME...]
# Writes OUT_DIR/ca.crt, ca.key, server.crt, server.key. The server certificate carries the
# given DNS names (default: localhost) plus IP 127.0.0.1. For development and tests only:
# production certificates come from the fleet's PKI.
# --key-group GROUP  server.key becomes 0640 and group GROUP, so that a service running as a
#                    member of it (the systemd units' clearcert, deploy/systemd/clearcert.sysusers)
#                    can read it; without it the key is 0600, readable by its owner only.
#                    ca.key stays 0600 either way: no service needs it.
set -euo pipefail
usage="usage: make-dev-certs.sh [--key-group GROUP] OUT_DIR [SERVER_NAME...]"
key_group=
while [[ ${1:-} == -* ]]; do
  case $1 in
    --key-group)
      [[ $# -ge 2 && -n $2 ]] || { echo "make-dev-certs: --key-group needs a group; $usage" >&2; exit 2; }
      key_group=$2; shift 2 ;;
    -h | --help) sed -n '2,10p' "$0"; exit 0 ;;
    --) shift; break ;;
    *) echo "make-dev-certs: unknown option $1; $usage" >&2; exit 2 ;;
  esac
done
(($#)) || { echo "$usage" >&2; exit 2; }
out=$1
shift
# Checked before anything is written: a typo must not leave a key nobody can use.
if [[ -n $key_group ]] && ! getent group "$key_group" >/dev/null; then
  echo "make-dev-certs: no group $key_group (for clearcert: systemd-sysusers, deploy/systemd/clearcert.sysusers)" >&2
  exit 2
fi
names=("${@:-localhost}")
mkdir -p "$out"
cd "$out"
umask 077

san="IP:127.0.0.1"
for n in "${names[@]}"; do san="$san,DNS:$n"; done

openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes -days 30 \
  -subj "/CN=clearcert development CA" -keyout ca.key -out ca.crt \
  -addext "basicConstraints=critical,CA:TRUE" -addext "keyUsage=critical,keyCertSign,cRLSign" \
  2>/dev/null
openssl req -newkey ec -pkeyopt ec_paramgen_curve:prime256v1 -nodes \
  -subj "/CN=${names[0]}" -keyout server.key -out server.csr 2>/dev/null
printf 'subjectAltName=%s\nextendedKeyUsage=serverAuth\nbasicConstraints=CA:FALSE\n' "$san" \
  > server.ext
openssl x509 -req -in server.csr -CA ca.crt -CAkey ca.key -CAcreateserial -days 30 \
  -extfile server.ext -out server.crt 2>/dev/null
rm -f server.csr server.ext ca.srl
chmod 644 ca.crt server.crt
chmod 600 ca.key server.key
if [[ -n $key_group ]]; then
  chgrp "$key_group" server.key
  chmod 640 server.key
fi
echo "wrote $out/{ca.crt,ca.key,server.crt,server.key} for ${names[*]} and 127.0.0.1"
if [[ -n $key_group ]]; then echo "server.key: mode 0640, group $key_group"; fi
