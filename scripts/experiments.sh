#!/usr/bin/env bash
# Runs the reconstruction experiments of docs/results.md: posewatch-eval over
# ../shared/mocap with leave-one-out, JSON into docs/results/json/, then the
# plots. Two runs at a time; the speed table runs alone afterwards.
#   scripts/experiments.sh            everything (about 3 minutes on 2 cores)
#   scripts/experiments.sh noise      one experiment: noise, ablation, sensors, features, actor, speed
set -euo pipefail
cd "$(dirname "$0")/.."
eval_bin=build/server/posewatch-eval
mocap=${POSEWATCH_MOCAP:-../shared/mocap}
out=docs/results/json
mkdir -p "$out"
cmu="$mocap/cmu-cc"
# bandai: every 10th take is a test take (leave-one-out against the whole collection).
bandai_tests=$(find "$mocap/bandai" -name '*.bvh' | sort | awk 'NR % 10 == 1' | tr '\n' ' ')

jobs=()
add() { jobs+=("$*"); }  # NAME ARGS...

experiment_noise() {
  for m in mean-pose knn olng ciolng; do
    for n in none thesis wiimote; do
      add "noise-cmu-$m-$n --db $cmu --test $cmu --method $m --noise $n --features acc+ori"
      add "noise-bandai-$m-$n --db $mocap/bandai --test $bandai_tests --method $m --noise $n --features acc+ori"
    done
  done
  add "noise-cmu-ciolng-no-energy-wiimote --db $cmu --test $cmu --method ciolng --no-energy --features acc+ori"
}
experiment_ablation() {
  # What each of this project's additions to the thesis' energy and blending buys.
  add "ablation-cmu-ciolng-no-tilt --db $cmu --test $cmu --method ciolng --w-tilt 0"
  add "ablation-cmu-ciolng-no-follow --db $cmu --test $cmu --method ciolng --follow-gain 1 --follow-full-gap 0 --follow-height-gain 1"
  add "ablation-cmu-olng-no-follow --db $cmu --test $cmu --method olng --follow-gain 1 --follow-full-gap 0 --follow-height-gain 1"
  add "ablation-cmu-ciolng-no-small-gap --db $cmu --test $cmu --method ciolng --follow-full-gap 0"
  add "ablation-bandai-ciolng-no-small-gap --db $mocap/bandai --test $bandai_tests --method ciolng --follow-full-gap 0"
  add "ablation-cmu-ciolng-no-root-follow --db $cmu --test $cmu --method ciolng --follow-root-gain 1"
  add "ablation-bandai-ciolng-no-root-follow --db $mocap/bandai --test $bandai_tests --method ciolng --follow-root-gain 1"
  add "ablation-cmu-ciolng-thesis --db $cmu --test $cmu --method ciolng --w-tilt 0 --follow-gain 1 --follow-full-gap 0 --follow-height-gain 1 --follow-root-gain 1"
}
experiment_sensors() {
  for s in 2 4 5 6u 6l 8 10; do
    for m in knn ciolng; do add "sensors-cmu-$m-$s --db $cmu --test $cmu --method $m --sensors $s --features acc+ori"; done
  done
}
experiment_features() {
  for f in acc acc+gyro acc+ori; do
    for m in knn olng ciolng; do add "features-cmu-$m-$f --db $cmu --test $cmu --method $m --features $f"; done
  done
}
experiment_actor() {
  # CMU subjects 1-7: each of subjects 2, 5, 6 and 7 tested against a database of the others.
  for subject in 002 005 006 007; do
    db=$(find "$cmu" -name '*.bvh' ! -name "${subject}_*" | sort | sed 's/^/--db /' | tr '\n' ' ')
    for m in knn ciolng; do
      add "actor-cmu-$m-$subject $db --test $(find "$cmu" -name "${subject}_*.bvh" | sort | tr '\n' ' ') --method $m --features acc+ori"
    done
  done
}

run_all() {
  printf '%s\n' "${jobs[@]}" | xargs -P 2 -I{} bash -c '
    set -- {}; name=$1; shift
    '"$eval_bin"' "$@" --json '"$out"'/$name.json > '"$out"'/$name.txt 2>&1 || { echo "FAILED $name"; exit 1; }
    echo "done $name"'
}

experiment_speed() {
  # Alone, one at a time, so that the timings are of one core.
  for m in mean-pose knn olng ciolng; do
    $eval_bin --db "$cmu" --test "$cmu/006_01.bvh" "$cmu/002_05.bvh" --method $m --json "$out/speed-cmu-$m.json" > "$out/speed-cmu-$m.txt"
    $eval_bin --db "$mocap/bandai" --test $(echo $bandai_tests | cut -d' ' -f1-4) --method $m --json "$out/speed-bandai-$m.json" > "$out/speed-bandai-$m.txt"
  done
  $eval_bin --db "$mocap/bandai" --test $(echo $bandai_tests | cut -d' ' -f1-4) --method ciolng --no-energy \
    --json "$out/speed-bandai-ciolng-no-energy.json" > "$out/speed-bandai-ciolng-no-energy.txt"
}

which=${1:-all}
case $which in
  all) experiment_noise; experiment_ablation; experiment_sensors; experiment_features; experiment_actor; run_all; experiment_speed ;;
  speed) experiment_speed ;;
  *) "experiment_$which"; run_all ;;
esac
/usr/bin/python3 scripts/plot_results.py docs/results
