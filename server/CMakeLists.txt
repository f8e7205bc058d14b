add_library(posewatch_database
  database/action_labels.cc
  database/database_builder.cc
  database/database_cache.cc
  database/motion_database.cc
  features/features.cc
  search/feature_index.cc
  search/pca_projection.cc
)
target_link_libraries(posewatch_database
  PUBLIC posewatch_common
  PRIVATE posewatch_flann PkgConfig::XXHASH Threads::Threads Eigen3::Eigen)

add_executable(posewatch-db tools/posewatch_db.cc)
target_link_libraries(posewatch-db PRIVATE posewatch_database CLI11::CLI11 nlohmann_json::nlohmann_json)
target_compile_definitions(posewatch-db PRIVATE
  POSEWATCH_SKELETON_DIR="${POSEWATCH_SKELETON_DIR}")
