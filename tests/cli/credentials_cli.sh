#!/usr/bin/env bash
# posewatch-server credentials add|list|revoke as an administrator runs it,
# and the file and token checks of the server and the clients.
# Usage: credentials_cli.sh BUILD_DIR
set -euo pipefail
build=$(cd "$1" && pwd)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
server=$build/server/posewatch-server
fail() { echo "FAIL: $*"; exit 1; }

token=$("$server" credentials add --file creds.toml --name "Nurse Jo" --role clinic --session '*')
[[ $token =~ ^[0-9a-f]{16}\.[0-9a-f]{64}$ ]] || fail "the token printed is '$token'"
"$server" credentials add --file creds.toml --name laptop --role capture --session bed-1 > laptop.token
[ "$(stat -c %a creds.toml)" = 600 ] || fail "creds.toml is $(stat -c %a creds.toml)"
grep -q "${token#*.}" creds.toml && fail "the secret is in the file"
"$server" credentials list --file creds.toml | grep -q "Nurse Jo" || fail "list lacks the nurse"
id=${token%%.*}
"$server" credentials revoke --file creds.toml "$id" 2> revoke.log
"$server" credentials list --file creds.toml | grep "$id" | grep -q revoked || fail "not revoked"
out=$("$server" credentials add --file creds.toml --name x --role family --session '*' 2>&1) &&
  fail "a family credential for every session was accepted"
[[ $out == *"family credential names its sessions"* ]] || fail "$out"

# The server refuses a credentials file others may read, and says how to fix it.
chmod 644 creds.toml
out=$("$server" --db /nonexistent --credentials creds.toml 2>&1) && fail "started"
[[ $out == *"chmod 600 creds.toml"* ]] || fail "$out"

# Clients take the token from an owner-only file or the environment, never the command line.
capture=$build/capture_node/posewatch-capture
out=$(env -u POSEWATCH_TOKEN "$capture" --session bed-1 --source simulate:none.bvh 2>&1) &&
  fail "ran without a token"
[[ $out == *"--token-file"* ]] || fail "$out"
chmod 644 laptop.token
out=$("$capture" --session bed-1 --token-file laptop.token --source simulate:none.bvh 2>&1) &&
  fail "took an open token file"
[[ $out == *"chmod 600 laptop.token"* ]] || fail "$out"
out=$("$capture" --session bed-1 --token secret --source simulate:none.bvh 2>&1) &&
  fail "took --token"
echo "credentials: all checks passed"
