#pragma once
// Empty-space skipping by proxy geometry (Krüger and Westermann 2003): before the ray caster
// runs, the faces between visible and invisible bricks of the min-max grid are rasterized with a
// depth test, giving each pixel the ray parameter where its ray first enters a brick that the
// transfer function makes visible.  The ray caster starts there, on its own sample lattice (a
// step earlier, for rounding), so the image is the same as without it: the samples it leaves
// out lie in invisible bricks, which the in-loop skipping would have stepped over one brick at a
// time.  On llvmpipe, where SIMD lanes run in lockstep, those brick steps were most of the cost
// of a frame with much empty space around the object.
#include <array>
#include <cstdint>
#include <vector>

#include "strata/render/cpu_sampler.h"
#include "strata/render/gl/context.h"
#include "strata/render/settings.h"

namespace strata::render {

/// Triangles (3 model-space points each, flattened) of the faces of occupied bricks that border
/// an unoccupied brick or the grid's edge.  `occupancy` is x-fastest over `count` bricks of
/// `brick_size` voxels; the volume has `dims` voxels and the model-space `extent`.
std::vector<float> brick_boundary_faces(const std::vector<std::uint8_t>& occupancy,
                                        const std::array<int, 3>& count, int brick_size,
                                        const Index3& dims, const Vec3f& extent);

/// True when the eye is close enough to the volume that faces could be clipped by the near plane
/// or lie behind it (the entry pass is then not used).
bool eye_near_volume(const Vec3f& eye, const Vec3f& extent, int brick_size, const Index3& dims);

class EntryPass {
 public:
  EntryPass();
  /// New occupancy: rebuilds the face mesh.
  void set_faces(const std::vector<float>& triangles);
  /// Renders the entry parameters for this camera into a width x height R32F texture (1e30
  /// where the ray meets no visible brick).  Leaves the program, framebuffer and VAO bindings
  /// changed.
  void render(const Camera& camera, const CameraBasis& basis, int width, int height);
  std::uint32_t texture() const { return t_.id(); }

 private:
  gl::Program program_;
  gl::VertexArray vao_;
  gl::Buffer vbo_;
  gl::Framebuffer fbo_;
  gl::Texture t_, depth_;
  int width_ = 0, height_ = 0;
  std::size_t vertices_ = 0;
};

}  // namespace strata::render
