#!/usr/bin/env bash
# Configuration files as an installer writes them: posewatch-server and
# posewatch-capture run from TOML files (flags override them), --check-config
# prints what they would run with, and a bad file stops them with FILE:LINE
# and the key. Usage: config_cli.sh BUILD_DIR MOCAP_DIR
set -euo pipefail
build=$(cd "$1" && pwd) mocap=$(cd "$2" && pwd)
server=$build/server/posewatch-server capture=$build/capture_node/posewatch-capture
work=$(mktemp -d)
pids=()
trap 'kill "${pids[@]}" 2>/dev/null || true; rm -rf "$work"' EXIT
cd "$work"
fail() { echo "FAIL: $*"; exit 1; }
(umask 077 && "$server" credentials add --file creds.toml --role capture --session p1 --name laptop > cap.token 2>/dev/null)

cat > server.toml <<TOML
# posewatch-server
listen = "127.0.0.1:0"
db = ["$mocap/xia"]
credentials = "creds.toml"
data = "recordings"
port-file = "port"
insecure-loopback = true
method = "knn"
max-other-sets = 2
max-unauthenticated-per-address = 4
idle-timeout = 30.5
TOML
out=$("$server" --config server.toml --check-config) || fail "--check-config of a good file: $out"
for expect in 'method="knn"' 'max-other-sets=2' 'max-unauthenticated-per-address=4' 'idle-timeout=30.5'; do
  grep -qx "$expect" <<< "$out" || fail "no $expect in: $out"
done
out=$("$server" --config server.toml --check-config --method olng) || fail "$out"
grep -qx 'method="olng"' <<< "$out" || fail "the command line did not override the file: $out"

bad() {  # bad NAME CONTENT EXPECTED
  printf '%b' "$2" > "$1"
  out=$("$server" --config "$1" --check-config 2>&1) && fail "$1 was taken: $out"
  grep -qF -- "$3" <<< "$out" || fail "$1: expected '$3', got: $out"
}
ok='db = ["x"]\ncredentials = "creds.toml"\ninsecure-loopback = true\n'
bad unknown.toml "listen = \"127.0.0.1:0\"\nlisen = 3\n" "unknown.toml:2: unknown key 'lisen'"
bad list.toml "${ok}listen = [\"a\", \"b\"]\n" "list.toml:4: listen takes one value, not a list"
bad syntax.toml "${ok}method = \n" "syntax.toml:4: "
bad number.toml "${ok}max-other-sets = \"many\"\n" "number.toml:4: max-other-sets: Could not convert"
bad table.toml "${ok}[method]\nx = 1\n" "table.toml:4: method: expected a string, number or true/false"
bad method.toml "${ok}method = \"best\"\n" "--method (method.toml:4): unknown method 'best'"
bad limit.toml "${ok}hello-timeout = 0\n" "limit.toml:4: hello-timeout: "
# A broken default file (a conffile kept across an upgrade): --help and the
# credentials subcommand still work; running says what is wrong with it.
printf 'lisen = 1\n' > broken.toml
POSEWATCH_DEFAULT_CONFIG=broken.toml "$server" --help > /dev/null || fail "--help with a broken default file"
POSEWATCH_DEFAULT_CONFIG=broken.toml "$server" credentials list --file creds.toml > /dev/null ||
  fail "credentials list with a broken default file"
out=$(POSEWATCH_DEFAULT_CONFIG=broken.toml "$server" 2>&1) && fail "a broken default file was taken"
grep -qF "broken.toml:1: unknown key 'lisen'" <<< "$out" || fail "said: $out"
# A key the command line overrides is not blamed on the file.
out=$("$server" --config number.toml --max-other-sets lots 2>&1) && fail "took 'lots'"
grep -qF "number.toml" <<< "$out" && fail "blamed the file for the command line: $out"

out=$("$server" --config missing.toml 2>&1) && fail "a missing --config file was taken"
grep -qF "missing.toml" <<< "$out" || fail "said: $out"

# NATS: several servers in one value or several; a mistyped one stops the
# server at once (only a NATS that is away is waited for).
out=$("$server" --config server.toml --nats nats://a:4222,nats://b:4222 --nats nats://c:4222 \
  --check-config) || fail "$out"
grep -qxF 'nats=["nats://a:4222", "nats://b:4222", "nats://c:4222"]' <<< "$out" || fail "said: $out"
out=$(timeout 20 "$server" --config server.toml --nats nats://127.0.0.1:1 --nats-lease 2 2>&1) &&
  fail "took a lease of 2 s"
grep -qF "not in range" <<< "$out" || fail "--nats-lease 2: $out"
for url in localhost:4222 nats://host http://host:4222 nats://host:42x; do
  out=$(timeout 20 "$server" --config server.toml --nats "$url" 2>&1) && fail "took --nats $url"
  grep -qF "'$url' is not nats://HOST:PORT" <<< "$out" || fail "--nats $url: $out"
done

cat > capture.toml <<TOML
server = "127.0.0.1:PORT"
session = "p1"
token-file = "cap.token"
insecure-loopback = true
source = "simulate:$mocap/xia/$(ls "$mocap"/xia | grep -m1 '\.bvh$')"
fast = true
spool = "spool"
TOML
"$server" --config server.toml > server.log 2>&1 &
pids+=($!)
for _ in $(seq 600); do [ -s port ] && break; sleep 0.1; done
[ -s port ] || { cat server.log; fail "the server from server.toml did not start"; }
sed -i "s/PORT/$(cat port)/" capture.toml
out=$("$capture" --config capture.toml --check-config) || fail "capture --check-config: $out"
grep -qx 'session="p1"' <<< "$out" || fail "said: $out"
out=$("$capture" --config capture.toml 2>&1) || { cat server.log; fail "capture from capture.toml: $out"; }
grep -q "samples acknowledged" <<< "$out" || fail "said: $out"
echo "config cli: ok"
