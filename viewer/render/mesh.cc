#include "viewer/render/mesh.h"

#include <cmath>

#include <glm/gtc/constants.hpp>

namespace posewatch {

MeshData SphereMesh(int rings, int segments) {
  MeshData m;
  auto point = [&](int r, int s) {
    const float theta = glm::pi<float>() * r / rings;
    const float phi = 2 * glm::pi<float>() * s / segments;
    return glm::vec3(std::sin(theta) * std::cos(phi), std::cos(theta),
                     std::sin(theta) * std::sin(phi));
  };
  for (int r = 0; r < rings; ++r) {
    for (int s = 0; s < segments; ++s) {
      const glm::vec3 a = point(r, s), b = point(r + 1, s), c = point(r + 1, s + 1),
                      d = point(r, s + 1);
      for (const glm::vec3& p : {a, b, c, a, c, d}) {
        m.positions.push_back(p);
        m.normals.push_back(p);
      }
    }
  }
  return m;
}

MeshData CylinderMesh(int segments) {
  MeshData m;
  for (int s = 0; s < segments; ++s) {
    const float a0 = 2 * glm::pi<float>() * s / segments;
    const float a1 = 2 * glm::pi<float>() * (s + 1) / segments;
    const glm::vec3 n0(std::cos(a0), 0, std::sin(a0)), n1(std::cos(a1), 0, std::sin(a1));
    const glm::vec3 up(0, 1, 0);
    for (const auto& [p, n] :
         {std::pair{n0, n0}, {n0 + up, n0}, {n1 + up, n1}, {n0, n0}, {n1 + up, n1}, {n1, n1}}) {
      m.positions.push_back(p);
      m.normals.push_back(n);
    }
  }
  return m;
}

MeshData DiscMesh(int segments) {
  MeshData m;
  for (int s = 0; s < segments; ++s) {
    const float a0 = 2 * glm::pi<float>() * s / segments;
    const float a1 = 2 * glm::pi<float>() * (s + 1) / segments;
    for (const glm::vec3& p : {glm::vec3(0), glm::vec3(std::cos(a1), 0, std::sin(a1)),
                               glm::vec3(std::cos(a0), 0, std::sin(a0))}) {
      m.positions.push_back(p);
      m.normals.push_back({0, 1, 0});
    }
  }
  return m;
}

Mesh::Mesh(const MeshData& data) : count_(static_cast<GLsizei>(data.positions.size())) {
  glGenVertexArrays(1, &vao_);
  glBindVertexArray(vao_);
  glGenBuffers(2, vbo_);
  const std::vector<glm::vec3>* arrays[2] = {&data.positions, &data.normals};
  for (GLuint i = 0; i < 2; ++i) {
    glBindBuffer(GL_ARRAY_BUFFER, vbo_[i]);
    glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(arrays[i]->size() * sizeof(glm::vec3)),
                 arrays[i]->data(), GL_STATIC_DRAW);
    glEnableVertexAttribArray(i);
    glVertexAttribPointer(i, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
  }
  glBindVertexArray(0);
}

Mesh::~Mesh() {
  glDeleteBuffers(2, vbo_);
  glDeleteVertexArrays(1, &vao_);
}

void Mesh::Draw(GLenum mode) const {
  glBindVertexArray(vao_);
  glDrawArrays(mode, 0, count_);
}

}  // namespace posewatch
