#!/usr/bin/env bash
# A fault on the link or the disk in the middle of a real-time take, through a
# fault-injecting proxy (tests/e2e/fault_proxy.cc) or a small tmpfs:
#   cut        the link cut for 30 s
#   blackhole  the link silently drops everything for 20 s (TCP does not notice)
#   delay      300 ms added each way, the whole take
#   disk       the server's disk fills up, and is given room again 10 s later
# After each: the capture node has every sample acknowledged, the recording
# holds each sample exactly once and in order, the take's BVH is written, the
# fault was alerted, and the node reported what it kept in its spool.
# Usage: run_faults.sh FAULT BUILD_DIR MOCAP_DIR
fault=$1
shift
source "$(dirname "$0")"/e2e_common.sh
take=$mocap/cmu-cc/001_01.bvh
add_credential node.token capture bed-7 "bed-7 laptop"
say() { echo "$1" > control; echo "fault: $1"; }

if [ "$fault" = disk ]; then
  mkdir data
  # Skipped (77, see tests/CMakeLists.txt) where it cannot mount: not root.
  mount -t tmpfs -o size=400k tmpfs data || { echo "skipped: needs root to mount a tmpfs"; exit 77; }
  trap 'kill $(jobs -p) 2>/dev/null || true; umount -l "$work/data"; rm -rf "$work"' EXIT
fi
start_server 0
mkfifo control
"$build"/tests/fault_proxy --to 127.0.0.1:"$(cat port)" --port-file proxy.port --control control \
  2> proxy.log &
for _ in $(seq 100); do [ -s proxy.port ] && break; sleep 0.1; done
exec 3> control  # held open, so the proxy's reads never see an end

"$build"/capture_node/posewatch-capture --server 127.0.0.1:"$(cat proxy.port)" --session bed-7 \
  --token-file node.token "${tls[@]}" --source simulate:"$take" --spool spool > capture.log 2>&1 &
capture=$!
case $fault in
  cut) sleep 5; say cut; sleep 30; say restore ;;
  blackhole) sleep 5; say blackhole; sleep 20; say restore ;;
  delay) say "delay 300" ;;
  disk) sleep 12; mount -o remount,size=16m "$work/data"; echo "fault: the disk has room again" ;;
esac
wait $capture || { cat capture.log; tail -40 server.log; echo "the capture node failed"; exit 1; }
kill -TERM $server
wait $server || true

samples=$(sed -n 's/.*all \([0-9]*\) samples acknowledged.*/\1/p' capture.log)
[ -n "$samples" ] || { cat capture.log; exit 1; }
dir=$(ls -d data/bed-7/*/)
[ "$(echo "$dir" | wc -l)" -eq 1 ] || { echo "the take was split: $dir"; exit 1; }
"$build"/tests/check_recordings --log "$dir"/capture.pwlog --sites 5 --samples "$samples"
test -s "$dir"/poses.bvh || { echo "no poses.bvh"; exit 1; }
expect() { grep -q "$2" "$1" || { echo "$1 lacks '$2'"; tail -30 "$1"; exit 1; }; }
case $fault in
  cut | blackhole)
    expect server.log "alert capture_offline"
    expect capture.log "samples kept in the spool"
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
