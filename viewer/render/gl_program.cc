#include "viewer/render/gl_program.h"

#include <vector>

namespace posewatch {
namespace {

Result<GLuint> Compile(GLenum type, const char* source, const std::string& name) {
  const GLuint shader = glCreateShader(type);
  glShaderSource(shader, 1, &source, nullptr);
  glCompileShader(shader);
  GLint ok = 0;
  glGetShaderiv(shader, GL_COMPILE_STATUS, &ok);
  if (!ok) {
    GLint length = 0;
    glGetShaderiv(shader, GL_INFO_LOG_LENGTH, &length);
    std::vector<char> log(static_cast<size_t>(std::max(length, 1)));
    glGetShaderInfoLog(shader, length, nullptr, log.data());
    glDeleteShader(shader);
    return Error{name + (type == GL_VERTEX_SHADER ? " vertex" : " fragment") +
                 " shader: " + log.data()};
  }
  return shader;
}

}  // namespace

Result<GlProgram> GlProgram::Build(const char* vertex, const char* fragment,
                                   const std::string& name) {
  Result<GLuint> vs = Compile(GL_VERTEX_SHADER, vertex, name);
  if (!vs) return vs.error();
  Result<GLuint> fs = Compile(GL_FRAGMENT_SHADER, fragment, name);
  if (!fs) {
    glDeleteShader(*vs);
    return fs.error();
  }
  GlProgram p;
  p.id_ = glCreateProgram();
  glAttachShader(p.id_, *vs);
  glAttachShader(p.id_, *fs);
  glLinkProgram(p.id_);
  glDeleteShader(*vs);
  glDeleteShader(*fs);
  GLint ok = 0;
  glGetProgramiv(p.id_, GL_LINK_STATUS, &ok);
  if (!ok) {
    char log[1024] = {};
    glGetProgramInfoLog(p.id_, sizeof(log), nullptr, log);
    return Error{name + " program: " + log};
  }
  return p;
}

GlProgram::~GlProgram() {
  if (id_) glDeleteProgram(id_);
}

}  // namespace posewatch
