add_library(posewatch_database
  database/action_labels.cc
  database/database_builder.cc
  database/database_cache.cc
  database/database_sets.cc
  database/motion_database.cc
  features/features.cc
  search/feature_index.cc
  search/pca_projection.cc
)
target_link_libraries(posewatch_database
  PUBLIC posewatch_common
  PRIVATE posewatch_flann PkgConfig::XXHASH Threads::Threads Eigen3::Eigen)

add_library(posewatch_reconstruction
  reconstruction/action_labeler.cc
  reconstruction/energy/dense_least_squares.cc
  reconstruction/energy/energy_terms.cc
  reconstruction/energy/pose_optimizer.cc
  reconstruction/lazy_neighborhood_graph.cc
  reconstruction/pose_blend.cc
  reconstruction/reconstructor.cc
  reconstruction/sensor_aligner.cc
  reconstruction/temporal_filter.cc
)
target_link_libraries(posewatch_reconstruction PUBLIC posewatch_database Ceres::ceres)

# Surveillance: alert rules and the activity timeline, over a person's stream.
add_library(posewatch_surveillance
  surveillance/activity_timeline.cc
  surveillance/alert_rules.cc
  surveillance/fall_detector.cc
  surveillance/trunk_lean.cc
  surveillance/trunk_posture.cc
  surveillance/trunk_tracker.cc
  surveillance/surveillance_monitor.cc
)
target_link_libraries(posewatch_surveillance PUBLIC posewatch_common)

add_library(posewatch_eval_lib eval/evaluation.cc eval/fall_evaluation.cc eval/fall_simulation.cc
  eval/sisfall_evaluation.cc)
target_link_libraries(posewatch_eval_lib PUBLIC posewatch_reconstruction posewatch_surveillance)

add_executable(posewatch-eval tools/posewatch_eval.cc)
target_link_libraries(posewatch-eval PRIVATE posewatch_eval_lib CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(posewatch-db tools/posewatch_db.cc)
target_link_libraries(posewatch-db PRIVATE posewatch_database CLI11::CLI11 nlohmann_json::nlohmann_json)

# The live side: sessions (stream merging, reconstruction thread, broadcast,
# recording) and the network server.
# Session history in SQLite.
add_library(posewatch_history history/history_store.cc)
target_link_libraries(posewatch_history PUBLIC posewatch_surveillance PRIVATE SQLite::SQLite3)

# What a take admits from its capture node; alone, so the fuzzers link it.
add_library(posewatch_intake session/sample_intake.cc session/stored_samples.cc)
target_link_libraries(posewatch_intake PUBLIC posewatch_proto PRIVATE PkgConfig::XXHASH)

# Who may connect: small, so the fuzzers link it alone.
add_library(posewatch_credentials net/credentials.cc)
target_link_libraries(posewatch_credentials PUBLIC posewatch_proto
  PRIVATE PkgConfig::SODIUM tomlplusplus::tomlplusplus)

add_library(posewatch_live
  net/reconstruction_server.cc
  net/replay_stream.cc
  session/capture_intake.cc
  session/reconstruction_pool.cc
  session/session.cc
  session/stream_merger.cc
  session/take_pipeline.cc
  session/viewer_room.cc
)
target_link_libraries(posewatch_live PUBLIC posewatch_reconstruction posewatch_surveillance
  posewatch_history posewatch_net posewatch_credentials posewatch_intake posewatch_vmc)

# The cluster's parts on NATS JetStream (docs/cluster.md).
add_library(posewatch_cluster cluster/jetstream_samples.cc cluster/nats_connection.cc
  cluster/nats_credential_counts.cc cluster/nats_relay.cc cluster/session_leases.cc)
target_link_libraries(posewatch_cluster PUBLIC posewatch_proto PRIVATE PkgConfig::NATS
  PkgConfig::XXHASH)

add_executable(posewatch-server tools/posewatch_server.cc)
target_link_libraries(posewatch-server PRIVATE posewatch_live posewatch_cluster CLI11::CLI11 spdlog::spdlog
  nlohmann_json::nlohmann_json)

add_executable(posewatch-falls tools/posewatch_falls.cc)
target_link_libraries(posewatch-falls PRIVATE posewatch_eval_lib CLI11::CLI11 nlohmann_json::nlohmann_json)

add_executable(posewatch-history tools/posewatch_history.cc)
target_link_libraries(posewatch-history PRIVATE posewatch_history CLI11::CLI11)
