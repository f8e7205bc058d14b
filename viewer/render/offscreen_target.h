#pragma once
// A framebuffer to render into without a visible window (--headless), and
// its pixels saved as PNG.

#include <epoxy/gl.h>

#include <filesystem>
#include <memory>

#include "common/util/result.h"

namespace posewatch {

class OffscreenTarget {
 public:
  static Result<std::unique_ptr<OffscreenTarget>> Create(int width, int height);
  OffscreenTarget(const OffscreenTarget&) = delete;
  OffscreenTarget& operator=(const OffscreenTarget&) = delete;
  ~OffscreenTarget();
  void Bind() const;
  // Reads the framebuffer bound now (WIDTH x HEIGHT) and writes a PNG atomically.
  static Status SavePng(int width, int height, const std::filesystem::path& path);

 private:
  OffscreenTarget() = default;
  GLuint fbo_ = 0, colour_ = 0, depth_ = 0;
};

}  // namespace posewatch
