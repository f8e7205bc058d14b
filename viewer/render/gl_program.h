#pragma once
// A linked GLSL 3.30 program; compile and link errors carry the GL log.

#include <epoxy/gl.h>

#include <string>

#include "common/util/result.h"

namespace posewatch {

class GlProgram {
 public:
  static Result<GlProgram> Build(const char* vertex, const char* fragment, const std::string& name);
  GlProgram() = default;
  GlProgram(GlProgram&& o) noexcept : id_(o.id_) { o.id_ = 0; }
  GlProgram& operator=(GlProgram&& o) noexcept {
    std::swap(id_, o.id_);
    return *this;
  }
  ~GlProgram();
  GLuint id() const { return id_; }
  GLint Uniform(const char* name) const { return glGetUniformLocation(id_, name); }

 private:
  GLuint id_ = 0;
};

}  // namespace posewatch
