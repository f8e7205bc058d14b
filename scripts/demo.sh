#!/usr/bin/env bash
# Quick start 1: installs what is missing, builds, and runs the main job on a
# real collection: builds the motion database of ../shared/mocap/bandai
# (preprocessing, features, kd-tree, cache), then describes it from the cache.
#   COLLECTION=cmu-cc scripts/demo.sh   another collection
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
./scripts/build.sh
mocap=${POSEWATCH_MOCAP:-../shared/mocap}
collection="$mocap/${COLLECTION:-bandai}"
echo "== posewatch-db build $collection"
build/server/posewatch-db build "$collection"
echo "== posewatch-db info $collection (from the cache)"
build/server/posewatch-db info "$collection"
take=$(find "$collection" -name '*.bvh' | sort | head -n 1)
echo "== posewatch-db inspect $take --frame 0 --positions"
build/server/posewatch-db inspect "$take" --frame 0 --positions
