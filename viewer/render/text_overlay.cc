#include "viewer/render/text_overlay.h"

#include <stb/stb_easy_font.h>

#include <memory>

namespace posewatch {
namespace {

constexpr const char* kVertex = R"(#version 330 core
layout(location = 0) in vec2 position;
layout(location = 1) in vec3 colour;
uniform vec2 viewport;
out vec3 tint;
void main() {
  tint = colour;
  gl_Position = vec4(position.x / viewport.x * 2.0 - 1.0, 1.0 - position.y / viewport.y * 2.0, 0, 1);
})";
constexpr const char* kFragment = R"(#version 330 core
in vec3 tint;
out vec4 fragment;
void main() { fragment = vec4(tint, 1.0); })";

}  // namespace

Result<std::unique_ptr<TextOverlay>> TextOverlay::Create() {
  std::unique_ptr<TextOverlay> t(new TextOverlay());
  Result<GlProgram> p = GlProgram::Build(kVertex, kFragment, "text");
  if (!p) return p.error();
  t->program_ = std::move(*p);
  glGenVertexArrays(1, &t->vao_);
  glBindVertexArray(t->vao_);
  glGenBuffers(1, &t->vbo_);
  glBindBuffer(GL_ARRAY_BUFFER, t->vbo_);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 2, GL_FLOAT, GL_FALSE, sizeof(Vertex), nullptr);
  glEnableVertexAttribArray(1);
  glVertexAttribPointer(1, 3, GL_FLOAT, GL_FALSE, sizeof(Vertex),
                        reinterpret_cast<void*>(2 * sizeof(float)));
  glBindVertexArray(0);
  return t;
}

TextOverlay::~TextOverlay() {
  glDeleteBuffers(1, &vbo_);
  glDeleteVertexArrays(1, &vao_);
}

void TextOverlay::Add(float x, float y, const std::string& text, const glm::vec3& colour,
                      float scale) {
  // stb_easy_font writes 4 vertices of 16 bytes per quad; about 270 bytes per character.
  scratch_.resize(text.size() * 300 + 64);
  std::string copy = text;
  const int quads = stb_easy_font_print(0, 0, copy.data(), nullptr, scratch_.data(),
                                        static_cast<int>(scratch_.size()));
  for (int q = 0; q < quads; ++q) {
    const float* v = reinterpret_cast<const float*>(scratch_.data() + q * 64);
    auto at = [&](int i) {
      return Vertex{x + scale * v[i * 4], y + scale * v[i * 4 + 1], colour.r, colour.g, colour.b};
    };
    for (int i : {0, 1, 2, 0, 2, 3}) vertices_.push_back(at(i));
  }
}

void TextOverlay::AddBox(float x, float y, float width, float height, const glm::vec3& colour) {
  const Vertex a{x, y, colour.r, colour.g, colour.b}, b{x + width, y, colour.r, colour.g, colour.b},
      c{x + width, y + height, colour.r, colour.g, colour.b},
      d{x, y + height, colour.r, colour.g, colour.b};
  vertices_.insert(vertices_.end(), {a, b, c, a, c, d});
}

void TextOverlay::Draw(int width, int height) {
  if (vertices_.empty()) return;
  glDisable(GL_DEPTH_TEST);
  glUseProgram(program_.id());
  glUniform2f(program_.Uniform("viewport"), static_cast<float>(width), static_cast<float>(height));
  glBindVertexArray(vao_);
  glBindBuffer(GL_ARRAY_BUFFER, vbo_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(vertices_.size() * sizeof(Vertex)),
               vertices_.data(), GL_STREAM_DRAW);
  glDrawArrays(GL_TRIANGLES, 0, static_cast<GLsizei>(vertices_.size()));
  vertices_.clear();
  glEnable(GL_DEPTH_TEST);
}

}  // namespace posewatch
