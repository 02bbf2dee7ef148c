#pragma once
// Synthetic phantoms with known answers: intensity volumes that stand in for CT scans.
//
// Each phantom is a set of nested layers whose boundaries are analytic signed distance functions
// (in voxel units).  The background is 0 and each layer adds 1000 with a one-voxel-wide linear
// ramp across its boundary, so the isovalue 500 selects the outer object, 1500 the second layer
// and 2500 the third, and the iso-surface at the midpoint is exactly the zero set of the layer's
// signed distance.  Layers are at least one voxel apart (for sizes >= 40), so the ramps do not
// overlap.  Noise is additive Gaussian: Box-Muller on two splitmix64 hashes of (seed, voxel index),
// so it is reproducible across platforms and independent of the (parallel) generation order.  What
// each phantom is for (figures of the paper):
//   sphere   - Fig. 7: the simplest genus-0 object; parametrization of a ball.
//   onion    - layers of interest: three concentric spheres, one isovalue per layer.
//   cylinder - Fig. 2: a capped cylinder (flat caps, sharp rims) with a thinner inner cylinder.
//   torus    - Fig. 13: a torus segment (round end caps) that closes into a real torus (genus 1,
//              rejected by the genus-0 pipeline) as torus_closure -> 1; an inner shorter segment.
//   hand     - Figs. 8/12: palm, five fingers, wrist stub, and an inner "bone" layer; a branching
//              genus-0 object whose curve skeleton has six leaves (both layers voxelise to genus 0
//              for sizes 40..256; the bones are thin below size 64).
//   tooth    - Fig. 12: crown and two roots with enamel / dentin / pulp layers.
// `facts` records the analytic answer (centres, radii, capsule endpoints, volumes, genus, the
// expected skeleton), all in voxel index coordinates (spacing 1, origin 0, identity direction).
#include <cstdint>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string_view>
#include <vector>

#include "strata/volume/grid.h"

namespace strata {

enum class PhantomKind { sphere, onion, cylinder, torus, hand, tooth };

std::optional<PhantomKind> parse_phantom_kind(std::string_view name);
std::string_view to_string(PhantomKind kind);
/// All kind names, in enum order.
std::vector<std::string_view> phantom_kinds();

struct PhantomOptions {
  int size = 64;  ///< voxels along each axis (the grid is size x size x size), in [8, 1024]
  double noise_sigma = 0.0;  ///< standard deviation of additive Gaussian noise, >= 0
  std::uint64_t seed = 1;    ///< noise seed; the noise of a voxel depends only on (seed, index)
  /// Torus: fraction of the full 360 degree ring that is present, in (0, 1]; 1 = closed torus.
  double torus_closure = 0.75;
};

struct Phantom {
  Grid<float> volume;
  nlohmann::json facts;
};

/// Number of nested layers of `kind` (1 for sphere, 3 for onion and tooth, 2 otherwise).
int phantom_layer_count(PhantomKind kind);

/// Builds the phantom.  Throws InputError("phantom", reason naming the option) on bad options.
/// Deterministic: identical options give identical bytes, whatever the number of threads.
Phantom make_phantom(PhantomKind kind, const PhantomOptions& opt);

/// Signed distance (voxel units) from index-space point `p` to the boundary of layer `layer`
/// (0 = outer): negative inside.  Exact Euclidean distance for spheres, cylinders, capsules, round
/// cones and torus segments (and their unions outside); a first-order approximation for
/// ellipsoids, whose zero set is still exact.  Throws InputError on bad options or layer.
double phantom_signed_distance(PhantomKind kind, const PhantomOptions& opt, int layer,
                               const Vec3& p);

/// A binary ball of radius r (lattice points within r of the centre voxel) in a (2r + 3)^3 grid,
/// for tests and benchmarks that need a plain genus-0 mask without intensities.
Mask centred_ball(int r);

/// The same distance with the layers built once, for evaluating many points:
/// `field(layer, p) == phantom_signed_distance(kind, opt, layer, p)`.
using PhantomDistance = std::function<double(int layer, const Vec3& p)>;
PhantomDistance phantom_distance_field(PhantomKind kind, const PhantomOptions& opt);

}  // namespace strata
