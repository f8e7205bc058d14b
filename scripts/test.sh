#!/usr/bin/env bash
# Quick start 2: installs what is missing, builds, and runs every test.
#   SANITIZE=1 scripts/test.sh   the same under AddressSanitizer + UBSan (build-asan/)
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/install-deps.sh
if [ "${SANITIZE:-0}" = 1 ]; then
  export BUILD_DIR=build-asan ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1
  # -O1 and line tables only: what ASan's reports need, in half the compile time of -O2 -g.
  ./scripts/build.sh -DPOSEWATCH_SANITIZE=ON -DPOSEWATCH_BUILD_BENCH=OFF \
    "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O1 -g1 -DNDEBUG"
else
  export BUILD_DIR=build
  # Line tables only: file:line in traces and perf, a third less compile time than -g.
  ./scripts/build.sh "-DCMAKE_CXX_FLAGS_RELWITHDEBINFO=-O2 -g1 -DNDEBUG"
fi
ctest --test-dir "$BUILD_DIR" -j"$(nproc)" --output-on-failure --timeout 600
