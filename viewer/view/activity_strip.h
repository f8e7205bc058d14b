#pragma once
// The strip along the bottom of the live view: the recent activities (walk,
// sit, lie, ...; the server sends the last closed ones and the one in
// progress) as coloured spans over session time, and today's time in each
// activity and posture (from a server too old to send them: the recent
// activities' and the take's).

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
  std::string legend;  // "today: walk 0:05:10  sit 1:10:00; upright 1:02:00, ..."
};

// One colour per activity, the same in every viewer.
glm::vec3 ActivityColour(const std::string& label);

// No spans before the first activity; a legend once there is a total to give.
ActivityStrip MakeActivityStrip(const wire::SessionStatus& status);

}  // namespace posewatch
