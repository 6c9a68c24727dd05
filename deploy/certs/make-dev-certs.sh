#!/usr/bin/env bash
# Development CA and a server certificate for clearcert-calibration, with openssl.
#   deploy/certs/make-dev-certs.sh OUT_DIR [SERVER_NAME...]
# Writes OUT_DIR/ca.crt, ca.key, server.crt, server.key. The server certificate carries the
# given DNS names (default: localhost) plus IP 127.0.0.1. For development and tests only:
# production certificates come from the fleet's PKI.
set -euo pipefail
out=${1:?usage: make-dev-certs.sh OUT_DIR [SERVER_NAME...]}
shift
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
echo "wrote $out/{ca.crt,ca.key,server.crt,server.key} for ${names[*]} and 127.0.0.1"
