#!/usr/bin/env bash
# A server's machine dies mid-take (SIGKILL, its data folder gone). The
# capture node, given both servers' addresses, goes on to the standby, which
# has a data folder of its own. With the samples replicated in JetStream
# (--nats), the standby carries the take on from the stream: the node is not
# asked again for what the dead server acknowledged, and the standby's
# recording holds every sample exactly once. It takes the session only once
# the dead server's lease on it has run out (5 s).
# Usage: run_takeover.sh BUILD_DIR MOCAP_DIR
source "$(dirname "$0")"/e2e_common.sh
take=$mocap/cmu-cc/005_08.bvh
add_credential node.token capture bed-12 "bed-12 laptop"

mkdir nats
# Debian puts it in /usr/sbin, which a user's PATH may not have.
"$(command -v nats-server || echo /usr/sbin/nats-server)" -js -a 127.0.0.1 -p -1 -sd nats/store --ports_file_dir nats -l nats/nats.log &
for _ in $(seq 100); do ls nats/*.ports > /dev/null 2>&1 && break; sleep 0.1; done
nats_url=$(sed -n 's/.*"\(nats:[^"]*\)".*/\1/p' nats/*.ports)
[ -n "$nats_url" ] || { cat nats/nats.log; echo "nats-server did not start"; exit 1; }

server_args=(--nats "$nats_url" --nats-name server-b)
server_data=data-b
start_server 0
standby=$server port_b=$(cat port)
server_args=(--nats "$nats_url" --nats-name server-a)
server_data=data-a
start_server 0
port_a=$(cat port)
"$build"/capture_node/posewatch-capture --server 127.0.0.1:"$port_a" --server 127.0.0.1:"$port_b" \
  --session bed-12 --token-file node.token "${tls[@]}" --source simulate:"$take" --spool spool \
  > capture.log 2>&1 &
capture=$!
sleep 3
kill -KILL $server
wait $server 2>/dev/null || true
rm -rf data-a
echo "server A and its disk gone mid-take"
wait $capture || { cat capture.log server.log; echo "the capture node failed"; exit 1; }
kill -TERM $standby
wait $standby || true

grep -q "connected to 127.0.0.1:$port_b" capture.log || { cat capture.log; exit 1; }
samples=$(sed -n 's/.*all \([0-9]*\) samples acknowledged.*/\1/p' capture.log)
[ -n "$samples" ] || { cat capture.log; exit 1; }
grep -q "took the run over from the replica" server.log || { cat server.log; exit 1; }
# Until the dead server's lease ran out, the standby did not take the session.
grep -q "session bed-12 is owned by server-a" server.log || { cat server.log; exit 1; }
dir=$(ls -d data-b/bed-12/*/)
[ "$(echo "$dir" | wc -l)" -eq 1 ] || { echo "the take was split: $dir"; exit 1; }
"$build"/tests/check_recordings --log "$dir"/capture.pwlog --sites 5 --samples "$samples"
test -s "$dir"/poses.bvh
"$build"/server/posewatch-history --data data-b recordings bed-12 | tee history.txt
grep -q "complete" history.txt || { echo "the standby's history lost the recording"; exit 1; }
