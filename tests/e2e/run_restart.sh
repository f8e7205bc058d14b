#!/usr/bin/env bash
# The server is killed (SIGKILL) mid-take and started again, twice: the
# capture node keeps its samples in the spool, reconnects, and the session's
# recording ends up with every sample exactly once and in order, and a BVH.
# Usage: run_restart.sh BUILD_DIR MOCAP_DIR
source "$(dirname "$0")"/e2e_common.sh
take=$mocap/cmu-cc/005_08.bvh
add_credential node.token capture bed-12 "bed-12 laptop"

start_server 0
port=$(cat port)

"$build"/capture_node/posewatch-capture --server 127.0.0.1:"$port" --session bed-12 \
  --token-file node.token "${tls[@]}" --source simulate:"$take" --spool spool > capture.log 2>&1 &
capture=$!
for round in 1 2; do
  sleep 2.5
  kill -KILL $server
  wait $server 2>/dev/null || true
  echo "server killed mid-take ($round)"
  sleep 2
  start_server "$port"
done
wait $capture || { cat capture.log server.log; echo "the capture node failed"; exit 1; }
kill -TERM $server
wait $server || true

grep -q "link lost\|cannot connect" capture.log || { echo "the capture node never saw the outage"; exit 1; }
check_one_take data/bed-12
grep -h "resumed" server.log
# The history knows the recording, and that it completed after the restart.
"$build"/server/posewatch-history --data data recordings bed-12 | tee history.txt
grep -q "complete" history.txt || { echo "the history lost the recording"; exit 1; }
