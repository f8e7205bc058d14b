add_executable(posewatch-bench-db database_bench.cc)
target_link_libraries(posewatch-bench-db PRIVATE posewatch_database benchmark::benchmark)
target_compile_definitions(posewatch-bench-db PRIVATE
  POSEWATCH_MOCAP_DIR="${POSEWATCH_MOCAP_DIR}"
  POSEWATCH_SKELETON_DIR="${POSEWATCH_SKELETON_DIR}")

if(POSEWATCH_BUILD_TESTS)
  # A tiny smoke run on the small collection, so CI notices a broken benchmark.
  add_test(NAME bench_database_smoke
    COMMAND posewatch-bench-db --benchmark_min_time=0.01
            --benchmark_filter=BM_Build|BM_LoadCache|BM_Knn/4/128)
  set_tests_properties(bench_database_smoke PROPERTIES ENVIRONMENT "POSEWATCH_BENCH_COLLECTION=xia")
endif()

add_executable(posewatch-bench-live live_bench.cc)
target_link_libraries(posewatch-bench-live PRIVATE posewatch_live posewatch_capture
  posewatch_viewer_link CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(posewatch-bench-live PRIVATE
  POSEWATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  POSEWATCH_MOCAP_DIR="${POSEWATCH_MOCAP_DIR}"
  POSEWATCH_SKELETON_DIR="${POSEWATCH_SKELETON_DIR}")
if(POSEWATCH_BUILD_TESTS)
  add_test(NAME bench_live_smoke
    COMMAND posewatch-bench-live --patients 2 --viewers 4 --compare-tls
            --take ${POSEWATCH_MOCAP_DIR}/cmu-cc/002_03.bvh)
endif()

# The server in its own process on one core, the load on another.
add_executable(posewatch-bench-capacity capacity_bench.cc)
target_link_libraries(posewatch-bench-capacity PRIVATE posewatch_capture posewatch_credentials
  posewatch_viewer_link CLI11::CLI11 nlohmann_json::nlohmann_json)
target_include_directories(posewatch-bench-capacity PRIVATE ${PROJECT_SOURCE_DIR})
target_compile_definitions(posewatch-bench-capacity PRIVATE
  POSEWATCH_SERVER_BIN="$<TARGET_FILE:posewatch-server>"
  POSEWATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  POSEWATCH_MOCAP_DIR="${POSEWATCH_MOCAP_DIR}"
  POSEWATCH_SKELETON_DIR="${POSEWATCH_SKELETON_DIR}")
add_dependencies(posewatch-bench-capacity posewatch-server)
if(POSEWATCH_BUILD_TESTS)
  add_test(NAME bench_capacity_smoke
    COMMAND posewatch-bench-capacity --patients 1 --viewers-per-patient 1 --compare-tls
            --take ${POSEWATCH_MOCAP_DIR}/cmu-cc/002_03.bvh)
  set_tests_properties(bench_capacity_smoke PROPERTIES SKIP_RETURN_CODE 77)
  # The cluster's relay: a nats-server, and a second server for half the viewers.
  add_test(NAME bench_capacity_relay_smoke
    COMMAND posewatch-bench-capacity --patients 1 --viewers-per-patient 2 --relay
            --take ${POSEWATCH_MOCAP_DIR}/cmu-cc/002_03.bvh)
  set_tests_properties(bench_capacity_relay_smoke PROPERTIES SKIP_RETURN_CODE 77)
endif()

add_executable(posewatch-bench-hid hid_timing_bench.cc)
target_link_libraries(posewatch-bench-hid PRIVATE posewatch_capture CLI11::CLI11
  nlohmann_json::nlohmann_json)
if(POSEWATCH_BUILD_TESTS)
  add_test(NAME bench_hid_smoke COMMAND posewatch-bench-hid --remotes 5 --seconds 1)
endif()
