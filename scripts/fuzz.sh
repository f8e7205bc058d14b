#!/usr/bin/env bash
# Builds the libFuzzer harnesses with clang-14 (build-fuzz/) and runs each.
#   scripts/fuzz.sh                 each for FUZZ_SECONDS (default 20), as CI does
#   FUZZ_RUNS=10000000 scripts/fuzz.sh [NAME...]   the long run: that many executions each
# Inputs that grow coverage go to fuzz/corpus/NAME/ (kept in the repository);
# a crash stops with its input saved as build-fuzz/crash-NAME-*, to become a
# regression test.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
cmake -S . -B build-fuzz -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPOSEWATCH_FUZZ=ON \
  -DPOSEWATCH_BUILD_TESTS=OFF -DPOSEWATCH_BUILD_BENCH=OFF \
  -DCMAKE_C_COMPILER=clang-14 -DCMAKE_CXX_COMPILER=clang++-14 > /dev/null
cmake --build build-fuzz --target posewatch_fuzzers -j"$(nproc)"
names=("$@")
[ ${#names[@]} -gt 0 ] || names=(frame_decoder envelope bvh_reader sample_log hidlog wiimote_reports
  skeleton_mapping credentials sisfall)
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
for name in "${names[@]}"; do
  corpus=fuzz/corpus/$name
  mkdir -p "$corpus"
  if [ -n "${FUZZ_RUNS:-}" ]; then limit=(-runs="$FUZZ_RUNS"); else limit=(-max_total_time="${FUZZ_SECONDS:-20}"); fi
  echo "== fuzz_$name"
  # New inputs go to a scratch folder; only a minimised merge is kept.
  scratch=$(mktemp -d)
  status=0
  build-fuzz/fuzz/fuzz_"$name" "${limit[@]}" -max_len=4096 -timeout=30 -print_final_stats=1 \
    -artifact_prefix=build-fuzz/crash-"$name"- "$scratch" "$corpus" > build-fuzz/fuzz_"$name".log 2>&1 ||
    status=$?
  grep -E "^(stat::number_of_executed_units|stat::average_exec_per_sec|==[0-9]+==ERROR|SUMMARY)" \
    build-fuzz/fuzz_"$name".log || true
  build-fuzz/fuzz/fuzz_"$name" -merge=1 "$corpus" "$scratch" > /dev/null 2>&1 || true
  rm -rf "$scratch"
  if [ "$status" -ne 0 ]; then
    tail -30 build-fuzz/fuzz_"$name".log
    echo "fuzz_$name found a failure (input in build-fuzz/crash-$name-*)"
    exit 1
  fi
done
