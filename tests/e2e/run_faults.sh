#!/usr/bin/env bash
# A fault on the link or the disk in the middle of a real-time take.
# Through a fault-injecting proxy on loopback (tests/e2e/fault_proxy.cc):
#   cut        the link cut for 30 s
#   blackhole  the link silently drops everything for 20 s (TCP does not notice)
#   delay      300 ms added each way, the whole take
# With the capture node and the server each in a network namespace, joined by
# veth pairs through a router namespace, so the kernel's own TCP meets the
# fault (retransmissions, ICMP errors), as on a real network:
#   route-blackhole    the router silently drops both ways for 20 s
#   route-unreachable  the router answers "host unreachable" for 30 s
# And:
#   disk       the server's disk fills up (a small tmpfs), and is given room
#              again 10 s later
# After each: the capture node has every sample acknowledged, the recording
# holds each sample exactly once and in order, the take's BVH is written, the
# fault was alerted, and the node reported what it kept in its spool.
# The disk and route faults need root; without it they are skipped (77, see
# tests/CMakeLists.txt).
# Usage: run_faults.sh FAULT BUILD_DIR MOCAP_DIR
fault=$1
shift
source "$(dirname "$0")"/e2e_common.sh
take=$mocap/cmu-cc/001_01.bvh
add_credential node.token capture bed-7 "bed-7 laptop"
say() { echo "$1" > control; echo "fault: $1"; }
# The fault's start, and the seconds from it to the server log's first line with PATTERN.
began() { fault_at=$(date +%s.%N); }
seconds_to() {
  local t
  t=$(grep -m1 "$1" server.log | sed 's/^\[\([^]]*\)\].*/\1/')
  awk -v a="$(date -d "$t" +%s.%N)" -v b="$fault_at" 'BEGIN { printf "%.1f", a - b }'
}
node_ns=()

case $fault in
  disk)
    mkdir data
    mount -t tmpfs -o size=400k tmpfs data || { echo "skipped: needs root to mount a tmpfs"; exit 77; }
    trap 'kill $(jobs -p) 2>/dev/null || true; umount -l "$work/data"; rm -rf "$work"' EXIT
    ;;
  route-*)
    # node 10.201.1.2 -- 10.201.1.1 router 10.201.2.1 -- 10.201.2.2 server
    n=pwnode$$ r=pwrouter$$ s=pwserver$$
    ip netns add $n || { echo "skipped: needs root to make network namespaces"; exit 77; }
    trap 'kill $(jobs -p) 2>/dev/null || true; ip netns del $n; ip netns del $r; ip netns del $s
          rm -rf "$work"' EXIT
    ip netns add $r
    ip netns add $s
    ip link add eth0 netns $n type veth peer name ton netns $r
    ip link add eth0 netns $s type veth peer name tos netns $r
    ip -n $n addr add 10.201.1.2/24 dev eth0
    ip -n $r addr add 10.201.1.1/24 dev ton
    ip -n $r addr add 10.201.2.1/24 dev tos
    ip -n $s addr add 10.201.2.2/24 dev eth0
    for ns in $n $r $s; do ip -n $ns link set lo up; done
    ip -n $n link set eth0 up
    ip -n $s link set eth0 up
    ip -n $r link set ton up
    ip -n $r link set tos up
    ip -n $n route add default via 10.201.1.1
    ip -n $s route add default via 10.201.2.1
    ip netns exec $r sysctl -q -w net.ipv4.ip_forward=1
    "$scripts"/make-certs.sh certs 10.201.2.2 > /dev/null
    server_host=10.201.2.2 server_ns=(ip netns exec $s) node_ns=(ip netns exec $n)
    # route TYPE (blackhole, unreachable) or route restore: both directions at once.
    route() {
      for host in 10.201.1.2 10.201.2.2; do
        if [ "$1" = restore ]; then ip -n $r route del "$host"/32; else ip -n $r route add "$1" "$host"/32; fi
      done
      echo "fault: router $1"
    }
    ;;
esac
start_server 0
if [ ${#node_ns[@]} -eq 0 ]; then
  mkfifo control
  "$build"/tests/fault_proxy --to 127.0.0.1:"$(cat port)" --port-file proxy.port --control control \
    2> proxy.log &
  for _ in $(seq 100); do [ -s proxy.port ] && break; sleep 0.1; done
  exec 3> control  # held open, so the proxy's reads never see an end
  target=127.0.0.1:$(cat proxy.port)
else
  target=$server_host:$(cat port)
fi

"${node_ns[@]}" "$build"/capture_node/posewatch-capture --server "$target" --session bed-7 \
  --token-file node.token "${tls[@]}" --source simulate:"$take" --spool spool > capture.log 2>&1 &
capture=$!
case $fault in
  cut) sleep 5; began; say cut; sleep 30; say restore ;;
  blackhole) sleep 5; began; say blackhole; sleep 20; say restore ;;
  delay) say "delay 300" ;;
  disk) sleep 12; mount -o remount,size=16m "$work/data"; echo "fault: the disk has room again" ;;
  route-blackhole) sleep 5; began; route blackhole; sleep 20; route restore ;;
  route-unreachable) sleep 5; began; route unreachable; sleep 30; route restore ;;
esac
wait $capture || { cat capture.log; tail -40 server.log; echo "the capture node failed"; exit 1; }
kill -TERM $server
wait $server || true

check_one_take data/bed-7
expect() { grep -q "$2" "$1" || { echo "$1 lacks '$2'"; tail -30 "$1"; exit 1; }; }
case $fault in
  cut | blackhole | route-*)
    expect server.log "alert capture_offline"
    expect capture.log "samples kept in the spool"
    # The clinic hears of it while the outage lasts (5 s of silence, and the
    # 1 s tick), not when the connection times out, nor before 5 s.
    alerted=$(seconds_to "alert capture_offline")
    echo "capture_offline alerted ${alerted} s after the fault"
    awk -v s="$alerted" 'BEGIN { exit !(s > 4 && s < 8) }' || { tail -30 server.log; exit 1; }
    ;;
  disk)
    expect server.log "alert recording_failed"
    expect server.log "alert recording_resumed"
    expect capture.log "cannot store samples"
    ;;
  delay)
    expect capture.log "connected to"
    ;;
esac
grep -h "samples kept in the spool\|cannot store" capture.log | head -3 || true
grep -h "alert" server.log | head -5 || true
echo "fault $fault: $samples samples, each stored once"
