#include "viewer/render/offscreen_target.h"

#include <stb/stb_image_write.h>

#include <vector>

#include "common/util/file_io.h"

namespace posewatch {

Result<std::unique_ptr<OffscreenTarget>> OffscreenTarget::Create(int width, int height) {
  std::unique_ptr<OffscreenTarget> t(new OffscreenTarget());
  glGenFramebuffers(1, &t->fbo_);
  glBindFramebuffer(GL_FRAMEBUFFER, t->fbo_);
  glGenRenderbuffers(1, &t->colour_);
  glBindRenderbuffer(GL_RENDERBUFFER, t->colour_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_RGBA8, width, height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_COLOR_ATTACHMENT0, GL_RENDERBUFFER, t->colour_);
  glGenRenderbuffers(1, &t->depth_);
  glBindRenderbuffer(GL_RENDERBUFFER, t->depth_);
  glRenderbufferStorage(GL_RENDERBUFFER, GL_DEPTH_COMPONENT24, width, height);
  glFramebufferRenderbuffer(GL_FRAMEBUFFER, GL_DEPTH_ATTACHMENT, GL_RENDERBUFFER, t->depth_);
  if (glCheckFramebufferStatus(GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE) {
    return Error{"the off-screen framebuffer is incomplete"};
  }
  return t;
}

OffscreenTarget::~OffscreenTarget() {
  glDeleteRenderbuffers(1, &depth_);
  glDeleteRenderbuffers(1, &colour_);
  glDeleteFramebuffers(1, &fbo_);
}

void OffscreenTarget::Bind() const {
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_);
}

Status OffscreenTarget::SavePng(int width, int height, const std::filesystem::path& path) {
  std::vector<unsigned char> pixels(static_cast<size_t>(width) * height * 4);
  glPixelStorei(GL_PACK_ALIGNMENT, 1);
  glReadPixels(0, 0, width, height, GL_RGBA, GL_UNSIGNED_BYTE, pixels.data());
  stbi_flip_vertically_on_write(1);
  std::string png;
  const auto append = [](void* out, void* data, int size) {
    static_cast<std::string*>(out)->append(static_cast<const char*>(data), size);
  };
  if (!stbi_write_png_to_func(append, &png, width, height, 4, pixels.data(), width * 4)) {
    return Error{path.string() + ": could not encode the PNG"};
  }
  return WriteFileAtomically(path, png);
}

}  // namespace posewatch
