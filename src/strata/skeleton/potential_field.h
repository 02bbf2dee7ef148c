#pragma once
// Step 1a of the paper (§3.1): Cornea et al.'s repulsive potential field of order m.
//
// Unit charges sit on the boundary voxels of the outer mask after a one-layer 6-neighbourhood
// expansion (as pfSkel does: the charges lie just outside the object).  The force at an object
// voxel p is  F(p) = sum_q (p - q) / |p - q|^(m+1)  over the charges q; it is computed as three
// zero-padded linear convolutions by FFT (double precision: single precision fails for m = 10,
// algorithms.md §1.3), or by the direct sum that serves as the reference.  The stored field is
// normalized to unit length at object voxels and zero elsewhere (algorithms.md §1.2): its zeros
// are those of F, and divergence and Jacobians are taken of the unit field, as in pfSkel.
#include <array>
#include <cstddef>
#include <vector>

#include "strata/util/progress.h"
#include "strata/volume/grid.h"

namespace strata {

struct FieldOptions {
  int order = 6;              ///< m, in [1, 10] (the paper uses 6 and 10)
  bool use_fft = true;        ///< false: the O(N_object * N_charges) direct sum (reference)
  std::size_t max_bytes = 0;  ///< refuse when the estimate exceeds this; 0 = memory available now
};

/// The unit force field on the mask's grid.
struct PotentialField {
  Geometry geom;                     ///< the mask's geometry (index space is what matters)
  std::vector<Vec3> force;           ///< unit vectors at object voxels, (0,0,0) elsewhere
  std::vector<std::uint8_t> inside;  ///< 1 at object voxels (the original, unexpanded mask)
  int order = 6;
  std::size_t charges = 0;  ///< number of charges used

  /// Trilinear interpolation of `force` at continuous index p (zero outside the grid).
  Vec3 at(const Vec3& p) const;
  bool inside_at(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return geom.contains(i, j, k) && inside[geom.linear(i, j, k)] != 0;
  }
};

/// Bytes the field computation will need for `dims` (FFT buffers included).
std::size_t potential_field_bytes(const Index3& dims, bool use_fft);

/// Computes the field.  Throws InputError("potential field", ...) for m outside [1, 10], an empty
/// mask, or when the memory estimate exceeds the limit (the CLI exits 2 then).
PotentialField potential_field(const Mask& mask, const FieldOptions& opt = {},
                               const ProgressFn& progress = {});

/// The unnormalized force F at every voxel of the grid (charges from `charges`, nonzero = charge)
/// by FFT or by direct sum; exposed for the tests and benchmarks that compare the two.
std::vector<Vec3> raw_force_fft(const Mask& charges, int order);
std::vector<Vec3> raw_force_direct(const Mask& charges, int order, const Mask* where = nullptr);

/// The charge voxels of `mask`: boundary voxels (6-neighbourhood) of the mask dilated by one
/// layer with the 6-neighbourhood.  The grid must leave two empty layers around the object
/// (potential_field pads internally; callers of raw_force_* pad themselves).
Mask charge_voxels(const Mask& mask);

}  // namespace strata
