#include "server/database/motion_database.h"

#include <cstdio>

namespace posewatch {

std::string DatabaseParams::Key() const {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "rate=%.6g redundant_cm=%.6g clip=%d sensors=%s features=%s window=%d "
                "search_dims=%d exact=%d trees=%d",
                rate, redundant_threshold_cm, clip_length, sensors.c_str(),
                std::string(FeatureSetName(features)).c_str(), feature_window, search_dims,
                index.exact, index.trees);
  return buf;
}

size_t MotionDatabase::MemoryBytes() const {
  size_t bytes = 0;
  for (const auto* v :
       {&frame_time, &root_position, &root_rotation, &root_velocity, &root_height, &local_rotations,
        &joint_positions, &joint_velocities, &joint_accelerations, &sensors, &features}) {
    bytes += v->capacity() * sizeof(float);
  }
  for (const auto* v : {&frame_take, &clip_start, &indexed_frames}) {
    bytes += v->capacity() * sizeof(int32_t);
  }
  return bytes;
}

}  // namespace posewatch
