// Step 4 relaxation benchmarks, measured side by side in one run: the multigrid-preconditioned
// flexible CG (the default) against Eigen's CG (diagonal preconditioner) and the plain Gauss-Seidel
// reference on a 128^3 ball with a planar cut; then, on smaller uncut balls, all the solvers with a
// full Gauss-Seidel run; then Hooke against the mixed cubic law (IRLS).  Prints markdown tables.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "bench_util.h"
#include "strata/cut/spring_lattice.h"
#include "strata/param/relax.h"
#include "strata/util/memory.h"
#include "strata/volume/phantom.h"

using namespace strata;

namespace {

Mask sphere(int r) { return centred_ball(r); }

bool on_surface(const Mask& mask, const Index3& v) {
  for (const Index3& d : spring_offsets())
    for (std::int64_t s : {-1, 1})
      if (!mask.at_or(v[0] + s * d[0], v[1] + s * d[1], v[2] + s * d[2], 0)) return true;
  return false;
}

struct Problem {
  SpringLattice lattice;
  std::vector<Vec3> value;
  std::vector<std::array<bool, 3>> fixed;
};

/// A ball of radius r centred in an n^3 grid, cut by a half sheet: the plane x = centre + 1/2
/// (between voxel centres), above z = centre, so the upper half of the ball is split in two and
/// the sheet's lower edge runs through the middle.
struct CutBall {
  Mask mask;
  CutGeometry cut;
};

CutBall half_cut_ball(int n, int r) {
  Geometry g;
  g.dims = {n, n, n};
  CutBall b{Mask(g), {}};
  const int c = n / 2;
  for (int k = 0; k < n; ++k)
    for (int j = 0; j < n; ++j)
      for (int i = 0; i < n; ++i)
        b.mask(i, j, k) = (i - c) * (i - c) + (j - c) * (j - c) + (k - c) * (k - c) <= r * r;
  b.cut.geom = g;
  const double x = c + 0.5, lo = -1, hi = n + 1;
  b.cut.vertices = {{x, lo, c + 0.5}, {x, hi, c + 0.5}, {x, hi, hi}, {x, lo, hi}};
  b.cut.triangles = {{0, 1, 2}, {0, 2, 3}};
  return b;
}

/// Random surface values in coordinate 0 (coordinates 1, 2 fixed everywhere), interior guess 0;
/// or, `stretched`, all coordinates fixed on the surface to a non-linear map of the position.
Problem fixed_surface(const Mask& mask, SpringLattice lattice, int r, bool stretched) {
  Problem p{std::move(lattice), {}, {}};
  const std::size_t n = p.lattice.masses.size();
  p.value.assign(n, {0, 0, 0});
  p.fixed.assign(n, {false, !stretched, !stretched});
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  for (std::size_t m = 0; m < n; ++m) {
    if (!on_surface(mask, p.lattice.masses[m])) continue;
    const Index3& v = p.lattice.masses[m];
    const auto c = [&](std::size_t a) {
      return static_cast<double>(2 * v[a] - mask.geom.dims[a] + 1) / (2.0 * r);
    };
    const double x = c(0), y = c(1), z = c(2);
    p.value[m] = stretched ? Vec3{x + 0.8 * x * x, y, z * (1 + 0.5 * x)} : Vec3{uni(rng), 0, 0};
    p.fixed[m] = {true, true, true};
  }
  return p;
}

Problem ball(int r, bool stretched) {
  const Mask mask = sphere(r);
  CutGeometry none;
  none.geom = mask.geom;
  return fixed_surface(mask, cut_lattice(mask, none), r, stretched);
}

RelaxResult timed(const Problem& p, const RelaxOptions& opt, int reps) {
  RelaxResult best;
  for (int i = 0; i < reps; ++i) {
    RelaxResult r = relax(p.lattice, p.value, p.fixed, opt);
    if (i == 0 || r.seconds < best.seconds) best = std::move(r);
  }
  return best;
}

RelaxOptions with(RelaxSolver solver, RelaxPreconditioner preconditioner) {
  RelaxOptions opt;
  opt.solver = solver;
  opt.preconditioner = preconditioner;
  return opt;
}

double max_diff0(const RelaxResult& a, const RelaxResult& b) {
  double d = 0;
  for (std::size_t m = 0; m < a.x.size(); ++m) d = std::max(d, std::abs(a.x[m][0] - b.x[m][0]));
  return d;
}

/// The headline: 128^3 ball with a half-sheet cut, to 1e-8.  Gauss-Seidel to 1e-8 would take
/// minutes here, so it runs a capped number of sweeps and is extrapolated with the convergence
/// rate of its last half (the rate only slows down as the smooth error takes over, so the
/// estimate is a lower bound on its time).
void headline() {
  constexpr int kN = 128, kR = 60, kSweeps = 800;
  const CutBall cb = half_cut_ball(kN, kR);
  SpringLattice lattice = cut_lattice(cb.mask, cb.cut);
  const std::size_t cut = lattice.springs_cut, kept = lattice.springs.size();
  const Problem p = fixed_surface(cb.mask, std::move(lattice), kR, false);
  std::printf("## Relaxation (step 4) at 128^3: multigrid-PCG vs Eigen CG vs Gauss-Seidel\n\n");
  std::printf(
      "Ball of radius %d in a %d^3 grid, %zu masses, %zu springs kept, %zu cut by a planar half "
      "sheet;\nrandom surface values in one coordinate, interior guess 0, tolerance 1e-8 "
      "(relative residual).\nMultigrid best of 3, Eigen CG one run; Gauss-Seidel: %d sweeps "
      "measured, the rest extrapolated.\nrelax() s is the whole call; solve s leaves out what "
      "all solvers share (checks, islands, adjacency).\n\n",
      kR, kN, p.lattice.masses.size(), kept, cut, kSweeps);
  const RelaxResult mg = timed(p, {}, 3);
  const RelaxResult cg = timed(p, with(RelaxSolver::pcg, RelaxPreconditioner::jacobi), 1);
  RelaxOptions opt = with(RelaxSolver::gauss_seidel, RelaxPreconditioner::jacobi);
  opt.max_iterations = kSweeps / 2;
  const RelaxResult gs_half = relax(p.lattice, p.value, p.fixed, opt);
  opt.max_iterations = kSweeps;
  const RelaxResult gs = relax(p.lattice, p.value, p.fixed, opt);
  const double rate = std::pow(gs.relative_residual / gs_half.relative_residual, 2.0 / kSweeps);
  const double sweeps = kSweeps + std::log(1e-8 / gs.relative_residual) / std::log(rate);
  const double gs_solve = gs.solve_seconds / kSweeps * sweeps;
  std::printf(
      "| solver | relax() s | of which solve s | iterations | relative residual | relax() time / "
      "multigrid | solve time / multigrid |\n");
  std::printf("|---|---|---|---|---|---|---|\n");
  std::printf("| multigrid-PCG (aggregation, K-cycle) | %.3f | %.3f | %d | %.1e | 1.0 | 1.0 |\n",
              mg.seconds, mg.solve_seconds, mg.iterations, mg.relative_residual);
  std::printf("| Eigen CG, diagonal preconditioner | %.3f | %.3f | %d | %.1e | %.1f | %.1f |\n",
              cg.seconds, cg.solve_seconds, cg.iterations, cg.relative_residual,
              cg.seconds / mg.seconds, cg.solve_seconds / mg.solve_seconds);
  const double common = gs.seconds - gs.solve_seconds;
  std::printf(
      "| Gauss-Seidel, estimated (%d sweeps in %.2f s reach %.1e; rate %.5f per sweep) | %.0f "
      "| %.0f | %.0f | 1e-8 (est.) | %.0f | %.0f |\n\n",
      kSweeps, gs.solve_seconds, gs.relative_residual, rate, gs_solve + common, gs_solve, sweeps,
      (gs_solve + common) / mg.seconds, gs_solve / mg.solve_seconds);
  std::printf("max abs(x_multigrid - x_cg) = %.1e\n\n", max_diff0(mg, cg));
  std::fflush(stdout);
}

/// Smaller uncut balls, where Gauss-Seidel runs to the end.
void small_balls() {
  std::printf(
      "## Relaxation (step 4), uncut balls: all solvers, Gauss-Seidel measured in full\n\n");
  std::printf("Ball of radius r, uncut 18-neighbourhood lattice, random surface values in one\n");
  std::printf(
      "coordinate, interior guess 0, tolerance 1e-8 (relative residual); best of 3, one run of "
      "GS.\n\n");
  std::printf(
      "| r | masses | MG s | iter | PCG-IC s | iter | PCG-Jacobi s | iter | GS s | sweeps | "
      "GS/MG | PCG-Jacobi/MG | max abs(x_mg - x_gs) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (int r : {12, 20, 32}) {
    const Problem p = ball(r, false);
    const RelaxResult mg = timed(p, {}, 3);
    const RelaxResult ic =
        timed(p, with(RelaxSolver::pcg, RelaxPreconditioner::incomplete_cholesky), 3);
    const RelaxResult jac = timed(p, with(RelaxSolver::pcg, RelaxPreconditioner::jacobi), 3);
    const RelaxResult gs =
        timed(p, with(RelaxSolver::gauss_seidel, RelaxPreconditioner::jacobi), 1);
    std::printf(
        "| %d | %zu | %.3f | %d | %.3f | %d | %.3f | %d | %.3f | %d | %.1f | %.1f | %.1e |\n", r,
        p.lattice.masses.size(), mg.seconds, mg.iterations, ic.seconds, ic.iterations, jac.seconds,
        jac.iterations, gs.seconds, gs.iterations, gs.seconds / mg.seconds,
        jac.seconds / mg.seconds, max_diff0(mg, gs));
    std::fflush(stdout);
  }
}

/// Hooke against the mixed cubic law, all three coordinates (the IRLS path).
void cubic() {
  std::printf("\n## Hooke vs mixed cubic (IRLS, beta 1, eta 0.7), r = 20\n\n");
  std::printf(
      "All three coordinates fixed on the surface to (x + 0.8 x^2, y, z (1 + x/2)) (x, y, z\n");
  std::printf(
      "relative to the radius); the cubic run stops at 10 IRLS steps or residual 1e-8.\n\n");
  std::printf("| law | solver | time s | iterations | residual | cubic/Hooke time |\n");
  std::printf("|---|---|---|---|---|---|\n");
  const Problem p = ball(20, true);
  struct Choice {
    const char* name;
    RelaxSolver solver;
    RelaxPreconditioner preconditioner;
  };
  for (const Choice& ch :
       {Choice{"multigrid", RelaxSolver::multigrid, RelaxPreconditioner::jacobi},
        Choice{"PCG-IC", RelaxSolver::pcg, RelaxPreconditioner::incomplete_cholesky},
        Choice{"PCG-Jacobi", RelaxSolver::pcg, RelaxPreconditioner::jacobi}}) {
    RelaxOptions opt = with(ch.solver, ch.preconditioner);
    const RelaxResult hooke = timed(p, opt, 3);
    opt.law = SpringLaw::cubic;
    const RelaxResult cub = timed(p, opt, 3);
    std::printf("| Hooke | %s | %.3f | %d | %.1e | 1.0 |\n", ch.name, hooke.seconds,
                hooke.iterations, hooke.relative_residual);
    std::printf("| cubic | %s | %.3f | %d | %.1e | %.1f |\n", ch.name, cub.seconds, cub.iterations,
                cub.relative_residual, cub.seconds / hooke.seconds);
  }
}

}  // namespace

constexpr const char* kUsage = R"(usage: strata_bench_relax
Step 4's solvers (multigrid-preconditioned CG, Eigen's CG, Gauss-Seidel) on a 128^3 ball with
a cut and smaller uncut balls, then Hooke against the mixed cubic law (about a minute). See docs/benchmarks.md.)";

int main(int argc, char** argv) {
  if (const int rc = strata::bench::start(argc, argv, kUsage); rc >= 0) return rc;
  strata::keep_freed_memory();  // util/memory.h: no fresh page faults for reused arrays
  headline();
  small_balls();
  cubic();
  return 0;
}
