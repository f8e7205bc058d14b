#pragma once
// Where the 2D parts of a frame go on the window: the alert banner across
// the top, the text lines below it, the activity strip along the bottom and
// the key help over the middle. Boxes and text in pixels from the top left,
// for the renderer's overlay to draw (boxes first); no GL in here.

#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "viewer/view/frame_source.h"

namespace posewatch {

struct ScreenBox {
  float x, y, width, height;
  glm::vec3 colour;
};

struct ScreenText {
  float x, y;
  std::string text;
  glm::vec3 colour;
  float scale;
};

struct ScreenLayout {
  std::vector<ScreenBox> boxes;
  std::vector<ScreenText> texts;
};

inline const glm::vec3 kBannerRed(0.78f, 0.12f, 0.10f), kBannerAmber(0.85f, 0.55f, 0.05f);

// The keys, as '?' shows them.
extern const char* const kKeyHelp[];

// Replaces OUT's contents; reuses its storage.
void LayOutScreen(const ViewFrame& frame, int width, int height, bool help, ScreenLayout* out);

}  // namespace posewatch
