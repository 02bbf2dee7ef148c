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
#include <cstdint>
#include <vector>

#include "strata/util/progress.h"
#include "strata/volume/grid.h"

namespace strata {

struct FieldOptions {
  int order = 6;              ///< m, in [1, 10] (the paper uses 6 and 10)
  bool use_fft = true;        ///< false: the O(N_object * N_charges) direct sum (reference)
  std::size_t max_bytes = 0;  ///< refuse when the estimate exceeds this; 0 = memory available now
  /// Worker threads (FFTW and the direct sum); 0 = std::thread::hardware_concurrency().  The
  /// result is bitwise identical whatever the count.
  int threads = 0;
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

/// Bytes potential_field(mask, ...) will need, what it checks against FieldOptions::max_bytes:
/// the field of the object's padded bounding box and the result on the mask's grid.  0 for an
/// empty mask.  (`strata parametrize --downsample auto` picks the factor with it.)
std::size_t potential_field_need(const Mask& mask, bool use_fft);

/// Computes the field.  Throws InputError("potential field", ...) for m outside [1, 10], an empty
/// mask, or when the memory estimate exceeds the limit (the CLI exits 2 then).
PotentialField potential_field(const Mask& mask, const FieldOptions& opt = {},
                               const ProgressFn& progress = {});

/// The unnormalized force F at every voxel of the grid (charges from `charges`, nonzero = charge)
/// by FFT or by direct sum; exposed for the tests and benchmarks that compare the two.
/// Both throw InputError("potential field", ...) for m outside [1, 10].  The direct sum leaves
/// (0,0,0) where `where` is zero; each voxel's sum runs over the charges in scan order.
std::vector<Vec3> raw_force_fft(const Mask& charges, int order);
std::vector<Vec3> raw_force_direct(const Mask& charges, int order, const Mask* where = nullptr);
/// The same with an explicit thread count (0 = hardware concurrency); results do not depend on it.
std::vector<Vec3> raw_force_fft(const Mask& charges, int order, int threads);
std::vector<Vec3> raw_force_direct(const Mask& charges, int order, const Mask* where, int threads);

/// FFT size used for a linear convolution over n samples: the smallest even L >= max(2n - 1, 4)
/// whose prime factors are all in {2, 3, 5, 7}.
std::int64_t fft_size_for(std::int64_t n);

/// Divergence of the interpolated unit field at continuous index p by central differences with
/// step h (algorithms.md §1.7): sum_a (F_a(p + h e_a) - F_a(p - h e_a)) / (2h).  Sinks are < 0.
double divergence_at(const PotentialField& f, const Vec3& p, double h = 0.5);

/// Jacobian of the interpolated unit field at p, row-major: J[3a + b] = dF_a/dx_b, by central
/// differences with step h.
std::array<double, 9> jacobian_at(const PotentialField& f, const Vec3& p, double h = 0.5);

/// The charge voxels of `mask`: boundary voxels (6-neighbourhood) of the mask dilated by one
/// layer with the 6-neighbourhood.  The grid must leave two empty layers around the object
/// (potential_field pads internally; callers of raw_force_* pad themselves).
Mask charge_voxels(const Mask& mask);

}  // namespace strata
