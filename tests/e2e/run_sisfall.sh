#!/usr/bin/env bash
# A real fall, live: a capture node replays a SisFall fall trial (one belt
# remote) in real time to a server whose default set is five remotes; a
# headless viewer must receive the fall alert and show its banner over the
# body, the history must hold it, and the time from the impact to the
# viewer's alert is printed.
# Usage: run_sisfall.sh BUILD_DIR MOCAP_DIR SISFALL_DIR
sisfall=$(cd "$3" && pwd)
source "$(dirname "$0")"/e2e_common.sh
trial=$sisfall/SA01/F01_SA01_R01.txt
add_credential node.token capture ward-3 "ward-3 belt"
add_credential nurse.token clinic '*' "Nurse Jo"
viewer_env=(env "ASAN_OPTIONS=${ASAN_OPTIONS:-}:detect_leaks=0")

start_server 0
port=$(cat port)
"${viewer_env[@]}" xvfb-run -a "$build"/viewer/posewatch-viewer --server 127.0.0.1:"$port" --session ward-3 \
  --token-file nurse.token "${tls[@]}" --headless --width 640 --height 480 --frames 1000000 \
  --exit-when-ended --timeout 90 --screenshot fall.png > viewer.log 2>&1 &
viewer=$!
for _ in $(seq 300); do grep -q "viewer 'posewatch-viewer'" server.log && break; sleep 0.1; done

start=$(date +%s.%N)
"$build"/capture_node/posewatch-capture --server 127.0.0.1:"$port" --session ward-3 \
  --token-file node.token "${tls[@]}" --source sisfall:"$trial" --spool spool > capture.log 2>&1 \
  || { cat capture.log server.log; echo "the capture node failed"; exit 1; }
wait "$viewer" || { cat viewer.log; echo "the viewer failed"; exit 1; }

alert=$(grep -m 1 "alert #[0-9]* fall" viewer.log) \
  || { cat viewer.log server.log; echo "the viewer got no fall alert"; exit 1; }
"$build"/tests/check_recordings --screenshot fall.png --alert-banner
grep -q "take started with waist" server.log || { cat server.log; echo "not a waist-only take"; exit 1; }
"$build"/server/posewatch-history --data data alerts ward-3 | tee history.txt
grep -q " fall critical" history.txt || { echo "the history holds no fall alert"; exit 1; }
"$build"/server/posewatch-history --data data days ward-3 | tee days.txt
grep -q "posture:.* lying [0-9]" days.txt || { echo "the daily summary has no lying time"; exit 1; }

# From the impact (the trial's largest acceleration, as posewatch-falls finds
# it) to the alert at the viewer.
"$build"/server/posewatch-falls --sisfall "$trial" --json falls.json > /dev/null
impact=$(sed -n 's/.*"impact_t": \([0-9.]*\).*/\1/p' falls.json | head -n 1)
shown=$(date -d "$(echo "$alert" | sed 's/^\[\([^]]*\)\].*/\1/')" +%s.%N)
echo "$alert"
awk -v s="$start" -v i="$impact" -v a="$shown" \
  'BEGIN { printf "impact at %.2f s into the trial; alert at the viewer %.2f s after it\n", i, a - s - i }'
