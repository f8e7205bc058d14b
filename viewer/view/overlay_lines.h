#pragma once
// The text beside the body: lines with a colour each, and what a live
// session's lines say (link, action, posture, activities, remotes, alerts).

#include <string>
#include <utility>
#include <vector>

#include <glm/vec3.hpp>

#include "viewer/link/viewer_link.h"

namespace posewatch {

inline const glm::vec3 kWhite(0.95f), kGrey(0.7f), kAmber(1, 0.7f, 0.2f), kRed(1, 0.35f, 0.3f);

struct Lines {
  std::vector<std::pair<std::string, glm::vec3>> lines;
  void Add(const std::string& s, const glm::vec3& c) { lines.emplace_back(s, c); }
};

// H:MM:SS; "?:??:??" for a negative, non-finite or absurd time.
std::string Clock(double seconds);
// The names of the sites in MASK (a bit per SensorSite), comma separated.
std::string SiteNames(uint32_t mask);

// Why the clinic server cannot be reached, in words and since when (NOW_US:
// the wall clock, for the date); empty while the link is up. The raw error
// is logged by the frame source.
std::string LinkTrouble(const LinkSnapshot& snap, int64_t now_us);

void LiveOverlay(const LinkSnapshot& snap, const std::string& session, int64_t now_us, Lines* out);

}  // namespace posewatch
