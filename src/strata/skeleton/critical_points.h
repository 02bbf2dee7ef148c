#pragma once
// Step 1b of the paper (§3.1), first half: the critical points of the potential field (where the
// force vanishes) found by the cell sign test with subdivision and Newton refinement, and their
// classification by the eigenvalues of the field's Jacobian (algorithms.md §1.4, §1.5).
#include <array>
#include <vector>

#include "strata/skeleton/potential_field.h"

namespace strata {

enum class CriticalKind { sink, source, saddle };

struct CriticalPoint {
  Vec3 pos{};  ///< continuous index coordinates
  CriticalKind kind = CriticalKind::sink;
  std::array<double, 3> eigenvalues{};  ///< real parts, ascending
  std::array<bool, 3> real{};           ///< eigenvalue i is real (imaginary part negligible)
  std::array<Vec3, 3> eigenvectors{};   ///< unit; meaningful only where real[i]
};

struct CriticalOptions {
  int max_depth = 12;           ///< subdivision levels before Newton (cell size 2^-12 voxel)
  double jacobian_step = 0.15;  ///< central-difference step for classification (voxels)
};

/// All critical points inside the object, in a deterministic order (scan order of their cells).
std::vector<CriticalPoint> find_critical_points(const PotentialField& field,
                                                const CriticalOptions& opt = {});

/// Classifies a zero of the field at `pos`.
CriticalPoint classify_critical_point(const PotentialField& field, const Vec3& pos,
                                      double jacobian_step = 0.15);

}  // namespace strata
