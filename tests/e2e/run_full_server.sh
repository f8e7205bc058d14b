#!/usr/bin/env bash
# Two servers, the first with --max-patients 1, and two patients whose
# capture nodes are given both, the first server first. The first patient
# is reconstructed there; the second is refused busy and goes on to the
# other server. Each recording holds every sample of its patient once.
# Usage: run_full_server.sh BUILD_DIR MOCAP_DIR
source "$(dirname "$0")"/e2e_common.sh
take=$mocap/cmu-cc/005_08.bvh
for bed in bed-12 bed-14; do add_credential $bed.token capture $bed "$bed laptop"; done
server_data=data-b
start_server 0
port_b=$(cat port)
server_data=data-a
server_args=(--max-patients 1)
start_server 0
port_a=$(cat port)
# node BED: its capture node, in the background; its log in capture-BED.log.
node() {
  "$build"/capture_node/posewatch-capture --server 127.0.0.1:"$port_a" --server 127.0.0.1:"$port_b" \
    --session "$1" --token-file "$1".token "${tls[@]}" --source simulate:"$take" --spool spool-"$1" \
    > capture-"$1".log 2>&1 &
}
node bed-12
first=$!
for _ in $(seq 100); do grep -q "capture node .*session bed-12" server.log && break; sleep 0.1; done
grep -q "capture node .*session bed-12" server.log || { cat server.log; echo "bed-12 never reached a server"; exit 1; }
node bed-14
second=$!
wait $first || { cat capture-bed-12.log server.log; echo "the first patient's node failed"; exit 1; }
wait $second || { cat capture-bed-14.log server.log; echo "the second patient's node failed"; exit 1; }
grep -q "as many patients as it may (1)" capture-bed-14.log ||
  { cat capture-bed-14.log; echo "the full server did not refuse the second patient"; exit 1; }
grep -q "connected to 127.0.0.1:$port_b," capture-bed-14.log ||
  { cat capture-bed-14.log; echo "the second patient never reached the other server"; exit 1; }
[ ! -e data-a/bed-14 ] || { echo "the full server began a take of the patient it refused"; exit 1; }
[ ! -e data-b/bed-12 ] || { echo "the first patient left the first server"; exit 1; }
check_one_take data-a/bed-12 capture-bed-12.log
check_one_take data-b/bed-14 capture-bed-14.log
echo "bed-12 on the first server, bed-14 refused there and reconstructed on the other"
