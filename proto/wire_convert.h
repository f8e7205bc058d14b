#pragma once
// The one place wire messages meet the project's types (GLM, Skeleton,
// sensor readings), and where every received message is validated before use.

#include <span>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/vec3.hpp>

#include "common/sensors/sensor_input.h"
#include "common/sensors/virtual_sensors.h"
#include "common/sensors/wiimote_constants.h"
#include "common/skeleton/skeleton.h"
#include "common/util/result.h"
#include "proto/posewatch.pb.h"

namespace posewatch {

void ToWire(const glm::dvec3& v, wire::Vec3* out);
void ToWire(const glm::dquat& q, wire::Quat* out);
glm::dvec3 FromWire(const wire::Vec3& v);
glm::dquat FromWire(const wire::Quat& q);

int64_t WallClockMicros();  // the clock timestamps on the wire use

// The reading a sample carries (accel, gyro, orientation).
SensorReading ReadingFromWire(const wire::SensorSample& sample);
SampleHealth HealthFromWire(const wire::SensorSample& sample);
void ReadingToWire(const SensorReading& reading, wire::SensorSample* out);

// What a worn remote can physically report, with room to spare: the Wii
// Remote saturates at 3.6 g and the MotionPlus at about 32 rad/s, the belt
// devices of real-fall recordings at 16 g and 35 rad/s. Anything beyond is
// not a measurement and never reaches the reconstruction.
inline constexpr double kMaxSampleAccel = 24 * wiimote::kStandardGravity;  // m/s^2, per axis
inline constexpr double kMaxSampleGyro = 50;                               // rad/s, per axis
// Timestamps are microseconds since 1970 on the capture node; beyond the
// year 2200 (or before 1970) a value is an attack or a broken clock, and
// the arithmetic on it could overflow.
inline constexpr int64_t kMaxTimestampUs = 7'258'118'400'000'000;

// A sample a peer sent: site in range, sequence from 1, values finite and
// within what a remote can measure, a unit orientation, timestamps, flags
// and battery in range. The error names the field and its value.
Status ValidateSample(const wire::SensorSample& sample);

struct SkeletonInfo {
  Skeleton skeleton;
  double metres_per_unit = 1;
  double frame_rate = 30;
  std::vector<std::string> action_labels;
  int filter_latency_frames = 0;
  std::string name;
  std::vector<std::string> humanoid;  // per joint: its Unity bone name, or empty (or none)
  std::vector<glm::dquat> t_pose;     // per joint: local rotation in the T-pose (or none)
};
void DescribeSkeleton(const SkeletonInfo& info, wire::SkeletonDescription* out);
// Parents before children, known channel names, finite offsets, a unit and
// rate, humanoid bone names that Unity knows, each at most once, and a
// T-pose of unit rotations on every joint or on none.
Result<SkeletonInfo> SkeletonFromWire(const wire::SkeletonDescription& desc);

// Pose frames carry local rotations as w, x, y, z per joint.
void PoseToWire(const glm::dvec3& root, std::span<const glm::dquat> rotations,
                wire::PoseFrame* out);
// Checks a pose against the skeleton it claims to move.
Status ValidatePose(const wire::PoseFrame& pose, const SkeletonInfo& skeleton);
void PoseFromWire(const wire::PoseFrame& pose, glm::dvec3* root,
                  std::vector<glm::dquat>* rotations);

}  // namespace posewatch
