#pragma once
// Triangle meshes on the GPU (position + normal) and the few shapes the
// viewer draws: a unit sphere, a unit cylinder along +y, a unit disc.

#include <epoxy/gl.h>

#include <vector>

#include <glm/vec3.hpp>

namespace posewatch {

struct MeshData {
  std::vector<glm::vec3> positions, normals;
};
MeshData SphereMesh(int rings, int segments);
MeshData CylinderMesh(int segments);  // y from 0 to 1, radius 1, no caps
MeshData DiscMesh(int segments);      // in the xz plane, radius 1, normal +y

class Mesh {
 public:
  explicit Mesh(const MeshData& data);
  Mesh(const Mesh&) = delete;
  Mesh& operator=(const Mesh&) = delete;
  ~Mesh();
  void Draw(GLenum mode = GL_TRIANGLES) const;

 private:
  GLuint vao_ = 0, vbo_[2] = {0, 0};
  GLsizei count_ = 0;
};

}  // namespace posewatch
