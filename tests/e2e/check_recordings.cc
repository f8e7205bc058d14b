// Checks what an end-to-end run left behind:
//   check_recordings --reference SERVER.bvh --recording VIEWER.bvh ... [--screenshot PNG ...]
//   check_recordings --screenshot PNG [--alert-banner]
//   check_recordings --log capture.pwlog --sites N --samples TOTAL
// Recordings must have the reference's frames, in order, with the same
// values; a screenshot must show the whole body, inside the frame, and with
// --alert-banner the red banner of a critical alert across its top; a
// capture log must hold every sample exactly once and in order.

#include <stb/stb_image.h>

#include <cmath>
#include <cstdio>
#include <map>

#include <CLI/CLI.hpp>

#include "common/bvh/bvh_reader.h"
#include "proto/sample_log.h"

namespace pw = posewatch;

namespace {

int Fail(const std::string& m) {
  std::fprintf(stderr, "check_recordings: %s\n", m.c_str());
  return 1;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"end-to-end checks"};
  std::string reference, log;
  std::vector<std::string> recordings, screenshots;
  int sites = 0;
  bool alert_banner = false;
  long long samples = 0;
  app.add_option("--reference", reference);
  app.add_option("--recording", recordings);
  app.add_option("--screenshot", screenshots);
  app.add_flag("--alert-banner", alert_banner);
  app.add_option("--log", log);
  app.add_option("--sites", sites);
  app.add_option("--samples", samples);
  CLI11_PARSE(app, argc, argv);

  if (!reference.empty()) {
    pw::Result<pw::Take> ref = pw::ReadBvhFile(reference);
    if (!ref) return Fail(ref.error().message);
    if (ref->frame_count == 0) return Fail(reference + ": no frames");
    for (const std::string& r : recordings) {
      pw::Result<pw::Take> got = pw::ReadBvhFile(r);
      if (!got) return Fail(got.error().message);
      if (!got->skeleton.SameHierarchy(ref->skeleton)) return Fail(r + ": another skeleton");
      if (got->frame_count != ref->frame_count) {
        return Fail(r + ": " + std::to_string(got->frame_count) + " poses, the server recorded " +
                    std::to_string(ref->frame_count));
      }
      double worst = 0;
      for (size_t i = 0; i < ref->values.size(); ++i) {
        worst = std::max(worst, std::abs(ref->values[i] - got->values[i]));
      }
      if (worst > 1e-3)
        return Fail(r + ": differs from the server's recording by " + std::to_string(worst));
      std::printf("%s: %d poses, identical to the server's (max difference %.2g)\n", r.c_str(),
                  got->frame_count, worst);
    }
  }
  for (const std::string& s : screenshots) {
    int w = 0, h = 0, n = 0;
    unsigned char* px = stbi_load(s.c_str(), &w, &h, &n, 3);
    if (!px) return Fail(s + ": not a readable image");
    long body = 0, at_edge = 0, banner = 0;
    const int band = h / 12;  // the banner's top rows
    for (int y = 0; y < h; ++y) {
      for (int x = 0; x < w; ++x) {
        const unsigned char* p = px + 3 * (static_cast<long>(y) * w + x);
        const int r = p[0], g = p[1], b = p[2];
        // The activity strip's rows (its "sit" blue) are not the body.
        const bool strip = y >= h - 44 && y < h - 16;
        if (!strip && b > 120 && b > r + 50 && g > r) {  // the body's blue, shaded
          ++body;
          if (x == 0 || y == 0 || x == w - 1 || y == h - 1) ++at_edge;
        }
        if (y < band && r > 170 && g < 80 && b < 80) ++banner;  // kBannerRed
      }
    }
    stbi_image_free(px);
    if (body < 500)
      return Fail(s + ": the body is not visible (" + std::to_string(body) + " body pixels)");
    if (at_edge > 0) {
      return Fail(s + ": the body runs out of the frame (" + std::to_string(at_edge) +
                  " body pixels on its edge)");
    }
    if (alert_banner && banner < static_cast<long>(w) * band / 2) {
      return Fail(s + ": no alert banner across the top (" + std::to_string(banner) +
                  " banner pixels in the top " + std::to_string(band) + " rows)");
    }
    std::printf("%s: %dx%d, %ld body pixels%s\n", s.c_str(), w, h, body,
                alert_banner ? ", the alert banner on top" : "");
  }
  if (!log.empty()) {
    pw::Result<pw::SampleLog> l = pw::ReadSampleLog(log);
    if (!l) return Fail(l.error().message);
    std::map<uint32_t, uint64_t> last;
    long long total = 0;
    for (const auto& b : l->batches) {
      for (const auto& s : b.samples()) {
        uint64_t& prev = last[s.site()];
        if (s.sequence() != prev + 1) {
          return Fail(log + ": site " + std::to_string(s.site()) + " sample " +
                      std::to_string(s.sequence()) + " after " + std::to_string(prev) +
                      (s.sequence() <= prev ? " (a duplicate)" : " (a gap)"));
        }
        prev = s.sequence();
        ++total;
      }
    }
    if (static_cast<int>(last.size()) != sites) {
      return Fail(log + ": " + std::to_string(last.size()) + " sites, expected " +
                  std::to_string(sites));
    }
    if (total != samples) {
      return Fail(log + ": " + std::to_string(total) + " samples, expected " +
                  std::to_string(samples));
    }
    std::printf("%s: %lld samples of %d sites, each once and in order\n", log.c_str(), total,
                sites);
  }
  return 0;
}
