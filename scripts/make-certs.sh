#!/usr/bin/env bash
# Makes a small certificate authority and a server certificate signed by it,
# with the openssl command, for a clinic's own installation, the demo and
# the tests:
#   scripts/make-certs.sh DIR [NAME...]
# DIR/ca.pem        give this to every capture node and viewer (--ca)
# DIR/server.pem    the server's certificate (--tls-cert), for NAMEs
#                   (host names or IP addresses; 127.0.0.1 and localhost always)
# DIR/server.key    its key (--tls-key), owner-only; the CA's key is ca.key
# It prints the server certificate's SHA-256, for clients that pin it (--pin).
set -euo pipefail
dir=${1:?usage: make-certs.sh DIR [NAME...]}
shift
mkdir -p "$dir"
umask 077
san="DNS:localhost,IP:127.0.0.1"
for name in "$@"; do
  if [[ $name =~ ^[0-9.]+$ || $name == *:* ]]; then san+=",IP:$name"; else san+=",DNS:$name"; fi
done
openssl req -x509 -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes -days 3650 \
  -subj "/CN=posewatch clinic CA" -keyout "$dir/ca.key" -out "$dir/ca.pem" 2>/dev/null
openssl req -newkey ec -pkeyopt ec_paramgen_curve:P-256 -nodes \
  -subj "/CN=${1:-localhost}" -keyout "$dir/server.key" -out "$dir/server.csr" 2>/dev/null
printf 'subjectAltName=%s\nbasicConstraints=CA:FALSE\nextendedKeyUsage=serverAuth\n' "$san" \
  > "$dir/server.ext"
openssl x509 -req -in "$dir/server.csr" -CA "$dir/ca.pem" -CAkey "$dir/ca.key" \
  -CAcreateserial -days 825 -extfile "$dir/server.ext" -out "$dir/server.pem" 2>/dev/null
rm -f "$dir/server.csr" "$dir/server.ext" "$dir/ca.srl"
chmod 644 "$dir/ca.pem" "$dir/server.pem"
openssl x509 -in "$dir/server.pem" -noout -fingerprint -sha256 | sed 's/^.*=//; s/://g' | tr A-F a-f
