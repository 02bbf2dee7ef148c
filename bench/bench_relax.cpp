// Step 4 relaxation benchmarks, measured side by side in one run: PCG (incomplete Cholesky)
// against the plain Gauss-Seidel reference on balls with a random fixed surface, and Hooke against
// the mixed cubic law (IRLS).  Prints a markdown table.
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "strata/cut/spring_lattice.h"
#include "strata/param/relax.h"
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

/// Random surface values in coordinate 0 (coordinates 1, 2 fixed everywhere), interior guess 0;
/// or, `stretched`, all coordinates fixed on the surface to a non-linear map of the position.
Problem ball(int r, bool stretched) {
  const Mask mask = sphere(r);
  CutGeometry none;
  none.geom = mask.geom;
  Problem p{cut_lattice(mask, none), {}, {}};
  const std::size_t n = p.lattice.masses.size();
  p.value.assign(n, {0, 0, 0});
  p.fixed.assign(n, {false, !stretched, !stretched});
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  for (std::size_t m = 0; m < n; ++m) {
    if (!on_surface(mask, p.lattice.masses[m])) continue;
    const Index3& v = p.lattice.masses[m];
    const double x = static_cast<double>(v[0] - r - 1) / r,
                 y = static_cast<double>(v[1] - r - 1) / r,
                 z = static_cast<double>(v[2] - r - 1) / r;
    p.value[m] = stretched ? Vec3{x + 0.8 * x * x, y, z * (1 + 0.5 * x)} : Vec3{uni(rng), 0, 0};
    p.fixed[m] = {true, true, true};
  }
  return p;
}

RelaxResult timed(const Problem& p, const RelaxOptions& opt, int reps) {
  RelaxResult best;
  for (int i = 0; i < reps; ++i) {
    RelaxResult r = relax(p.lattice, p.value, p.fixed, opt);
    if (i == 0 || r.seconds < best.seconds) best = std::move(r);
  }
  return best;
}

}  // namespace

int main() {
  std::printf("## Relaxation (step 4): PCG (incomplete Cholesky, Jacobi) vs Gauss-Seidel\n\n");
  std::printf("Ball of radius r, uncut 18-neighbourhood lattice, random surface values in one\n");
  std::printf(
      "coordinate, interior guess 0, tolerance 1e-8 (relative residual); best of 3 for PCG, one "
      "run of GS.\n\n");
  std::printf(
      "| r | masses | PCG-IC s | iter | PCG-Jacobi s | iter | GS s | sweeps | GS/PCG-IC | "
      "GS/PCG-Jacobi | max abs(x_pcg - x_gs) |\n");
  std::printf("|---|---|---|---|---|---|---|---|---|---|---|\n");
  for (int r : {12, 20, 32}) {
    const Problem p = ball(r, false);
    RelaxOptions opt;
    opt.preconditioner = RelaxPreconditioner::incomplete_cholesky;
    const RelaxResult pcg = timed(p, opt, 3);
    opt.preconditioner = RelaxPreconditioner::jacobi;
    const RelaxResult jac = timed(p, opt, 3);
    opt.solver = RelaxSolver::gauss_seidel;
    const RelaxResult gs = timed(p, opt, 1);
    double diff = 0;
    for (std::size_t m = 0; m < pcg.x.size(); ++m)
      diff = std::max(diff, std::abs(pcg.x[m][0] - gs.x[m][0]));
    std::printf("| %d | %zu | %.3f | %d | %.3f | %d | %.3f | %d | %.1f | %.1f | %.1e |\n", r,
                p.lattice.masses.size(), pcg.seconds, pcg.iterations, jac.seconds, jac.iterations,
                gs.seconds, gs.iterations, gs.seconds / pcg.seconds, gs.seconds / jac.seconds,
                diff);
    std::fflush(stdout);
  }

  std::printf(
      "\n## Hooke vs mixed cubic (IRLS, beta 1, eta 0.7), PCG-IC and PCG-Jacobi, r = 20\n\n");
  std::printf(
      "All three coordinates fixed on the surface to (x + 0.8 x^2, y, z (1 + x/2)) (x, y, z\n");
  std::printf(
      "relative to the radius); the cubic run stops at 10 IRLS steps or residual 1e-8.\n\n");
  std::printf("| law | preconditioner | time s | CG iter | residual | cubic/Hooke time |\n");
  std::printf("|---|---|---|---|---|---|\n");
  const Problem p = ball(20, true);
  for (RelaxPreconditioner pc :
       {RelaxPreconditioner::incomplete_cholesky, RelaxPreconditioner::jacobi}) {
    RelaxOptions opt;
    opt.preconditioner = pc;
    const char* name = pc == RelaxPreconditioner::jacobi ? "Jacobi" : "IC";
    const RelaxResult hooke = timed(p, opt, 3);
    opt.law = SpringLaw::cubic;
    const RelaxResult cubic = timed(p, opt, 3);
    std::printf("| Hooke | %s | %.3f | %d | %.1e | 1.0 |\n", name, hooke.seconds, hooke.iterations,
                hooke.relative_residual);
    std::printf("| cubic | %s | %.3f | %d | %.1e | %.1f |\n", name, cubic.seconds, cubic.iterations,
                cubic.relative_residual, cubic.seconds / hooke.seconds);
  }
  return 0;
}
