#pragma once
// Falls made from real takes, to measure the fall alert where no recording
// of a real fall exists: from START on, the body (frozen in its pose of that
// moment) topples about a horizontal axis through its feet in the wanted
// DIRECTION, accelerating like a falling body, reaches the floor after
// DURATION with an abrupt stop (the impact), then lies still.

#include "common/motion/pose_track.h"

namespace posewatch {

struct FallSpec {
  double start = 0;               // s into the take
  double duration = 1.0;          // s from upright to the floor
  glm::dvec3 direction{0, 0, 1};  // where the body falls to, horizontal
  double lie = 5.0;               // s lying afterwards
  double final_tilt = 1.5;        // radians at the floor (about 86 degrees)
};

// TRACK's local transforms with the fall appended at START (the rest of the
// take dropped). UP is the world's up; GROUND the floor's height along it,
// both in the skeleton's units.
PoseTrack SimulateFall(const PoseTrack& track, const FallSpec& spec, const glm::dvec3& up,
                       double ground);

}  // namespace posewatch
