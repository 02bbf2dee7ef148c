#include "strata/render/entry_pass.h"

#include <glad/gl.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <stdexcept>
#include <string>

#include "strata/render/shader_source.h"

namespace strata::render {

std::vector<float> brick_boundary_faces(const std::vector<std::uint8_t>& occupancy,
                                        const std::array<int, 3>& count, int brick_size,
                                        const Index3& dims, const Vec3f& extent) {
  auto occupied = [&](int x, int y, int z) {
    if (x < 0 || y < 0 || z < 0 || x >= count[0] || y >= count[1] || z >= count[2]) return false;
    return occupancy[std::size_t(x + count[0] * (y + count[1] * z))] != 0;
  };
  // Model-space coordinate of voxel-lattice plane `k * brick_size` on axis a (clamped to the box).
  auto plane = [&](int a, int k) {
    const double voxel = std::min<double>(double(k) * brick_size, double(dims[std::size_t(a)]));
    return float((voxel / double(dims[std::size_t(a)]) - 0.5) * extent[std::size_t(a)]);
  };
  std::vector<float> tri;
  for (int z = 0; z < count[2]; ++z)
    for (int y = 0; y < count[1]; ++y)
      for (int x = 0; x < count[0]; ++x) {
        if (!occupied(x, y, z)) continue;
        const int b[3] = {x, y, z};
        for (int a = 0; a < 3; ++a)
          for (int side = 0; side < 2; ++side) {
            int nb[3] = {x, y, z};
            nb[a] += side ? 1 : -1;
            if (occupied(nb[0], nb[1], nb[2])) continue;
            // The face's plane on axis a, its extent on the two other axes.
            const int a1 = (a + 1) % 3, a2 = (a + 2) % 3;
            const float fa = plane(a, b[a] + side);
            const float lo1 = plane(a1, b[a1]), hi1 = plane(a1, b[a1] + 1);
            const float lo2 = plane(a2, b[a2]), hi2 = plane(a2, b[a2] + 1);
            const float corner[4][2] = {{lo1, lo2}, {hi1, lo2}, {hi1, hi2}, {lo1, hi2}};
            for (int k : {0, 1, 2, 0, 2, 3}) {
              float p[3];
              p[a] = fa;
              p[a1] = corner[k][0];
              p[a2] = corner[k][1];
              tri.insert(tri.end(), p, p + 3);
            }
          }
      }
  return tri;
}

bool eye_near_volume(const Vec3f& eye, const Vec3f& extent, int brick_size, const Index3& dims) {
  const double longest = double(std::max({dims[0], dims[1], dims[2]}));
  const double margin = 2.0 * brick_size / longest + 1e-2;
  for (std::size_t a = 0; a < 3; ++a)
    if (std::abs(eye[a]) > 0.5 * extent[a] + margin) return false;
  return true;
}

EntryPass::EntryPass() {
  program_ =
      gl::link_program("entry pass", "#version 450 core\n" + std::string(glsl_snippet("entry_vs")),
                       "#version 450 core\n" + std::string(glsl_snippet("entry_fs")));
  GLuint id = 0;
  glCreateVertexArrays(1, &id);
  vao_ = gl::VertexArray(id);
  glCreateBuffers(1, &id);
  vbo_ = gl::Buffer(id);
  glVertexArrayVertexBuffer(vao_.id(), 0, vbo_.id(), 0, GLsizei(3 * sizeof(float)));
  glEnableVertexArrayAttrib(vao_.id(), 0);
  glVertexArrayAttribFormat(vao_.id(), 0, 3, GL_FLOAT, GL_FALSE, 0);
  glVertexArrayAttribBinding(vao_.id(), 0, 0);
  gl::check("entry pass setup");
}

void EntryPass::set_faces(const std::vector<float>& triangles) {
  vertices_ = triangles.size() / 3;
  // glNamedBufferData (not Storage): the buffer is resized whenever the occupancy changes.
  glNamedBufferData(vbo_.id(),
                    GLsizeiptr(std::max<std::size_t>(1, triangles.size()) * sizeof(float)),
                    triangles.empty() ? nullptr : triangles.data(), GL_STATIC_DRAW);
  gl::check("entry pass faces");
}

void EntryPass::render(const Camera& camera, const CameraBasis& cam, int width, int height) {
  if (!fbo_ || width != width_ || height != height_) {
    t_ = gl::make_texture(GL_TEXTURE_2D);
    glTextureStorage2D(t_.id(), 1, GL_R32F, width, height);
    glTextureParameteri(t_.id(), GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTextureParameteri(t_.id(), GL_TEXTURE_MAG_FILTER, GL_NEAREST);
    depth_ = gl::make_texture(GL_TEXTURE_2D);
    glTextureStorage2D(depth_.id(), 1, GL_DEPTH_COMPONENT32F, width, height);
    GLuint id = 0;
    glCreateFramebuffers(1, &id);
    fbo_ = gl::Framebuffer(id);
    glNamedFramebufferTexture(id, GL_COLOR_ATTACHMENT0, t_.id(), 0);
    glNamedFramebufferTexture(id, GL_DEPTH_ATTACHMENT, depth_.id(), 0);
    if (glCheckNamedFramebufferStatus(id, GL_FRAMEBUFFER) != GL_FRAMEBUFFER_COMPLETE)
      throw std::runtime_error("entry pass framebuffer incomplete");
    width_ = width;
    height_ = height;
  }
  // View: rows right, up, -forward; the projection the ray caster's rays imply.
  const Vec3f &e = cam.eye, &r = cam.right, &u = cam.up, &f = cam.forward;
  auto dot = [](const Vec3f& a, const Vec3f& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; };
  const float view[4][4] = {{r[0], r[1], r[2], -dot(r, e)},
                            {u[0], u[1], u[2], -dot(u, e)},
                            {-f[0], -f[1], -f[2], dot(f, e)},
                            {0, 0, 0, 1}};
  const float aspect = float(width) / float(height);
  const float far_plane = camera.distance + 2.0f;
  float proj[4][4] = {};
  if (camera.ortho) {
    const float half = 0.5f * camera.ortho_height, near_plane = 0.0f;
    proj[0][0] = 1.0f / (half * aspect);
    proj[1][1] = 1.0f / half;
    proj[2][2] = -2.0f / (far_plane - near_plane);
    proj[2][3] = -(far_plane + near_plane) / (far_plane - near_plane);
    proj[3][3] = 1;
  } else {
    const float F = 1.0f / std::tan(0.5f * camera.fov_deg * float(std::numbers::pi / 180));
    const float near_plane = 1e-3f;
    proj[0][0] = F / aspect;
    proj[1][1] = F;
    proj[2][2] = (far_plane + near_plane) / (near_plane - far_plane);
    proj[2][3] = 2.0f * far_plane * near_plane / (near_plane - far_plane);
    proj[3][2] = -1;
  }
  float vp[16];  // row-major, uploaded transposed
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      float s = 0;
      for (int k = 0; k < 4; ++k) s += proj[i][k] * view[k][j];
      vp[4 * i + j] = s;
    }
  glBindFramebuffer(GL_FRAMEBUFFER, fbo_.id());
  glViewport(0, 0, width, height);
  const float none[4] = {1e30f, 0, 0, 0};
  glClearNamedFramebufferfv(fbo_.id(), GL_COLOR, 0, none);
  const float far_depth = 1.0f;
  glClearNamedFramebufferfv(fbo_.id(), GL_DEPTH, 0, &far_depth);
  glEnable(GL_DEPTH_TEST);
  glDepthFunc(GL_LESS);
  glUseProgram(program_.id());
  glUniformMatrix4fv(glGetUniformLocation(program_.id(), "u_view_projection"), 1, GL_TRUE, vp);
  glUniform3fv(glGetUniformLocation(program_.id(), "u_eye"), 1, e.data());
  glUniform3fv(glGetUniformLocation(program_.id(), "u_forward"), 1, f.data());
  glUniform1i(glGetUniformLocation(program_.id(), "u_ortho"), camera.ortho ? 1 : 0);
  glBindVertexArray(vao_.id());
  if (vertices_ > 0) glDrawArrays(GL_TRIANGLES, 0, GLsizei(vertices_));
  glDisable(GL_DEPTH_TEST);
  gl::check("entry pass");
}

}  // namespace strata::render
