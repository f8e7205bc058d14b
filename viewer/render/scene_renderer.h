#pragma once
// The 3D scene: the body as shaded capsules (a cylinder per bone with a
// sphere at each end, each as thick as the body says), a floor grid, and
// soft contact shadows under the joints that darken as they near the floor.

#include <memory>
#include <vector>

#include <glm/vec3.hpp>

#include "viewer/render/body_pose.h"
#include "viewer/render/gl_program.h"
#include "viewer/render/mesh.h"
#include "viewer/render/orbit_camera.h"

namespace posewatch {

class SceneRenderer {
 public:
  static Result<std::unique_ptr<SceneRenderer>> Create();
  SceneRenderer(const SceneRenderer&) = delete;
  SceneRenderer& operator=(const SceneRenderer&) = delete;
  ~SceneRenderer();
  void Draw(const OrbitCamera& camera, int width, int height, const BodyPose* body);

 private:
  SceneRenderer() = default;
  GlProgram shaded_, flat_;
  std::unique_ptr<Mesh> sphere_, cylinder_, disc_;
  GLuint grid_vao_ = 0, grid_vbo_ = 0;
  GLsizei grid_count_ = 0;
};

}  // namespace posewatch
