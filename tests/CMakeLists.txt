include(GoogleTest)

add_library(posewatch_test_support STATIC support/test_paths.cc)
target_link_libraries(posewatch_test_support PUBLIC posewatch_common GTest::gtest)
target_compile_definitions(posewatch_test_support PUBLIC
  POSEWATCH_MOCAP_DIR="${POSEWATCH_MOCAP_DIR}"
  POSEWATCH_SISFALL_DIR="${POSEWATCH_SISFALL_DIR}"
  POSEWATCH_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  POSEWATCH_SKELETON_DIR="${POSEWATCH_SKELETON_DIR}")

function(posewatch_test name)
  add_executable(${name} ${ARGN})
  target_link_libraries(${name} PRIVATE posewatch_test_support GTest::gtest_main)
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
endfunction()

posewatch_test(common_tests
  common/bvh_reader_test.cc
  common/bvh_frame_reader_test.cc
  common/bvh_stream_test.cc
  common/bvh_writer_test.cc
  common/forward_kinematics_test.cc
  common/latency_histogram_test.cc
  common/rotation_test.cc
  common/sisfall_file_test.cc
  common/skeleton_mapping_test.cc
  common/t_pose_test.cc
  common/utc_time_test.cc
  common/virtual_sensors_test.cc
)

posewatch_test(database_tests
  server/action_labels_test.cc
  server/database_cache_test.cc
  server/database_sets_test.cc
  server/feature_index_test.cc
  server/motion_database_test.cc
)
target_link_libraries(database_tests PRIVATE posewatch_database)

posewatch_test(reconstruction_tests
  server/dense_least_squares_test.cc
  server/energy_terms_test.cc
  server/reconstruction_parts_test.cc
  server/reconstructor_test.cc
)
target_link_libraries(reconstruction_tests PRIVATE posewatch_eval_lib)
# Its own binary: it replaces operator new to count allocations.
posewatch_test(allocation_tests server/allocation_test.cc)
target_link_libraries(allocation_tests PRIVATE posewatch_reconstruction)

# The command-line tools, run as a user runs them.
add_test(NAME posewatch_db_inspect_positions
  COMMAND sh -c "$<TARGET_FILE:posewatch-db> inspect ${POSEWATCH_MOCAP_DIR}/xia/old_13_000.bvh --frame 0 --positions | grep -q '\"LeftHand\":\\['")
add_test(NAME posewatch_db_bad_file
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.sh "CMakeLists.txt:1: expected HIERARCHY"
          $<TARGET_FILE:posewatch-db> inspect ${CMAKE_CURRENT_SOURCE_DIR}/CMakeLists.txt)
add_test(NAME posewatch_db_unknown_sensor_set
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.sh "unknown sensor set '7'"
          $<TARGET_FILE:posewatch-db> info ${POSEWATCH_MOCAP_DIR}/xia --sensors 7 --cache -)
add_test(NAME posewatch_eval_json
  COMMAND sh -c "$<TARGET_FILE:posewatch-eval> --db ${POSEWATCH_MOCAP_DIR}/xia --test ${POSEWATCH_MOCAP_DIR}/xia/old_13_000.bvh --cache - --json out.json --per-joint > table.txt && grep -q '^LeftFoot ' table.txt && grep -q '\"mean_joint_error_cm\"' out.json && grep -q '\"takes\"' out.json && grep -q '\"per_joint_cm\": {' out.json && grep -q '\"LeftFoot\":' out.json"
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
add_test(NAME posewatch_eval_missing_test
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.sh "nothere.bvh: no such file or folder"
          $<TARGET_FILE:posewatch-eval> --db ${POSEWATCH_MOCAP_DIR}/xia --test nothere.bvh)
add_test(NAME posewatch_eval_unknown_sensor_set
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/expect_failure.sh "unknown sensor set '3'"
          $<TARGET_FILE:posewatch-eval> --db ${POSEWATCH_MOCAP_DIR}/xia --test ${POSEWATCH_MOCAP_DIR}/xia --sensors 3)

posewatch_test(surveillance_tests
  server/activity_timeline_test.cc
  server/alert_rules_test.cc
  server/fall_detector_test.cc
  server/history_store_test.cc
  server/sisfall_evaluation_test.cc
  server/surveillance_monitor_test.cc
  server/trunk_lean_test.cc
  server/trunk_posture_test.cc
)
target_link_libraries(surveillance_tests PRIVATE posewatch_history posewatch_eval_lib)

posewatch_test(live_tests
  server/credentials_test.cc
  server/server_attacks_test.cc
  server/reconstruction_pool_test.cc
  server/sample_intake_test.cc
  server/server_protocol_test.cc
  server/stream_merger_test.cc
  server/worn_remotes_test.cc
)
target_link_libraries(live_tests PRIVATE posewatch_live PkgConfig::LIBLO)

# A session's parts alone: the capture intake and the viewer room with
# sockets on loopback, the take's pipeline fed frames.
posewatch_test(session_tests
  server/capture_intake_test.cc
  server/relay_inbox_test.cc
  server/take_pipeline_test.cc
  server/viewer_room_test.cc
)
target_link_libraries(session_tests PRIVATE posewatch_live posewatch_eval_lib)

posewatch_test(proto_tests
  proto/framed_socket_test.cc
  proto/framing_test.cc
  proto/sample_log_test.cc
  proto/wire_convert_test.cc
  proto/client_connection_test.cc
  proto/vmc_test.cc
)
target_link_libraries(proto_tests PRIVATE posewatch_net posewatch_vmc PkgConfig::LIBLO)

posewatch_test(viewer_tests viewer/view_test.cc)
target_link_libraries(viewer_tests PRIVATE posewatch_view posewatch_render)

posewatch_test(capture_tests
  capture/body_stream_test.cc
  capture/spool_test.cc
  capture/wiimote_driver_test.cc
  capture/wiimote_source_test.cc
)
target_link_libraries(capture_tests PRIVATE posewatch_capture)
target_compile_definitions(capture_tests PRIVATE
  POSEWATCH_TEST_FIXTURES="${CMAKE_CURRENT_SOURCE_DIR}/fixtures")

add_test(NAME posewatch_server_credentials
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/credentials_cli.sh ${PROJECT_BINARY_DIR})
add_test(NAME config_cli
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/config_cli.sh ${PROJECT_BINARY_DIR} ${POSEWATCH_MOCAP_DIR})
add_test(NAME package_install
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/package_install.sh ${PROJECT_BINARY_DIR} ${POSEWATCH_MOCAP_DIR})
add_test(NAME demo_targets
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/demo_targets.sh ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
add_test(NAME wiimote_check_cli
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/wiimote_check_cli.sh ${PROJECT_BINARY_DIR}
    ${CMAKE_CURRENT_SOURCE_DIR}/fixtures/hidlog)
add_test(NAME sisfall_cli
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/sisfall_cli.sh ${PROJECT_BINARY_DIR} ${POSEWATCH_SISFALL_DIR})

# End to end, on loopback, as users run the programs.
add_executable(check_recordings e2e/check_recordings.cc)
target_include_directories(check_recordings SYSTEM PRIVATE ${STB_INCLUDE_DIR})
target_link_libraries(check_recordings PRIVATE posewatch_proto CLI11::CLI11 ${STB_LIBRARY})
add_test(NAME e2e_server_capture_two_viewers
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/run_e2e.sh ${PROJECT_BINARY_DIR} ${POSEWATCH_MOCAP_DIR})
add_test(NAME e2e_sisfall_fall_live
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/run_sisfall.sh ${PROJECT_BINARY_DIR} ${POSEWATCH_MOCAP_DIR}
          ${POSEWATCH_SISFALL_DIR})
add_test(NAME e2e_server_killed_and_restarted
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/run_restart.sh ${PROJECT_BINARY_DIR} ${POSEWATCH_MOCAP_DIR})
add_test(NAME e2e_server_taken_over_from_the_stream
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/run_takeover.sh ${PROJECT_BINARY_DIR} ${POSEWATCH_MOCAP_DIR})
add_test(NAME e2e_nats_node_lost_mid_take
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/run_nats_cluster.sh ${PROJECT_BINARY_DIR} ${POSEWATCH_MOCAP_DIR})
add_test(NAME e2e_full_server_sends_a_patient_on
  COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/run_full_server.sh ${PROJECT_BINARY_DIR} ${POSEWATCH_MOCAP_DIR})
set_tests_properties(e2e_server_capture_two_viewers e2e_server_killed_and_restarted e2e_sisfall_fall_live
  e2e_server_taken_over_from_the_stream e2e_nats_node_lost_mid_take
  e2e_full_server_sends_a_patient_on PROPERTIES TIMEOUT 300 DEPENDS "")

# Faults on the link and the disk mid-take (root: the disk test mounts a tmpfs,
# the route tests make network namespaces).
add_executable(fault_proxy e2e/fault_proxy.cc)
target_include_directories(fault_proxy SYSTEM PRIVATE ${ASIO_INCLUDE_DIR})
target_compile_definitions(fault_proxy PRIVATE ASIO_STANDALONE ASIO_NO_DEPRECATED)
target_link_libraries(fault_proxy PRIVATE CLI11::CLI11 Threads::Threads)
foreach(fault cut blackhole delay disk route-blackhole route-unreachable)
  add_test(NAME e2e_fault_${fault}
    COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/e2e/run_faults.sh ${fault} ${PROJECT_BINARY_DIR}
            ${POSEWATCH_MOCAP_DIR})
  set_tests_properties(e2e_fault_${fault} PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77)
endforeach()

# An installed /etc/posewatch/*.toml stays out of the tests: they say what they run with.
get_property(posewatch_script_tests DIRECTORY PROPERTY TESTS)
foreach(t IN LISTS posewatch_script_tests)
  set_property(TEST ${t} APPEND PROPERTY ENVIRONMENT POSEWATCH_DEFAULT_CONFIG=)
endforeach()

# The cluster's parts against a nats-server of their own (tests/support/nats_server.h).
posewatch_test(cluster_tests
  cluster/jetstream_samples_test.cc
  cluster/nats_credential_counts_test.cc
  cluster/nats_relay_test.cc
  cluster/session_leases_test.cc
  cluster/viewers_on_any_server_test.cc
)
target_link_libraries(cluster_tests PRIVATE posewatch_cluster posewatch_live PkgConfig::NATS)
