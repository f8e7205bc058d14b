# Sourced by the end-to-end scripts: BUILD_DIR and MOCAP_DIR from the
# command line, a scratch folder to work in (removed on exit, with every
# process still running, unless KEEP_E2E is set: to look at its logs and
# screenshots), and the server.
set -euo pipefail
build=$(cd "$1" && pwd) mocap=$(cd "$2" && pwd)
scripts=$(cd "$(dirname "${BASH_SOURCE[0]}")"/../../scripts && pwd)
work=$(mktemp -d)
trap 'kill $(jobs -p) 2>/dev/null || true; [ -n "${KEEP_E2E:-}" ] || rm -rf "$work"' EXIT
cd "$work"

# Every link is TLS: the server's certificate signed by a CA of our own.
"$scripts"/make-certs.sh certs > /dev/null
tls=(--ca certs/ca.pem)

# add_credential TOKEN_FILE ROLE SESSION NAME: a credential in ./credentials,
# its token in TOKEN_FILE (owner-only, as the clients require).
add_credential() {
  (umask 077 && "$build"/server/posewatch-server credentials add --file credentials \
    --role "$2" --session "$3" --name "$4" > "$1")
}

# start_server PORT (0: any free one): in the background, its pid in $server
# and the port it listens on in ./port; the log is appended to server.log.
# It listens on $server_host, inside a network namespace when $server_ns
# holds the "ip netns exec NS" prefix; its recordings go to $server_data,
# and $server_args are added to its command line.
server_host=127.0.0.1
server_ns=()
server_data=data
server_args=()
start_server() {
  : > port
  "${server_ns[@]}" "$build"/server/posewatch-server --listen "$server_host:$1" --port-file port \
    --db "$mocap"/cmu-cc --data "$server_data" --credentials credentials "${server_args[@]}" \
    --tls-cert certs/server.pem --tls-key certs/server.key \
    --cache "$work"/db.cache >> server.log 2>&1 &
  server=$!
  for _ in $(seq 600); do grep -q "listening on" server.log && [ -s port ] && return; sleep 0.1; done
  cat server.log; echo "the server did not start"; exit 1
}

# check_one_take FOLDER [LOG]: the capture node (its log: LOG, else
# capture.log) had all its samples acknowledged, $samples of them, and the
# session's FOLDER holds one take whose capture log has each of them once,
# and its poses.bvh.
check_one_take() {
  local log=${2:-capture.log}
  samples=$(sed -n 's/.*all \([0-9]*\) samples acknowledged.*/\1/p' "$log")
  [ -n "$samples" ] || { cat "$log"; echo "not every sample was acknowledged"; exit 1; }
  local dir
  dir=$(ls -d "$1"/*/)
  [ "$(echo "$dir" | wc -l)" -eq 1 ] || { echo "the take was split: $dir"; exit 1; }
  "$build"/tests/check_recordings --log "$dir"/capture.pwlog --sites 5 --samples "$samples"
  test -s "$dir"/poses.bvh || { echo "no poses.bvh in $dir"; exit 1; }
}
