#pragma once
// CPU twins of the ray caster's sampling (the GLSL in glsl/sampling.glsl and glsl/raycast.glsl),
// in float arithmetic like the shader: the test oracle for the first-hit <u,v,w> attachment and
// the seam-aware filter.  Conventions shared with the shader:
//   model space: the volume's box centred at 0, longest side 1 (model_extent());
//   texture coordinate tc = p / extent + 0.5; voxel i's centre at (i + 0.5) / N; clamp to edge.
#include <array>
#include <cstdint>
#include <vector>

#include "strata/render/settings.h"
#include "strata/render/uvw.h"
#include "strata/volume/grid.h"

namespace strata::render {

/// Box size in model units: dims * spacing over its largest component.
Vec3f model_extent(const Geometry& g);

struct CameraBasis {
  Vec3f eye, right, up, forward;
};
CameraBasis camera_basis(const Camera& c);

struct Ray {
  Vec3f origin, dir;
};
/// The ray through the centre of pixel (col, row), row 0 at the top of the image.
Ray camera_ray(const Camera& c, int width, int height, int col, int row);

/// The 32-bit integer hash of the shader's jitter and of the procedural textures.
std::uint32_t hash32(std::uint32_t x);

/// Deterministic start offset in [0, 1) of the ray through pixel (col, frag_row), frag_row
/// counted from the bottom as gl_FragCoord does (a 32-bit integer hash, exact in both).
float pixel_jitter(int col, int frag_row);

/// Trilinear, clamp-to-edge, like GL_LINEAR on the R32F volume texture.
float sample_volume(const Grid<float>& v, const Vec3f& tc);

struct UvwSample {
  bool valid = false;
  Vec3f uvw{0, 0, 0};
  /// Gradients of u, v and w in model units (the derivative of the filter's weights).
  std::array<Vec3f, 3> grad{};
  /// Trilinear weight (of 1) of the valid corners, and of those the filter used (valid and, when
  /// seam aware, on the reference side).  Below 1: the sample extrapolates from a subset of the
  /// corners, constant along the missing corners' direction (the evaluation reads this).
  float weight_valid = 0, weight_used = 0;
};

/// The uvw lookup of §7.1: the 8 corners with their trilinear weights; only valid corners, and
/// with `UvwFilter::seam_aware` only those on the reference corner's side of the seam (|du| and
/// |dv| < tau; the reference is the valid corner with the largest weight), normalised.  With
/// `unwrap`, a corner one period away (|du - 1| or |du + 1| < tau, the same for v) is used with
/// that period taken off: the two sides of a single seam path are u = 0 and u = 1 at the same v,
/// and the unwrapped corner continues the reference side's map linearly into the seam's cell
/// where dropping it would hold the map constant there, a one-voxel band of one texel's colour
/// (Fig. 7b); the result may then lie up to a voxel's uv step outside [0, 1].  Corners of other
/// jumps (the sides of a forked seam tree's walls) are still dropped.  Only for tau <= 0.5: above,
/// every jump would be within tau of a period.
UvwSample sample_uvw(const UvwVolume& uvw, const Vec3f& tc, UvwFilter filter, float tau,
                     bool unwrap = true);

/// The threshold of RenderSettings::hit_threshold (resolved when NaN).
float hit_threshold(const RenderSettings& s);

/// How far past the hit threshold's crossing a ray looks for the parametrized region (where the
/// uvw's valid weight reaches one half): 3 voxels of the uvw grid (its largest spacing), in
/// model units.  The band between a transfer function's threshold and the parametrized
/// isovalue is a voxel or two; beyond 3 the crossing is an object of its own without uvw.
float pick_reach(const Geometry& uvw_geom);

struct FirstHit {
  bool hit = false;
  Vec3f position{0, 0, 0};  ///< model space
  UvwSample uvw;
};

/// March the ray of pixel (col, row) with the shader's sample positions (jitter included) to the
/// first sample at or above the hit threshold, refined by bisection with the previous sample.
/// With a uvw volume, to the first such sample whose uvw's valid weight (UvwSample::weight_valid)
/// is at least one half, when one lies within pick_reach of the crossing (else the crossing).
FirstHit first_hit(const Grid<float>& volume, const UvwVolume* uvw, const RenderSettings& s,
                   int col, int row);

/// Per voxel of the volume's grid (`nv`), whether a valid voxel of the uvw grid (`nu`, over the
/// same box) lies within reach: among the uvw voxels with weight in the seam-aware lookup of a
/// sample in one of the volume voxel's 2 x 2 x 2 cells.  A sample at uvw index Y weighs the
/// voxels j with |Y - j| < 1; the cells around volume voxel i span its centre
/// X = (i + 0.5) nu / nv - 0.5 plus or minus one volume voxel, rho = nu / nv uvw voxels, so j runs
/// over [floor(X - rho), ceil(X + rho)] (on equal grids the 3 x 3 x 3 neighbourhood).  Separable:
/// one axis at a time, with prefix counts along it.  The renderer prunes displacement's
/// candidates with it (renderer.cpp, update_dilated).
std::vector<std::uint16_t> valid_within_reach(const std::vector<std::uint16_t>& valid,
                                              const Index3& nu, const Index3& nv);

}  // namespace strata::render
