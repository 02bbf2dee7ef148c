#pragma once
// Aggregation algebraic multigrid for the graph-Laplacian systems of step 4 (relax.h):
// symmetric M-matrices L_ff (weighted Laplacian of the kept springs plus the non-negative
// diagonal of the springs to fixed masses) whose unknowns sit on lattice points.
//
// Coarsening: the unknowns of one 2x2x2 block of lattice points are split into the connected
// components of the matrix graph inside the block, and each component is one aggregate (one
// coarse unknown at the block's point, so the next level aggregates 2x2x2 blocks of blocks).
// An aggregate never straddles a cut: unknowns on the two sides of a cut sheet are connected
// inside a block only where the sheet ends there, as they are on the fine lattice.  The
// prolongation is piecewise constant (plain aggregation), the coarse matrix its Galerkin product
// P^T A P, which is again a Laplacian plus a non-negative diagonal, and of 18-point stencil.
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
#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

namespace strata {

/// A symmetric sparse matrix in compressed rows, columns increasing in each row, diagonal stored.
struct CsrMatrix {
  std::vector<std::size_t> start{0};  ///< per row, into col/val; rows + 1 entries
  std::vector<std::int32_t> col;
  std::vector<double> val;
  std::size_t rows() const { return start.size() - 1; }
};

using LatticePoint = std::array<std::int32_t, 3>;

struct MultigridStats {
  int iterations = 0;   ///< outer flexible-CG iterations
  double residual = 0;  ///< |b - A x| / |b| at the end (|b - A x| where b = 0)
};

class AggregationMultigrid {
 public:
  /// `point[i]`: the (non-negative) lattice point of unknown i.  A must be an M-matrix that is
  /// positive definite (every component of its graph has a positive row-sum excess).
  AggregationMultigrid(CsrMatrix A, std::vector<LatticePoint> point);
  ~AggregationMultigrid();
  AggregationMultigrid(AggregationMultigrid&&) noexcept;
  AggregationMultigrid& operator=(AggregationMultigrid&&) noexcept;

  /// Solves A x = b from the guess in x.  Stops at the tolerance or after max_iterations.
  MultigridStats solve(const std::vector<double>& b, std::vector<double>& x, double tolerance,
                       int max_iterations);

  std::size_t levels() const;  ///< including the coarsest (direct) level
  std::size_t unknowns(std::size_t level) const;
  /// Sum over the levels of the stored entries, relative to the finest level's.
  double operator_complexity() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace strata
