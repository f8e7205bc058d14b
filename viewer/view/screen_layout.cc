#include "viewer/view/screen_layout.h"

#include <algorithm>

namespace posewatch {
namespace {

// stb_easy_font's glyphs are about 6 pixels wide and 9 high at scale 1.
constexpr float kGlyphWidth = 6, kLineHeight = 11;

// TEXT cut to what fits between X and 12 pixels from the right edge, with
// "..." where it was cut: a long alert message stays readable at its start.
std::string Fit(const std::string& text, float x, float scale, float width) {
  const float room = width - 12 - x;
  const size_t fits = room > 0 ? static_cast<size_t>(room / (kGlyphWidth * scale)) : 0;
  if (text.size() <= fits) return text;
  return fits > 3 ? text.substr(0, fits - 3) + "..." : std::string();
}

}  // namespace

const char* const kKeyHelp[] = {
    "drag with the mouse    turn around the body",
    "scroll                 zoom in and out",
    "A                      acknowledge the newest alert",
    "C                      close it",
    "space                  pause or play a replay",
    "left / right           back or forward 5 s",
    "up / down              faster or slower",
    "?                      show or hide this help",
    nullptr,
};

void LayOutScreen(const ViewFrame& frame, int width, int height, bool help, ScreenLayout* out) {
  out->boxes.clear();
  out->texts.clear();
  const float w = static_cast<float>(width), h = static_cast<float>(height);
  float y = 12;
  if (frame.banner) {
    const Banner& b = *frame.banner;
    const float banner_h = 3 * kLineHeight + 2 * 2 * kLineHeight + 16;
    out->boxes.push_back({0, 0, w, banner_h, b.critical ? kBannerRed : kBannerAmber});
    out->texts.push_back({12, 8, Fit(b.headline, 12, 3, w), kWhite, 3});
    out->texts.push_back({12, 8 + 3 * kLineHeight, Fit(b.detail, 12, 2, w), kWhite, 2});
    out->texts.push_back(
        {12, 8 + 3 * kLineHeight + 2 * kLineHeight, Fit(b.action, 12, 2, w), kWhite, 2});
    y = banner_h + 12;
  }

  // The help panel covers the middle: the lines would show through it.
  for (size_t i = 0; i < frame.lines.lines.size() && !help; ++i) {
    const auto& [text, colour] = frame.lines.lines[i];
    out->texts.push_back({12, y, Fit(text, 12, 2, w), colour, 2});
    y += 2 * kLineHeight;
  }
  const ActivityStrip& strip = frame.strip;
  float bottom = h - 12;  // of the free space above the strip
  if (!strip.spans.empty() && strip.end > strip.begin) {
    const float x0 = 12, bar_w = w - 24, bar_y = h - 40, bar_h = 14;
    out->boxes.push_back({x0, bar_y, bar_w, bar_h, glm::vec3(0.2f)});
    const double span = strip.end - strip.begin;
    for (const StripSpan& s : strip.spans) {
      const float a = x0 + bar_w * static_cast<float>((s.start - strip.begin) / span);
      const float b = x0 + bar_w * static_cast<float>((s.end - strip.begin) / span);
      out->boxes.push_back({a, bar_y, std::max(b - a, 1.0f), bar_h, s.colour});
    }
    out->texts.push_back({x0, bar_y - 2 * kLineHeight - 4, Fit(strip.legend, x0, 2, w), kGrey, 2});
    bottom = bar_y - 2 * kLineHeight - 8;
    const std::string begin = Clock(strip.begin), end = Clock(strip.end);
    out->texts.push_back({x0, bar_y + bar_h + 4, begin, kGrey, 2.0f});
    out->texts.push_back({x0 + bar_w - 2.0f * kGlyphWidth * static_cast<float>(end.size()),
                          bar_y + bar_h + 4, end, kGrey, 2.0f});
  } else if (!strip.legend.empty()) {
    // Today's totals with no activity to draw (between takes).
    const float legend_y = h - 12 - 2 * kLineHeight;
    out->texts.push_back({12, legend_y, Fit(strip.legend, 12, 2, w), kGrey, 2});
    bottom = legend_y - 4;
  }
  if (help) {
    int n = 0;
    while (kKeyHelp[n] != nullptr) ++n;
    const float panel_w = std::max(0.0f, std::min(w - 24, 2 * kGlyphWidth * 50 + 24));
    const float panel_h = (n + 1) * 2 * kLineHeight + 24;
    const float px = (w - panel_w) / 2, py = std::max(12.0f, (h - panel_h) / 2);
    out->boxes.push_back({px, py, panel_w, panel_h, glm::vec3(0.08f)});
    out->texts.push_back({px + 12, py + 12, "Keys", kWhite, 2});
    for (int i = 0; i < n; ++i) {
      out->texts.push_back({px + 12, py + 12 + (i + 1) * 2 * kLineHeight,
                            Fit(kKeyHelp[i], px + 12, 2, w), kGrey, 2});
    }
  } else {
    const std::string hint = "? keys";
    out->texts.push_back({w - 12 - 2 * kGlyphWidth * static_cast<float>(hint.size()),
                          bottom - 2 * kLineHeight, hint, kGrey, 2});
  }
}

}  // namespace posewatch
