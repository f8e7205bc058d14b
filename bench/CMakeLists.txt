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
