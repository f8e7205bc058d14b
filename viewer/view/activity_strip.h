#pragma once
// The strip along the bottom of the live view: the take's activities so far
// (walk, sit, lie, ...) as coloured spans over session time, and the time
// spent in each posture.

#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "proto/posewatch.pb.h"

namespace posewatch {

struct StripSpan {
  double start = 0, end = 0;  // session time, s
  std::string label;
  glm::vec3 colour{0.5f};
};

struct ActivityStrip {
  double begin = 0, end = 0;  // session time the strip covers
  std::vector<StripSpan> spans;
  std::string legend;  // "walk 0:05:10  sit 1:10:00 ...; upright 1:02:00, ..."
};

// One colour per activity, the same in every viewer.
glm::vec3 ActivityColour(const std::string& label);

// Empty (no spans) before the first activity.
ActivityStrip MakeActivityStrip(const wire::SessionStatus& status);

}  // namespace posewatch
