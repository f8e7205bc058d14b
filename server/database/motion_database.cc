#include "server/database/motion_database.h"

#include <cstdio>

namespace posewatch {

std::string DatabaseParams::Key() const {
  const FeatureLayout layout;  // the feature scales are part of what is built
  char buf[1024];              // room for a set named by all its sites
  std::snprintf(buf, sizeof(buf),
                "rate=%.6g redundant_cm=%.6g clip=%d sensors=%s features=%s window=%d "
                "scales=%g,%g,%g search_dims=%d exact=%d trees=%d",
                rate, redundant_threshold_cm, clip_length, sensors.c_str(),
                std::string(FeatureSetName(features)).c_str(), feature_window,
                static_cast<double>(layout.accel_scale), static_cast<double>(layout.gyro_scale),
                static_cast<double>(layout.orient_scale), search_dims, index.exact, index.trees);
  return buf;
}

size_t MotionDatabase::MemoryBytes() const {
  size_t bytes = 0;
  for (const auto* v : {&frame_time, &root_position, &root_rotation, &root_heading, &root_velocity,
                        &root_height, &local_rotations, &joint_positions, &joint_velocities,
                        &joint_accelerations, &site_velocities, &sensors, &features, &clip_features,
                        &projection.mean, &projection.basis}) {
    bytes += v->capacity() * sizeof(float);
  }
  for (const auto* v : {&frame_take, &clip_start, &indexed_frames, &row_of_frame}) {
    bytes += v->capacity() * sizeof(int32_t);
  }
  return bytes;
}

}  // namespace posewatch
