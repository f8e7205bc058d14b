#!/usr/bin/env bash
# The samples in a stream replicated 3 times on a 3-node NATS cluster on
# loopback. The server starts before any NATS node: it says so and keeps
# trying, accepting no one meanwhile. Once the cluster is up it takes a
# capture node's take, and the NATS node that leads the sample stream is
# killed mid-take (SIGKILL): the stream and the lease bucket move to the
# others, every sample is still acknowledged, and the one recording holds
# each once.
# (That the stream holds each once too is JetStreamClusterTest's.)
# Usage: run_nats_cluster.sh BUILD_DIR MOCAP_DIR
source "$(dirname "$0")"/e2e_common.sh
take=$mocap/cmu-cc/005_08.bvh
add_credential node.token capture bed-12 "bed-12 laptop"
nats_server=$(command -v nats-server || echo /usr/sbin/nats-server)

# free_port: a loopback port nothing listens on now.
free_port() {
  local p
  while :; do
    p=$((20000 + RANDOM % 40000))
    (exec 3<> /dev/tcp/127.0.0.1/$p) 2> /dev/null || { echo $p; return; }
  done
}
client=() routes=()
for i in 0 1 2; do
  client[i]=$(free_port)
  routes[i]=$(free_port)
done
urls=nats://127.0.0.1:${client[0]},nats://127.0.0.1:${client[1]},nats://127.0.0.1:${client[2]}

server_args=(--nats "$urls" --nats-replicas 3 --nats-name server-a)
# Not start_server: this one does not listen until NATS answers.
"$build"/server/posewatch-server --listen 127.0.0.1:0 --port-file port --db "$mocap"/cmu-cc --data data \
  --credentials credentials "${server_args[@]}" --tls-cert certs/server.pem --tls-key certs/server.key \
  --cache "$work"/db.cache >> server.log 2>&1 &
server=$!
for _ in $(seq 100); do grep -q "trying again every second" server.log && break; sleep 0.1; done
grep -q "trying again every second" server.log || { cat server.log; echo "no word of NATS being away"; exit 1; }
[ ! -s port ] || { echo "the server listened without NATS"; exit 1; }

nats=()
for i in 0 1 2; do
  others=()
  for j in 0 1 2; do [ "$j" = "$i" ] || others+=("nats://127.0.0.1:${routes[j]}"); done
  "$nats_server" -js -a 127.0.0.1 -p "${client[i]}" -sd nats$i -n n$i --cluster_name pw \
    --cluster nats://127.0.0.1:"${routes[i]}" --routes "$(IFS=,; echo "${others[*]}")" -l nats$i.log &
  nats+=($!)
done
for _ in $(seq 600); do grep -q "listening on" server.log && [ -s port ] && break; sleep 0.1; done
[ -s port ] || { cat server.log nats0.log; echo "the server did not start once NATS was up"; exit 1; }
grep -q "3 copies" server.log || { cat server.log; exit 1; }

"$build"/capture_node/posewatch-capture --server 127.0.0.1:"$(cat port)" --session bed-12 \
  --token-file node.token "${tls[@]}" --source simulate:"$take" --spool spool > capture.log 2>&1 &
capture=$!
sleep 2
# The newest to say so: a leader may have handed over since.
leader=$(grep -H "new stream leader for '\$G > PW_SAMPLES'" nats?.log | sort -k2,3 | tail -n 1 |
  cut -d: -f1 | tr -dc 0-9)
[ -n "$leader" ] || { cat nats?.log; echo "no leader of the sample stream"; exit 1; }
kill -KILL "${nats[leader]}"
echo "NATS node n$leader, the sample stream's leader, gone mid-take"
wait $capture || { cat capture.log server.log; echo "the capture node failed"; exit 1; }
kill -TERM $server
wait $server || true

check_one_take data/bed-12
grep -h "cannot store\|stored again\|recording_" server.log capture.log || true
