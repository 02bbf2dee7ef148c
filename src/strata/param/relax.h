#pragma once
// The relaxation of step 4 (§3.3): the masses of the cut lattice settle at the equilibrium of
// their springs with some coordinates of some masses held fixed.
//
// Hooke springs (zero rest length, equal stiffness unless RelaxOptions::spring_weight gives each
// spring its own): the equilibrium is linear and decouples by
// coordinate (docs/algorithms.md §3.1).  For each coordinate c, with f the masses free in c and b
// those fixed in c, it solves the graph Laplacian system of the kept springs
//     L_ff x_f = -L_fb x_b.
// Every free mass then sits at the mean of its spring neighbours.
//
// Cubic springs (the paper's "cubical function", §3.2 of the notes): the pure law f = k l^3/l0^2
// is scale-free (l0 cancels out of the equilibrium), so this implements the MIXED law
//     force along a spring of length l:  f(l) = k (l + beta l^3 / l0^2)
//     energy:                            E(l) = k (l^2 / 2 + beta l^4 / (4 l0^2))
// with k = 1 and l0 the mean length (over all kept springs, lengths in all three coordinates) of
// the Hooke solution.  Long springs pull harder than Hooke's, so the stretch is spread more
// evenly.  The energy is convex, so the equilibrium is unique.  It is found by IRLS (lagged
// weights): start from the Hooke solution, then for each outer step set the weight of every
// spring to w = 1 + beta l^2 / l0^2 from the current positions (l over all coordinates, which
// couples them), solve the weighted Laplacian of each coordinate warm-started from the current
// positions, and blend x <- 0.3 x + 0.7 x_new.  The weights are at least 1, so no spring
// vanishes.  It stops after cubic_iterations outer steps, or earlier once the residual of the
// nonlinear equilibrium is below `tolerance`.
//
// Islands: a connected component of the kept springs in which no mass is fixed in coordinate c
// leaves coordinate c undetermined there (L_ff is singular).  Such components are found before
// solving and pinned: every mass of the component gets, in coordinate c, the mean of the
// component's initial values of c, and is treated as fixed in c from then on (also in the IRLS
// steps).  A free mass without any kept spring is an island of its own.
//
// Solvers: the default is flexible CG preconditioned by aggregation multigrid (multigrid.h:
// 2x2x2 block aggregates split where the cut or the fixed masses disconnect them, Galerkin
// coarse levels, symmetric Gauss-Seidel cycle with a K-cycle coarse correction): its iteration
// count hardly grows with the lattice, and at 128^3 it is many times faster than Eigen's CG
// (docs/benchmarks.md).  Its hierarchy is built once and reused by the next coordinate when
// that has the same fixed set (only the last one is kept, so coordinates with different fixed
// sets each build their own); an IRLS step with new weights updates its finest level and keeps
// its coarse levels.  PCG is Eigen's ConjugateGradient (Lower|Upper) with an IncompleteCholesky
// preconditioner (AMD ordering), falling back to a Jacobi (diagonal) preconditioner if the
// incomplete factorization fails, or with the Jacobi preconditioner by choice.  Gauss-Seidel is
// plain sweeps in mass order, the reference.  All stop at the same relative residual
// |b - A x| / |b| of each coordinate (b = -L_fb x_b; where b = 0 the solution is x_f = 0
// exactly), and each solve starts from the current values (a warm start in the IRLS steps).
// Everything is double precision.  Each linear solve is serial (the library is not built with
// OpenMP, so Eigen's CG runs on one thread too); coordinates that need different systems (in
// step 4: <u, v> on uniform springs, w on weighted ones with other fixed masses) are solved on
// threads of their own, up to `threads`.  Either way every solve reads only its own system, so the
// result is the same bit for bit whatever the thread count.
#include <array>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "strata/cut/spring_lattice.h"
#include "strata/util/progress.h"
#include "strata/volume/grid.h"

namespace strata {

enum class SpringLaw { hooke, cubic };
/// multigrid: flexible CG preconditioned by aggregation multigrid (multigrid.h), the default;
/// pcg: Eigen's CG with `preconditioner`; gauss_seidel: the plain reference only.
enum class RelaxSolver { multigrid, pcg, gauss_seidel };
enum class RelaxPreconditioner { incomplete_cholesky, jacobi };  ///< for pcg

struct RelaxOptions {
  SpringLaw law = SpringLaw::hooke;
  RelaxSolver solver = RelaxSolver::multigrid;
  /// For `pcg` only.  Jacobi by default: measured 3-7x faster than incomplete Cholesky on these
  /// lattices (about twice the iterations, but IC's factorization with AMD ordering dominates).
  RelaxPreconditioner preconditioner = RelaxPreconditioner::jacobi;
  double tolerance = 1e-8;     ///< relative residual |b - A x| / |b| (per coordinate)
  int max_iterations = 20000;  ///< per linear solve (CG iterations or Gauss-Seidel sweeps)
  double cubic_beta = 1.0;     ///< weight of the cubic term of the mixed law (>= 0)
  int cubic_iterations = 10;   ///< IRLS outer steps at most
  /// Threads for independent coordinate systems (0: all cores); the Gauss-Seidel reference and
  /// the IRLS steps stay on one.  Does not change the result.
  int threads = 0;
  /// Stiffness of each kept spring (lattice.springs order), all > 0; empty: all 1.  The cubic
  /// law multiplies its IRLS weights by it.
  std::vector<double> spring_weight;
  /// The coordinates spring_weight applies to (Hooke); the others use unit stiffness.  Lets one
  /// call relax (u, v) on uniform springs and w on weighted ones (step 4), sharing the islands and
  /// the neighbour lists.
  std::array<bool, 3> weighted_coordinates{true, true, true};
  /// A constant load per mass and coordinate (empty: none; Hooke only): the equilibrium solves
  /// L x = force on the free masses.  A spring that should stretch by J from mass a to mass b
  /// (x_b - x_a = J at rest: step 4's springs across the cut, J the seam's jump in u and v)
  /// is an ordinary spring of the lattice plus a load of -k J on a and +k J on b, k its
  /// stiffness in that coordinate.  An island (relax.h, above) is pinned at its mean, its loads
  /// left out.
  std::vector<Vec3> force;
};

struct RelaxResult {
  std::vector<Vec3> x;  ///< per mass
  /// CG iterations (multigrid: outer flexible-CG iterations, one cycle each; or Gauss-Seidel
  /// sweeps), summed over coordinates and IRLS steps.
  int iterations = 0;
  /// Worst over coordinates of |b - A x| / |b|; for cubic springs that of the nonlinear
  /// equilibrium at the final positions (weights from the final spring lengths).
  double relative_residual = 0;
  /// Free masses of the components that had no fixed mass in some coordinate (sorted).
  std::vector<std::int32_t> island_masses;
  /// Number of such components (a component counts once however many coordinates it misses).
  std::size_t islands = 0;
  double seconds = 0;
  /// The part of `seconds` spent in the linear solves (assembly, preconditioner or hierarchy
  /// set-up, iterations); the rest is common to all solvers (checks, islands, adjacency).
  double solve_seconds = 0;
};

/// value[m][c] is the fixed value of coordinate c of mass m where fixed[m][c]; elsewhere it is the
/// initial guess (a non-finite guess counts as 0).  Each coordinate is solved on the kept springs
/// of `lattice`.  Throws InputError when value or fixed does not have one entry per mass, a fixed
/// value is not finite, a spring index is out of range, or an option is out of range.
/// Reports progress("relax", fraction).
RelaxResult relax(const SpringLattice& lattice, const std::vector<Vec3>& value,
                  const std::vector<std::array<bool, 3>>& fixed, const RelaxOptions& opt = {},
                  const ProgressFn& progress = {});

}  // namespace strata
