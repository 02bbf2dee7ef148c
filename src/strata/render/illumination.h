#pragma once
// Volumetric illumination ([UBAT] Fig. 9; algorithms.md §6.3 A): a light volume at a fraction of
// the data's resolution, propagated plane by plane away from the light along the volume axis most
// aligned with it.  Channel a is Schott et al.'s directional occlusion: the mean transparency
// within a cone of half-angle theta around the light (a disk of radius step * tan(theta) gathered
// from the previous plane).  Channels rgb are Kniss et al.'s forward-scattered light: a narrower
// cone and a chromatic attenuation, so that light passing through reddish tissue turns red.
// Computed on the CPU with threads (see docs/render.md for the measurement behind that choice)
// and cached by LightVolumeCache: the ray caster only reads it, so a camera move costs nothing.
#include <array>
#include <cstdint>
#include <span>
#include <vector>

#include "strata/render/gl/context.h"
#include "strata/render/settings.h"
#include "strata/volume/grid.h"

namespace strata::render {

/// The transfer function applied to the volume and averaged onto the light volume's grid.
struct Extinction {
  Index3 dims{0, 0, 0};
  Vec3f voxel{1, 1, 1};       ///< light-volume voxel size per axis, model units
  float opacity_length = 1;   ///< the model length the transfer function's alpha refers to
  std::vector<float> alpha;   ///< mean alpha per voxel
  std::vector<Vec3f> colour;  ///< alpha-weighted mean colour (0 where alpha is 0)
};

/// The volume's intensities as the renderer stores them: 16-bit normalized, value = min + span q.
struct QuantizedVolume {
  std::span<const std::uint16_t> q;
  Index3 dims{0, 0, 0};
  Vec3f extent{1, 1, 1};  ///< model_extent() of the volume
  float value_min = 0, value_span = 1;
};

/// Light-volume dims for `resolution` (light voxels per data voxel, each axis at least 1).
Index3 light_volume_dims(const Index3& dims, float resolution);

/// Classifies every data voxel through the transfer function (the ray caster's 256-entry table,
/// linearly interpolated) and averages alpha and colour over the data voxels of each light voxel.
Extinction classify_for_light(const QuantizedVolume& v, const TransferFunction& tf,
                              float resolution);

/// Incoming light per light-volume voxel: rgb forward-scattered, a directional occlusion; both 1
/// where nothing lies between the voxel and the light.
struct LightVolume {
  Index3 dims{0, 0, 0};
  std::vector<std::array<float, 4>> rgba;
};

/// The geometry of the sweep (shared with the benchmark's compute-shader variant): planes
/// perpendicular to `axis`, each voxel's incoming light gathered from the previous plane around
/// `offset` (the step back along the light) over two disks, occlusion and scattering.
struct LightSweep {
  static constexpr int occ_ring = 8, sc_ring = 4;  ///< ring taps besides the centre
  int axis = 0, axis_b = 1, axis_c = 2;            ///< sweep axis, the planes' two axes
  bool descending = false;            ///< the light is on the + side: plane 0 is the last index
  float exponent = 1;                 ///< opacity correction for the step between planes
  std::array<float, 2> offset{0, 0};  ///< to the previous plane, plane voxels
  std::array<float, 2> occ_radius{0, 0}, sc_radius{0, 0};  ///< ring radii, plane voxels
  /// Ring tap j of `ring` at sweep step `step`, relative to the offset point.
  std::array<float, 2> tap(std::int64_t step, int j, int ring, bool occlusion) const;
};
LightSweep plan_sweep(const Extinction& e, const Illumination& il);

/// Propagates the light through `e` (direction towards the light in model space, cone angles and
/// chroma from `il`).  `threads` 0: hardware concurrency.  The result does not depend on it.
LightVolume propagate_light(const Extinction& e, const Illumination& il, int threads = 0);

/// The renderer's light volume on the GL side, recomputed only when the volume, the transfer
/// function or an illumination parameter that shapes it changes (not the camera, not the
/// shading weights).
class LightVolumeCache {
 public:
  /// Brings the 3D texture up to date; returns the milliseconds spent (0 when it was current).
  double update(const QuantizedVolume& v, const TransferFunction& tf, const Illumination& il);
  /// The volume changed: the next update recomputes.
  void invalidate() { valid_ = false; }
  /// How many times the light volume was computed (tests, benchmarks).
  int updates() const { return updates_; }
  /// Sets the shader's illumination uniforms and binds the light volume (ILLUMINATION programs).
  void bind(std::uint32_t program, const Illumination& il) const;

 private:
  gl::Texture texture_;
  Index3 dims_{0, 0, 0};
  Vec3f extent_{1, 1, 1};
  TransferFunction tf_;
  Illumination il_;
  bool valid_ = false;
  int updates_ = 0;
};

}  // namespace strata::render
