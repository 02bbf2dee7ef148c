#pragma once
// Aggregation algebraic multigrid for the graph-Laplacian systems of step 4 (relax.h):
// L_ff x_f = -L_fb x_b on a spring lattice, the springs weighted (IRLS) or not (Hooke).
//
// Finest level: the lattice itself, read in place from its adjacency (no copy of the largest
// matrix is assembled).  Vectors live on all masses; the fixed ones are rows with a zero inverse
// diagonal, so every correction is zero there and the fixed values only enter the residual.
//
// Coarsening: the free unknowns of one 2x2x2 block of lattice points are split into the
// connected components of the matrix graph inside the block, and each component is one
// aggregate (one coarse unknown at the block's point, so the next level aggregates 2x2x2 blocks
// of blocks).  An aggregate never straddles a cut: unknowns on the two sides of a cut sheet are
// connected inside a block only where the sheet ends there, as they are on the fine lattice.  The
// prolongation is piecewise constant (plain aggregation), the coarse matrix its Galerkin product
// P^T A P, which is again a Laplacian plus a non-negative diagonal, of 18-point stencil (its
// off-diagonal values stored in single precision: integers for Hooke springs, and only a
// preconditioner in any case).
//
// Cycle: one forward Gauss-Seidel sweep from zero (fused with the restriction of its residual,
// reading only the lower triangle), the coarse correction, one backward Gauss-Seidel sweep: a
// symmetric cycle.  Plain aggregation needs its coarse problem solved well, so the coarse
// correction is a K-cycle (Notay and Vassilevski 2008): two steps of flexible CG on the coarse
// level, preconditioned by that level's cycle; the coarsest level is solved by sparse Cholesky.
// The outer solver is flexible CG (the K-cycle is not a fixed linear operator), stopping at
// |b - A x| <= tolerance |b|, checked on the true residual.
//
// Serial and in fixed order throughout: the result is the same bit for bit on every run.
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "strata/volume/grid.h"

namespace strata {

/// The finest level: the kept springs of a lattice as adjacency lists.  The multigrid keeps
/// pointers to these arrays, so they must outlive it and keep their values while it is used.
struct LatticeLaplacian {
  const std::vector<std::size_t>* start = nullptr;    ///< per mass, into nbr; masses + 1
  const std::vector<std::int32_t>* nbr = nullptr;     ///< neighbour masses, increasing per mass
  const std::vector<std::int32_t>* spring = nullptr;  ///< the spring of each neighbour entry
  const std::vector<double>* weight = nullptr;        ///< per spring; empty: every weight is 1
  const std::vector<std::uint8_t>* fixed = nullptr;   ///< per mass: 1 where its value is held
  const std::vector<Index3>* point = nullptr;         ///< per mass: its voxel (non-negative)
};

struct MultigridStats {
  int iterations = 0;   ///< outer flexible-CG iterations, one cycle each
  double residual = 0;  ///< the true |b - A x| / |b| at the end (0 where b = 0)
};

class AggregationMultigrid {
 public:
  /// Every component of free masses must reach a fixed mass (L_ff positive definite).
  explicit AggregationMultigrid(const LatticeLaplacian& lattice);
  ~AggregationMultigrid();
  AggregationMultigrid(AggregationMultigrid&&) noexcept;
  AggregationMultigrid& operator=(AggregationMultigrid&&) noexcept;

  /// x: per mass, the fixed values and the guess of the free ones.  Makes every free mass the
  /// weighted mean of its neighbours (L_ff x_f = -L_fb x_b), changing only the free values, and
  /// stops once the force |L_ff x_f + L_fb x_b| is at most tolerance |L_fb x_b| or after
  /// max_iterations.  Where L_fb x_b = 0 the free values are set to 0 (the solution).  With
  /// `force` (per mass), L_ff x_f = f - L_fb x_b: a constant load on each free mass (relax.h).
  MultigridStats solve(std::vector<double>& x, double tolerance, int max_iterations,
                       const std::vector<double>* force = nullptr);

  /// The weights changed (in place) by a moderate factor: the finest level takes them up, the
  /// coarse levels stay those of the old weights.  A worse preconditioner, but a valid one (the
  /// solve converges to the new system), for much less than a new hierarchy.  A hierarchy of
  /// unit weights, or one that is only a direct solve, is rebuilt instead.
  void reweigh();

  std::size_t levels() const;  ///< including the coarsest (direct) level
  std::size_t unknowns(std::size_t level) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace strata
