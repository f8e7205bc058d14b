#!/usr/bin/env bash
# End to end on loopback: a server, two headless viewers (under Xvfb), and a
# capture node simulating a real take in real time. Both viewers' BVH must
# hold every pose, in order, identical to the server's recording; both
# screenshots must show the body; the latency each viewer measured is printed.
# Usage: run_e2e.sh BUILD_DIR MOCAP_DIR
source "$(dirname "$0")"/e2e_common.sh
take=$mocap/cmu-cc/005_01.bvh
add_credential node.token capture ward-3 "ward-3 laptop"
add_credential nurse.token clinic '*' "Nurse Jo"
# Under the sanitizers, LeakSanitizer's exit scan crashes on Mesa's llvmpipe
# threads in the viewer (not on project code); the viewers run without it.
viewer_env=(env "ASAN_OPTIONS=${ASAN_OPTIONS:-}:detect_leaks=0")

start_server 0
port=$(cat port)

viewers=()
for v in 1 2; do
  "${viewer_env[@]}" xvfb-run -a "$build"/viewer/posewatch-viewer --server 127.0.0.1:"$port" --session ward-3 \
    --token-file nurse.token "${tls[@]}" --headless --width 640 --height 480 --frames 1000000 --exit-when-ended \
    --timeout 120 --screenshot shot$v.png --record viewer$v.bvh > viewer$v.log 2>&1 &
  viewers+=($!)
done
for _ in $(seq 300); do
  [ "$(grep -c "viewer 'posewatch-viewer'" server.log || true)" -ge 2 ] && break
  sleep 0.1
done

"$build"/capture_node/posewatch-capture --server 127.0.0.1:"$port" --session ward-3 \
  --token-file node.token "${tls[@]}" --source simulate:"$take" --spool spool > capture.log 2>&1 \
  || { cat capture.log server.log; echo "the capture node failed"; exit 1; }
for v in "${viewers[@]}"; do
  wait "$v" || { cat viewer*.log; echo "a viewer failed"; exit 1; }
done
# The history, as a viewer asks for it, while the server still runs.
"$build"/viewer/posewatch-viewer --server 127.0.0.1:"$port" --session ward-3 --token-file nurse.token "${tls[@]}" \
  --history --timeout 20 | tee history.txt
grep -q "complete" history.txt || { echo "the history does not list the recording"; exit 1; }
grep -q "walking" history.txt || { echo "no daily summary"; exit 1; }
# The recording streamed back from the server to a viewer, at 8x.
id=$(sed -n 's/^  #\([0-9]*\) .*complete.*/\1/p' history.txt | head -n 1)
"${viewer_env[@]}" xvfb-run -a "$build"/viewer/posewatch-viewer --server 127.0.0.1:"$port" \
  --session ward-3 --token-file nurse.token "${tls[@]}" --recording "$id" --speed 8 --headless --width 640 \
  --height 480 --frames 1000000 --exit-when-ended --timeout 60 --screenshot remote-replay.png \
  --record remote-replay.bvh > remote-replay.log 2>&1 || { cat remote-replay.log; exit 1; }
kill -TERM $server
wait $server || true

recording=$(ls data/ward-3/*/poses.bvh)
# The recording replayed through the same rendering.
"${viewer_env[@]}" xvfb-run -a "$build"/viewer/posewatch-viewer --replay "$recording" --headless --width 640 \
  --height 480 --speed 4 --screenshot replay.png > replay.log 2>&1 || { cat replay.log; exit 1; }
"$build"/tests/check_recordings --reference "$recording" --recording viewer1.bvh \
  --recording viewer2.bvh --recording remote-replay.bvh --screenshot shot1.png \
  --screenshot shot2.png --screenshot replay.png --screenshot remote-replay.png
grep -h "latency" viewer1.log viewer2.log
grep -h "latency\|samples" server.log | tail -2
