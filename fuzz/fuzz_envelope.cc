// One envelope's payload, every validation a receiver runs on it: samples,
// a skeleton description, and poses against the skeleton it describes.
#include <cstddef>
#include <cstdint>

#include "proto/framing.h"
#include "proto/wire_convert.h"

using namespace posewatch;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  wire::Envelope e;
  if (!ParsePayload({reinterpret_cast<const char*>(data), size}, &e)) return 0;
  for (const wire::SensorSample& s : e.samples().samples()) {
    if (ValidateSample(s)) (void)ReadingFromWire(s);
  }
  if (e.has_skeleton()) {
    Result<SkeletonInfo> info = SkeletonFromWire(e.skeleton());
    if (info && e.has_pose() == false) {
      wire::PoseFrame pose;
      PoseToWire({0, 1, 0}, std::vector<glm::dquat>(info->skeleton.joints.size()), &pose);
      if (ValidatePose(pose, *info)) {
        glm::dvec3 root;
        std::vector<glm::dquat> rotations;
        PoseFromWire(pose, &root, &rotations);
      }
    }
  }
  if (e.has_pose()) {
    SkeletonInfo two;
    two.skeleton.joints.resize(2);
    if (ValidatePose(e.pose(), two)) {
      glm::dvec3 root;
      std::vector<glm::dquat> rotations;
      PoseFromWire(e.pose(), &root, &rotations);
    }
  }
  return 0;
}
