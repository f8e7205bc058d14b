#pragma once
// Screen-space text (stb_easy_font's quads) and filled boxes (banners,
// strips, panels behind text), drawn over the scene in the order queued.

#include <memory>
#include <string>
#include <vector>

#include <glm/vec3.hpp>

#include "viewer/render/gl_program.h"

namespace posewatch {

class TextOverlay {
 public:
  static Result<std::unique_ptr<TextOverlay>> Create();
  TextOverlay(const TextOverlay&) = delete;
  TextOverlay& operator=(const TextOverlay&) = delete;
  ~TextOverlay();

  // Queues TEXT at pixel (X, Y) from the top left; SCALE enlarges the font.
  void Add(float x, float y, const std::string& text, const glm::vec3& colour, float scale = 2);
  // Queues a filled box, top left at pixel (X, Y).
  void AddBox(float x, float y, float width, float height, const glm::vec3& colour);
  // Draws what was queued over a WIDTH x HEIGHT viewport, then forgets it.
  void Draw(int width, int height);

 private:
  TextOverlay() = default;
  struct Vertex {
    float x, y;
    float r, g, b;
  };
  GlProgram program_;
  GLuint vao_ = 0, vbo_ = 0;
  std::vector<Vertex> vertices_;
  std::vector<char> scratch_;
};

}  // namespace posewatch
