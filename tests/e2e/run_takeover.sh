#!/usr/bin/env bash
# A server's machine dies mid-take (SIGKILL, its data folder gone). The
# capture node, given both servers' addresses, goes on to the standby, which
# has a data folder of its own. With the samples replicated in JetStream
# (--nats), the standby carries the take on from the stream: the node is not
# asked again for what the dead server acknowledged, and the standby's
# recording holds every sample exactly once. It takes the session only once
# the dead server's lease on it has run out (3 s). Viewers of the patient
# watch on the standby throughout: they see the first server's poses through
# the cluster's relay, then the standby's own, on the same connection.
# It prints how long after the kill the node was on the standby.
# Usage: run_takeover.sh BUILD_DIR MOCAP_DIR (NATS_LEASE: --nats-lease, the server's default if unset)
source "$(dirname "$0")"/e2e_common.sh
take=$mocap/cmu-cc/005_08.bvh
add_credential node.token capture bed-12 "bed-12 laptop"
add_credential nurse.token clinic '*' "Nurse Jo"
viewer_env=(env "ASAN_OPTIONS=${ASAN_OPTIONS:-}:detect_leaks=0")
# watch NAME ARGS...: a headless viewer of bed-12 on the standby, in the background.
watch() {
  local name=$1
  shift
  "${viewer_env[@]}" xvfb-run -a "$build"/viewer/posewatch-viewer --server 127.0.0.1:"$port_b" \
    --session bed-12 --token-file nurse.token "${tls[@]}" --headless --width 320 --height 240 \
    --record "$name".bvh "$@" > "$name".log 2>&1 &
}

mkdir nats
# Debian puts it in /usr/sbin, which a user's PATH may not have.
"$(command -v nats-server || echo /usr/sbin/nats-server)" -js -a 127.0.0.1 -p -1 -sd nats/store --ports_file_dir nats -l nats/nats.log &
for _ in $(seq 100); do ls nats/*.ports > /dev/null 2>&1 && break; sleep 0.1; done
nats_url=$(sed -n 's/.*"\(nats:[^"]*\)".*/\1/p' nats/*.ports)
[ -n "$nats_url" ] || { cat nats/nats.log; echo "nats-server did not start"; exit 1; }

lease=(${NATS_LEASE:+--nats-lease "$NATS_LEASE"})
server_args=(--nats "$nats_url" --nats-name server-b "${lease[@]}")
server_data=data-b
start_server 0
standby=$server port_b=$(cat port)
server_args=(--nats "$nats_url" --nats-name server-a "${lease[@]}")
server_data=data-a
start_server 0
port_a=$(cat port)
watch throughout --frames 1000000 --exit-when-ended --timeout 60
throughout=$!
for _ in $(seq 300); do grep -q "viewer 'posewatch-viewer'" server.log && break; sleep 0.1; done
"$build"/capture_node/posewatch-capture --server 127.0.0.1:"$port_a" --server 127.0.0.1:"$port_b" \
  --session bed-12 --token-file node.token "${tls[@]}" --source simulate:"$take" --spool spool \
  > capture.log 2>&1 &
capture=$!
# The node is on A: a viewer on B gets A's poses, relayed.
watch relayed --frames 20 --timeout 20
wait $! || { cat relayed.log; echo "no poses relayed from A to a viewer on B"; exit 1; }
grep -q "connected to 127.0.0.1:$port_b" capture.log && { echo "the node left A too soon"; exit 1; }
killed=$(date +%s.%N)
kill -KILL $server
wait $server 2>/dev/null || true
rm -rf data-a
echo "server A and its disk gone mid-take"
wait $capture || { cat capture.log server.log; echo "the capture node failed"; exit 1; }
wait $throughout || { cat throughout.log; echo "the viewer on B failed"; exit 1; }
kill -TERM $standby
wait $standby || true

moved=$(grep -m 1 "connected to 127.0.0.1:$port_b" capture.log | sed -n 's/^\[\([^]]*\)\].*/\1/p')
[ -n "$moved" ] || { cat capture.log; exit 1; }
awk -v at="$(date -d "$moved" +%s.%N)" -v killed="$killed" \
  'BEGIN { printf "takeover: the node was on the standby %.2f s after the kill\n", at - killed }'
grep -q "took the run over from the replica" server.log || { cat server.log; exit 1; }
# Until the dead server's lease ran out, the standby did not take the session.
grep -q "session bed-12 is owned by server-a" server.log || { cat server.log; exit 1; }
check_one_take data-b/bed-12
"$build"/server/posewatch-history --data data-b recordings bed-12 | tee history.txt
grep -q "complete" history.txt || { echo "the standby's history lost the recording"; exit 1; }
# The viewer on B saw the take to its end without reconnecting: A's poses, then B's.
relayed=$(sed -n 's/.*recorded \([0-9]*\) poses.*/\1/p' relayed.log)
throughout=$(sed -n 's/.*recorded \([0-9]*\) poses.*/\1/p' throughout.log)
echo "poses at viewers on B: $relayed relayed from A before the kill; $throughout in all"
[ "${relayed:-0}" -ge 20 ] || { cat relayed.log; exit 1; }
[ "${throughout:-0}" -gt "$relayed" ] || { cat throughout.log; exit 1; }
# Two viewer connections in all: neither reconnected.
[ "$(grep -c "viewer 'posewatch-viewer'" server.log)" -eq 2 ] || { grep viewer server.log; echo "a viewer reconnected"; exit 1; }
