add_library(posewatch_common
  bvh/bvh_frame_reader.cc
  bvh/bvh_reader.cc
  bvh/bvh_stream.cc
  bvh/bvh_writer.cc
  math/rotation.cc
  motion/body_kinematics.cc
  motion/pose_recording.cc
  motion/pose_track.cc
  motion/prepared_take.cc
  sensors/orientation_filter.cc
  sisfall/sisfall_file.cc
  sensors/sensor_sites.cc
  sensors/virtual_sensors.cc
  skeleton/forward_kinematics.cc
  skeleton/humanoid_bones.cc
  skeleton/t_pose.cc
  skeleton/skeleton.cc
  skeleton/skeleton_mapping.cc
  util/config_file.cc
  util/install_paths.cc
  util/latency_histogram.cc
  util/file_io.cc
  util/log_text.cc
  util/utc_time.cc
)
target_include_directories(posewatch_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(posewatch_common PUBLIC glm::glm CLI11::CLI11 PRIVATE tomlplusplus::tomlplusplus)
target_compile_definitions(posewatch_common PUBLIC GLM_FORCE_CXX17 GLM_FORCE_SILENT_WARNINGS)
# The source tree's skeleton mappings, for programs run from the build tree.
set_source_files_properties(util/install_paths.cc PROPERTIES
  COMPILE_DEFINITIONS POSEWATCH_SKELETON_DIR="${POSEWATCH_SKELETON_DIR}")
