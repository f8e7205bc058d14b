#include "viewer/render/scene_renderer.h"

#include <glm/gtc/matrix_transform.hpp>
#include <glm/gtc/type_ptr.hpp>
#include <glm/gtx/quaternion.hpp>

namespace posewatch {
namespace {

constexpr const char* kShadedVertex = R"(#version 330 core
layout(location = 0) in vec3 position;
layout(location = 1) in vec3 normal;
uniform mat4 model, view_projection;
uniform mat3 normal_matrix;
out vec3 world_normal;
void main() {
  world_normal = normalize(normal_matrix * normal);
  gl_Position = view_projection * model * vec4(position, 1.0);
})";
constexpr const char* kShadedFragment = R"(#version 330 core
in vec3 world_normal;
uniform vec3 colour;
out vec4 fragment;
void main() {
  vec3 light = normalize(vec3(0.4, 1.0, 0.6));
  float diffuse = max(dot(normalize(world_normal), light), 0.0);
  fragment = vec4(colour * (0.3 + 0.7 * diffuse), 1.0);
})";
constexpr const char* kFlatVertex = R"(#version 330 core
layout(location = 0) in vec3 position;
uniform mat4 model, view_projection;
void main() { gl_Position = view_projection * model * vec4(position, 1.0); })";
constexpr const char* kFlatFragment = R"(#version 330 core
uniform vec4 colour;
out vec4 fragment;
void main() { fragment = colour; })";

}  // namespace

Result<std::unique_ptr<SceneRenderer>> SceneRenderer::Create() {
  std::unique_ptr<SceneRenderer> r(new SceneRenderer());
  Result<GlProgram> shaded = GlProgram::Build(kShadedVertex, kShadedFragment, "shaded");
  if (!shaded) return shaded.error();
  Result<GlProgram> flat = GlProgram::Build(kFlatVertex, kFlatFragment, "flat");
  if (!flat) return flat.error();
  r->shaded_ = std::move(*shaded);
  r->flat_ = std::move(*flat);
  r->sphere_ = std::make_unique<Mesh>(SphereMesh(10, 16));
  r->cylinder_ = std::make_unique<Mesh>(CylinderMesh(16));
  r->disc_ = std::make_unique<Mesh>(DiscMesh(24));
  std::vector<glm::vec3> lines;
  for (int i = -10; i <= 10; ++i) {
    lines.push_back({i * 0.5f, 0, -5});
    lines.push_back({i * 0.5f, 0, 5});
    lines.push_back({-5, 0, i * 0.5f});
    lines.push_back({5, 0, i * 0.5f});
  }
  r->grid_count_ = static_cast<GLsizei>(lines.size());
  glGenVertexArrays(1, &r->grid_vao_);
  glBindVertexArray(r->grid_vao_);
  glGenBuffers(1, &r->grid_vbo_);
  glBindBuffer(GL_ARRAY_BUFFER, r->grid_vbo_);
  glBufferData(GL_ARRAY_BUFFER, static_cast<GLsizeiptr>(lines.size() * sizeof(glm::vec3)),
               lines.data(), GL_STATIC_DRAW);
  glEnableVertexAttribArray(0);
  glVertexAttribPointer(0, 3, GL_FLOAT, GL_FALSE, 0, nullptr);
  glBindVertexArray(0);
  return r;
}

SceneRenderer::~SceneRenderer() {
  glDeleteBuffers(1, &grid_vbo_);
  glDeleteVertexArrays(1, &grid_vao_);
}

void SceneRenderer::Draw(const OrbitCamera& camera, int width, int height, const BodyPose* body) {
  glViewport(0, 0, width, height);
  glClearColor(0.12f, 0.13f, 0.15f, 1);
  glClear(GL_COLOR_BUFFER_BIT | GL_DEPTH_BUFFER_BIT);
  glEnable(GL_DEPTH_TEST);
  const glm::mat4 vp = camera.Projection(float(width) / std::max(height, 1)) * camera.View();

  // Floor grid, centred under the camera's target.
  glUseProgram(flat_.id());
  glUniformMatrix4fv(flat_.Uniform("view_projection"), 1, GL_FALSE, glm::value_ptr(vp));
  const glm::mat4 grid = glm::translate(
      glm::mat4(1),
      glm::vec3(std::round(camera.target.x * 2) / 2, 0, std::round(camera.target.z * 2) / 2));
  glUniformMatrix4fv(flat_.Uniform("model"), 1, GL_FALSE, glm::value_ptr(grid));
  glUniform4f(flat_.Uniform("colour"), 0.35f, 0.37f, 0.4f, 1);
  glBindVertexArray(grid_vao_);
  glDrawArrays(GL_LINES, 0, grid_count_);
  if (!body) return;

  // Contact shadows: one disc per joint on the floor, darker when closer.
  glEnable(GL_BLEND);
  glBlendFunc(GL_SRC_ALPHA, GL_ONE_MINUS_SRC_ALPHA);
  glDepthMask(GL_FALSE);
  for (const glm::vec3& p : body->joints) {
    const float h = std::max(p.y, 0.0f);
    const float alpha = 0.45f * std::exp(-h / 0.15f);
    if (alpha < 0.02f) continue;
    const float radius = 0.07f + 0.2f * h;
    const glm::mat4 m =
        glm::scale(glm::translate(glm::mat4(1), {p.x, 0.002f, p.z}), glm::vec3(radius, 1, radius));
    glUniformMatrix4fv(flat_.Uniform("model"), 1, GL_FALSE, glm::value_ptr(m));
    glUniform4f(flat_.Uniform("colour"), 0, 0, 0, alpha);
    disc_->Draw();
  }
  glDepthMask(GL_TRUE);
  glDisable(GL_BLEND);

  glUseProgram(shaded_.id());
  glUniformMatrix4fv(shaded_.Uniform("view_projection"), 1, GL_FALSE, glm::value_ptr(vp));
  glUniform3fv(shaded_.Uniform("colour"), 1, glm::value_ptr(body->colour));
  auto draw = [&](const Mesh& mesh, const glm::mat4& m) {
    glUniformMatrix4fv(shaded_.Uniform("model"), 1, GL_FALSE, glm::value_ptr(m));
    const glm::mat3 n = glm::transpose(glm::inverse(glm::mat3(m)));
    glUniformMatrix3fv(shaded_.Uniform("normal_matrix"), 1, GL_FALSE, glm::value_ptr(n));
    mesh.Draw();
  };
  // A capsule per bone: a cylinder with a sphere of its radius at each end.
  const auto ball = [&](const glm::vec3& p, float r) {
    draw(*sphere_, glm::scale(glm::translate(glm::mat4(1), p), glm::vec3(r)));
  };
  for (size_t j = 0; j < body->joints.size(); ++j) {
    const glm::vec3& p = body->joints[j];
    const float radius = j < body->radii.size() ? body->radii[j] : 0.035f;
    ball(p, radius);
    const int parent = body->parents[j];
    if (parent < 0) continue;
    ball(body->joints[parent], radius);
    const glm::vec3 bone = p - body->joints[parent];
    const float length = glm::length(bone);
    if (length < 1e-4f) continue;
    const glm::quat turn = glm::rotation(glm::vec3(0, 1, 0), bone / length);
    const glm::mat4 m = glm::translate(glm::mat4(1), body->joints[parent]) * glm::mat4_cast(turn) *
                        glm::scale(glm::mat4(1), glm::vec3(radius, length, radius));
    draw(*cylinder_, m);
  }
}

}  // namespace posewatch
