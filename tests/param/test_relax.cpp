// The relaxation of step 4 (§3.3) on masks made directly (boxes, spheres) and their
// 18-neighbourhood lattices, uncut or cut by planar sheets: exact reproduction of the functions the
// stencil is exact for, multigrid and PCG against the Gauss-Seidel reference and a sparse direct
// solve, the maximum principle, islands, the mixed cubic law, multigrid's grid-independent
// iteration count.
#include <gtest/gtest.h>

#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <random>
#include <string>
#include <utility>
#include <vector>

#include "strata/cut/spring_lattice.h"
#include "strata/param/relax.h"
#include "strata/util/error.h"
#include "strata/volume/phantom.h"

using namespace strata;

namespace {

using Fixed = std::vector<std::array<bool, 3>>;

SpringLattice uncut(const Mask& m) {
  CutGeometry none;
  none.geom = m.geom;
  return cut_lattice(m, none);
}

Mask box(std::int64_t nx, std::int64_t ny, std::int64_t nz) {
  Geometry g;
  g.dims = {nx, ny, nz};
  return Mask(g, 1);
}

Mask sphere(int r) { return centred_ball(r); }

/// A rectangle in the plane x = x0 (between voxel centres), over y in [y0, y1], z in [z0, z1].
void add_sheet(CutGeometry& cut, double x0, double y0, double y1, double z0, double z1) {
  const int b = static_cast<int>(cut.vertices.size());
  cut.vertices.insert(cut.vertices.end(), {{x0, y0, z0}, {x0, y1, z0}, {x0, y1, z1}, {x0, y0, z1}});
  cut.triangles.push_back({b, b + 1, b + 2});
  cut.triangles.push_back({b, b + 2, b + 3});
}

/// The lattice of centred_ball(r) cut by a half sheet through its centre: the plane just past
/// the centre in x, above the centre in z (so the upper half is split in two, the lower is not).
SpringLattice half_cut(const Mask& ball) {
  CutGeometry cut;
  cut.geom = ball.geom;
  const double c = static_cast<double>(ball.geom.dims[0] - 1) / 2.0;
  const double far = static_cast<double>(ball.geom.dims[0]) + 1.0;
  add_sheet(cut, c + 0.5, -1.0, far, c + 0.5, far);
  return cut_lattice(ball, cut);
}

const char* solver_name(RelaxSolver s) {
  return s == RelaxSolver::multigrid ? "multigrid" : s == RelaxSolver::pcg ? "pcg" : "gauss-seidel";
}

/// Position of mass m relative to the centre of the grid.
Vec3 centred(const SpringLattice& L, std::size_t m) {
  const Index3& v = L.masses[m];
  Vec3 p;
  for (std::size_t a = 0; a < 3; ++a)
    p[a] = static_cast<double>(v[a]) - static_cast<double>(L.geom.dims[a] - 1) / 2.0;
  return p;
}

/// A mass with one of its 18 spring neighbours outside the object (elsewhere the stencil is the
/// full symmetric one).
bool on_surface(const Mask& mask, const Index3& v) {
  for (const Index3& d : spring_offsets())
    for (std::int64_t s : {-1, 1})
      if (!mask.at_or(v[0] + s * d[0], v[1] + s * d[1], v[2] + s * d[2], 0)) return true;
  return false;
}

double max_abs_diff(const std::vector<Vec3>& a, const std::vector<Vec3>& b) {
  double d = 0;
  for (std::size_t m = 0; m < a.size(); ++m)
    for (std::size_t c = 0; c < 3; ++c) d = std::max(d, std::abs(a[m][c] - b[m][c]));
  return d;
}

bool all_finite(const std::vector<Vec3>& x) {
  for (const auto& p : x)
    for (double v : p)
      if (!std::isfinite(v)) return false;
  return true;
}

/// Variance and maximum of the lengths of the springs with a free end (those the relaxation
/// moves).
std::pair<double, double> free_spring_lengths(const SpringLattice& L, const Fixed& fixed,
                                              const std::vector<Vec3>& x) {
  double s = 0, s2 = 0, n = 0, longest = 0;
  for (const auto& sp : L.springs) {
    const auto a = static_cast<std::size_t>(sp[0]), b = static_cast<std::size_t>(sp[1]);
    if (fixed[a][0] && fixed[b][0]) continue;
    const double l = std::hypot(x[a][0] - x[b][0], x[a][1] - x[b][1], x[a][2] - x[b][2]);
    s += l;
    s2 += l * l;
    n += 1;
    longest = std::max(longest, l);
  }
  return {s2 / n - (s / n) * (s / n), longest};
}

/// The stretched problem of the cubic tests: a ball with its surface fixed (all coordinates) to
/// a non-linear map of the position, the interior guessed at 0.
struct Stretched {
  Mask mask;
  SpringLattice lattice;
  std::vector<Vec3> value;
  Fixed fixed;
};

Stretched stretched(int r) {
  Stretched s;
  s.mask = sphere(r);
  s.lattice = uncut(s.mask);
  const std::size_t n = s.lattice.masses.size();
  s.value.assign(n, {0, 0, 0});
  s.fixed.assign(n, {false, false, false});
  for (std::size_t m = 0; m < n; ++m) {
    if (!on_surface(s.mask, s.lattice.masses[m])) continue;
    const Vec3 p = centred(s.lattice, m);
    const double x = p[0] / r, y = p[1] / r, z = p[2] / r;
    s.value[m] = {x + 0.8 * x * x, y, z * (1.0 + 0.5 * x)};
    s.fixed[m] = {true, true, true};
  }
  return s;
}

}  // namespace

TEST(Relax, BoxReproducesLinearFunctionWithBothSolvers) {
  const Mask mask = box(24, 6, 6);
  const SpringLattice L = uncut(mask);
  const std::size_t n = L.masses.size();
  ASSERT_EQ(n, 24u * 36u);
  std::vector<Vec3> value(n);
  Fixed fixed(n);
  for (std::size_t m = 0; m < n; ++m) {
    const Index3& v = L.masses[m];
    const bool end = v[0] == 0 || v[0] == 23;
    value[m] = {end ? static_cast<double>(v[0]) / 23.0 : 0.5, 0.25 * static_cast<double>(v[1]),
                -1.0 / 3.0 * static_cast<double>(v[2])};
    fixed[m] = {end, true, true};
  }
  for (RelaxSolver solver : {RelaxSolver::multigrid, RelaxSolver::pcg, RelaxSolver::gauss_seidel}) {
    SCOPED_TRACE(solver_name(solver));
    RelaxOptions opt;
    opt.solver = solver;
    opt.tolerance = 1e-10;
    const RelaxResult r = relax(L, value, fixed, opt);
    ASSERT_EQ(r.x.size(), n);
    double err = 0;
    for (std::size_t m = 0; m < n; ++m) {
      err = std::max(err, std::abs(r.x[m][0] - static_cast<double>(L.masses[m][0]) / 23.0));
      EXPECT_EQ(r.x[m][1], value[m][1]);
      EXPECT_EQ(r.x[m][2], value[m][2]);
    }
    EXPECT_LT(err, 1e-6);
    EXPECT_LE(r.relative_residual, opt.tolerance);
    EXPECT_GT(r.iterations, 0);
    EXPECT_EQ(r.islands, 0u);
    EXPECT_TRUE(r.island_masses.empty());
  }
}

// Given stiffnesses: two slabs in series, springs of stiffness 1 in the first 11 gaps along x and 4
// in the other 12, the ends fixed at 0 and 1.  Every gap carries the same force, so the drop per
// gap is 1/k of the first's: x(i) = (drops up to i) / (11 + 12 / 4), exactly.
namespace {

/// A 24 x 6 x 6 bar whose two ends (x = 0 and 23) are held in coordinates 0 and 1, at 0 and 1;
/// coordinate 2 held at 0 everywhere.
struct Bar {
  SpringLattice L;
  std::vector<Vec3> value;
  Fixed fixed;
};

Bar bar_held_at_its_ends() {
  Bar b{uncut(box(24, 6, 6)), {}, {}};
  const std::size_t n = b.L.masses.size();
  b.value.resize(n);
  b.fixed.resize(n);
  for (std::size_t m = 0; m < n; ++m) {
    const Index3& v = b.L.masses[m];
    const bool end = v[0] == 0 || v[0] == 23;
    b.value[m] = {v[0] == 23 ? 1.0 : 0.0, v[0] == 23 ? 1.0 : 0.0, 0};
    b.fixed[m] = {end, end, true};
  }
  return b;
}

/// Every solver reaches coordinate 0 = expect0(x index) and coordinate 1 = i / 23 on the bar.
template <class F>
void expect_on_every_solver(const Bar& bar, const RelaxOptions& base, F expect0) {
  for (RelaxSolver solver : {RelaxSolver::multigrid, RelaxSolver::pcg, RelaxSolver::gauss_seidel}) {
    SCOPED_TRACE(solver_name(solver));
    RelaxOptions opt = base;
    opt.solver = solver;
    const RelaxResult r = relax(bar.L, bar.value, bar.fixed, opt);
    double err = 0;
    for (std::size_t m = 0; m < bar.L.masses.size(); ++m) {
      const auto i = static_cast<double>(bar.L.masses[m][0]);
      err = std::max(err, std::abs(r.x[m][0] - expect0(i)));
      err = std::max(err, std::abs(r.x[m][1] - i / 23.0));
    }
    EXPECT_LT(err, 1e-8);
    EXPECT_LT(r.relative_residual, 1e-10);
  }
}

}  // namespace

TEST(Relax, GivenSpringStiffnessesActInSeries) {
  const Bar bar = bar_held_at_its_ends();
  const SpringLattice& L = bar.L;
  const std::vector<Vec3>& value = bar.value;
  const Fixed& fixed = bar.fixed;
  RelaxOptions base;
  base.tolerance = 1e-12;
  base.weighted_coordinates = {true, false, true};  // coordinate 1: unit springs, linear
  for (const auto& s : L.springs) {
    const double mid = 0.5 * static_cast<double>(L.masses[static_cast<std::size_t>(s[0])][0] +
                                                 L.masses[static_cast<std::size_t>(s[1])][0]);
    base.spring_weight.push_back(mid < 11.5 ? 1.0 : 4.0);
  }
  expect_on_every_solver(bar, base,
                         [](double i) { return (i <= 11 ? i : 11 + (i - 11) / 4) / 14.0; });
  RelaxOptions bad = base;
  bad.spring_weight.pop_back();
  EXPECT_THROW(relax(L, value, fixed, bad), InputError);
  bad = base;
  bad.spring_weight[0] = 0;
  EXPECT_THROW(relax(L, value, fixed, bad), InputError);
}

// A load of -J and +J at the two ends of every spring across a plane (the seam's jump, step
// 4): at rest those springs stretch by J beyond the rest, so with both ends of the bar held at 0
// every gap takes -1/23 and the cut gap 1 - 1/23: x = -i / 23 before the plane, 1 - i / 23 after
// it, the periodic u of a ring opened there.  The other coordinate, without a load, stays linear.
TEST(Relax, ALoadAcrossAPlaneMakesItsSpringsJump) {
  Bar bar = bar_held_at_its_ends();
  const SpringLattice& L = bar.L;
  const std::size_t n = L.masses.size();
  for (Vec3& v : bar.value) v[0] = 0;  // both ends at 0 in coordinate 0
  const std::vector<Vec3>& value = bar.value;
  const Fixed& fixed = bar.fixed;
  RelaxOptions base;
  base.tolerance = 1e-12;
  base.force.assign(n, Vec3{0, 0, 0});
  std::size_t across = 0;
  for (const auto& s : L.springs) {
    const auto a = static_cast<std::size_t>(s[0]), b = static_cast<std::size_t>(s[1]);
    const auto ia = L.masses[a][0], ib = L.masses[b][0];
    if (std::min(ia, ib) != 11 || std::max(ia, ib) != 12) continue;
    const std::size_t lo = ia < ib ? a : b, hi = ia < ib ? b : a;
    base.force[lo][0] -= 1;  // x_hi - x_lo = 1 at rest
    base.force[hi][0] += 1;
    ++across;
  }
  ASSERT_GT(across, 36u);  // the face springs and the diagonals
  expect_on_every_solver(bar, base, [](double i) { return (i <= 11 ? 0.0 : 1.0) - i / 23.0; });
  RelaxOptions bad = base;
  bad.force.pop_back();
  EXPECT_THROW(relax(L, value, fixed, bad), InputError);
  bad = base;
  bad.law = SpringLaw::cubic;
  EXPECT_THROW(relax(L, value, fixed, bad), InputError);
  bad = base;
  bad.force[3][1] = std::nan("");
  EXPECT_THROW(relax(L, value, fixed, bad), InputError);
}

TEST(Relax, BoxDefaultToleranceIsMetByBothSolvers) {
  const Mask mask = box(24, 6, 6);
  const SpringLattice L = uncut(mask);
  const std::size_t n = L.masses.size();
  std::vector<Vec3> value(n, {0, 0, 0});
  Fixed fixed(n, {false, true, true});
  for (std::size_t m = 0; m < n; ++m)
    if (L.masses[m][0] == 0 || L.masses[m][0] == 23) {
      value[m][0] = static_cast<double>(L.masses[m][0]) / 23.0;
      fixed[m][0] = true;
    }
  for (RelaxSolver solver : {RelaxSolver::multigrid, RelaxSolver::pcg, RelaxSolver::gauss_seidel}) {
    SCOPED_TRACE(solver_name(solver));
    RelaxOptions opt;
    opt.solver = solver;
    const RelaxResult r = relax(L, value, fixed, opt);
    EXPECT_LE(r.relative_residual, 1e-8);
    EXPECT_LT(r.iterations, opt.max_iterations);
  }
}

TEST(Relax, SphereReproducesHarmonicQuadratics) {
  // x y, x^2 - y^2 and y z are harmonic, and the symmetric 18-point stencil is exact for them:
  // sum over the offsets of d_x d_y is 0, of d_x^2 and of d_y^2 both 10.
  const int R = 10;
  const Mask mask = sphere(R);
  const SpringLattice L = uncut(mask);
  const std::size_t n = L.masses.size();
  auto h = [&](const Vec3& p) -> Vec3 {
    const double x = p[0] / R, y = p[1] / R, z = p[2] / R;
    return {x * y - 0.5 * z, x * x - y * y + 0.2 * y * z, x + 2 * y - z};
  };
  std::vector<Vec3> value(n, {0, 0, 0});
  Fixed fixed(n, {false, false, false});
  std::size_t surface = 0;
  for (std::size_t m = 0; m < n; ++m)
    if (on_surface(mask, L.masses[m])) {
      value[m] = h(centred(L, m));
      fixed[m] = {true, true, true};
      ++surface;
    }
  ASSERT_GT(surface, 0u);
  ASSERT_LT(surface, n);
  RelaxOptions opt;
  opt.tolerance = 1e-11;
  const RelaxResult r = relax(L, value, fixed, opt);
  double err = 0;
  for (std::size_t m = 0; m < n; ++m) {
    const Vec3 e = h(centred(L, m));
    for (std::size_t c = 0; c < 3; ++c) err = std::max(err, std::abs(r.x[m][c] - e[c]));
  }
  EXPECT_LT(err, 1e-6);
  EXPECT_LE(r.relative_residual, opt.tolerance);
}

TEST(Relax, PcgAgreesWithGaussSeidelAndMaximumPrincipleHolds) {
  const Mask mask = sphere(8);
  const SpringLattice L = uncut(mask);
  const std::size_t n = L.masses.size();
  std::mt19937 rng(12345);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::vector<Vec3> value(n, {0, 0, 0});
  Fixed fixed(n, {false, false, false});
  Vec3 lo{1, 1, 1}, hi{0, 0, 0};
  for (std::size_t m = 0; m < n; ++m)
    if (on_surface(mask, L.masses[m])) {
      for (std::size_t c = 0; c < 3; ++c) {
        value[m][c] = uni(rng);
        lo[c] = std::min(lo[c], value[m][c]);
        hi[c] = std::max(hi[c], value[m][c]);
      }
      fixed[m] = {true, true, true};
    }
  RelaxOptions opt;
  opt.tolerance = 1e-10;
  opt.solver = RelaxSolver::pcg;
  opt.preconditioner = RelaxPreconditioner::incomplete_cholesky;
  const RelaxResult pcg = relax(L, value, fixed, opt);
  opt.preconditioner = RelaxPreconditioner::jacobi;
  const RelaxResult jacobi = relax(L, value, fixed, opt);
  opt.solver = RelaxSolver::gauss_seidel;
  const RelaxResult gs = relax(L, value, fixed, opt);
  EXPECT_LE(jacobi.relative_residual, 1e-10);
  EXPECT_LT(max_abs_diff(pcg.x, jacobi.x), 1e-6);
  EXPECT_NE(jacobi.iterations, pcg.iterations);  // a different preconditioner did run
  EXPECT_LE(pcg.relative_residual, 1e-10);
  EXPECT_LE(gs.relative_residual, 1e-10);
  EXPECT_LT(max_abs_diff(pcg.x, gs.x), 1e-5);
  // PCG needs far fewer iterations than the reference.
  EXPECT_LT(pcg.iterations * 3, gs.iterations);
  double spread = 0;
  for (std::size_t m = 0; m < n; ++m) {
    if (fixed[m][0]) continue;
    for (std::size_t c = 0; c < 3; ++c) {
      EXPECT_GE(pcg.x[m][c], lo[c] - 1e-12);
      EXPECT_LE(pcg.x[m][c], hi[c] + 1e-12);
      spread = std::max(spread, std::abs(pcg.x[m][c] - 0.5));
    }
  }
  EXPECT_GT(spread, 0.0);  // the interior moved off the initial guess
}

TEST(Relax, IslandWithoutFixedMassIsPinnedAtItsMean) {
  // Two blocks 2 voxels apart (no spring between them); only the first has fixed masses, the
  // second has one mass fixed in coordinate 2 only.
  const Mask mask = [] {
    Mask m = box(20, 5, 5);
    for (int k = 0; k < 5; ++k)
      for (int j = 0; j < 5; ++j)
        for (int i = 8; i < 10; ++i) m(i, j, k) = 0;
    return m;
  }();
  const SpringLattice L = uncut(mask);
  const std::size_t n = L.masses.size();
  int ncomp = 0;
  lattice_components(L, &ncomp);
  ASSERT_EQ(ncomp, 2);
  std::vector<Vec3> value(n);
  Fixed fixed(n, {false, false, false});
  std::vector<std::int32_t> second;
  Vec3 mean{0, 0, 0};
  std::int32_t pinned2 = -1;
  for (std::size_t m = 0; m < n; ++m) {
    const Index3& v = L.masses[m];
    value[m] = {static_cast<double>(v[0]), static_cast<double>(v[1] * v[2]),
                7.0 - static_cast<double>(v[2])};
    if (v[0] == 0) fixed[m] = {true, true, true};
    if (v[0] >= 10) {
      second.push_back(static_cast<std::int32_t>(m));
      for (std::size_t c = 0; c < 3; ++c) mean[c] += value[m][c];
      if (v[0] == 15 && v[1] == 2 && v[2] == 2) {
        fixed[m][2] = true;
        value[m][2] = 42.0;
        pinned2 = static_cast<std::int32_t>(m);
      }
    }
  }
  ASSERT_GE(pinned2, 0);
  for (std::size_t c = 0; c < 2; ++c) mean[c] /= static_cast<double>(second.size());
  for (RelaxSolver solver : {RelaxSolver::multigrid, RelaxSolver::pcg, RelaxSolver::gauss_seidel}) {
    SCOPED_TRACE(solver_name(solver));
    RelaxOptions opt;
    opt.solver = solver;
    const RelaxResult r = relax(L, value, fixed, opt);
    EXPECT_EQ(r.islands, 1u);
    EXPECT_EQ(r.island_masses, second);
    EXPECT_TRUE(all_finite(r.x));
    EXPECT_LE(r.relative_residual, opt.tolerance);
    for (std::int32_t m : second) {
      const auto& p = r.x[static_cast<std::size_t>(m)];
      EXPECT_NEAR(p[0], mean[0], 1e-12);
      EXPECT_NEAR(p[1], mean[1], 1e-12);
      EXPECT_NEAR(p[2], 42.0, 1e-4);  // solved: one fixed value -> constant
    }
    // The first block: every free mass equals the fixed face (a constant harmonic function).
    for (std::size_t m = 0; m < n; ++m)
      if (L.masses[m][0] < 8) {
        EXPECT_NEAR(r.x[m][0], 0.0, 1e-6);
      }
  }
}

TEST(Relax, LonelyFreeMassIsAnIsland) {
  Mask mask = box(5, 1, 1);
  mask(2, 0, 0) = 0;  // masses 0, 1 (voxels 0, 1) and 2 (voxel 3)
  mask(4, 0, 0) = 0;  // so mass 2 has no spring
  const SpringLattice L = uncut(mask);
  ASSERT_EQ(L.masses.size(), 3u);
  const std::vector<Vec3> value{{1, 1, 1}, {5, 5, 5}, {3, std::nan(""), 4}};
  const Fixed fixed{{true, true, true}, {false, false, false}, {false, false, true}};
  const RelaxResult r = relax(L, value, fixed);
  EXPECT_EQ(r.islands, 1u);
  EXPECT_EQ(r.island_masses, (std::vector<std::int32_t>{2}));
  EXPECT_EQ(r.x[1], (Vec3{1, 1, 1}));
  EXPECT_EQ(r.x[2], (Vec3{3, 0, 4}));  // its own values; the NaN guess counts as 0
}

TEST(Relax, CubicSpringsReachTheirEquilibriumAndSpreadStretchEvenly) {
  const Stretched s = stretched(8);
  RelaxOptions opt;
  const RelaxResult hooke = relax(s.lattice, s.value, s.fixed, opt);
  opt.law = SpringLaw::cubic;
  opt.cubic_iterations = 80;
  const RelaxResult cubic = relax(s.lattice, s.value, s.fixed, opt);
  EXPECT_TRUE(all_finite(cubic.x));
  EXPECT_LT(cubic.relative_residual, 1e-5);
  EXPECT_GT(max_abs_diff(cubic.x, hooke.x), 1e-3);
  for (std::size_t m = 0; m < s.value.size(); ++m)
    if (s.fixed[m][0]) {
      EXPECT_EQ(cubic.x[m], s.value[m]);
    }
  const auto [vh, lh] = free_spring_lengths(s.lattice, s.fixed, hooke.x);
  const auto [vc, lc] = free_spring_lengths(s.lattice, s.fixed, cubic.x);
  EXPECT_LT(vc, 0.95 * vh);  // 0.90 here
  EXPECT_LT(lc, 0.97 * lh);  // the longest spring 5.5% shorter
  // The Hooke solution is not an equilibrium of the cubic law: run 0 IRLS steps and it reports
  // the nonlinear residual of the Hooke positions.
  opt.cubic_iterations = 0;
  const RelaxResult none = relax(s.lattice, s.value, s.fixed, opt);
  EXPECT_EQ(none.x, hooke.x);
  EXPECT_GT(none.relative_residual, 1e-3);
  // The default 10 steps already get much of the way.
  opt.cubic_iterations = 10;
  const RelaxResult ten = relax(s.lattice, s.value, s.fixed, opt);
  EXPECT_LT(ten.relative_residual, 0.1 * none.relative_residual);
  // Gauss-Seidel inner solves find the same equilibrium.
  opt.cubic_iterations = 80;
  opt.solver = RelaxSolver::gauss_seidel;
  const RelaxResult cubic_gs = relax(s.lattice, s.value, s.fixed, opt);
  EXPECT_LT(max_abs_diff(cubic_gs.x, cubic.x), 1e-4);
}

TEST(Relax, CubicKeepsLinearSolutionsAndBetaZeroIsHooke) {
  // A linear field is in equilibrium under any law with symmetric stencil: cubic = Hooke.
  const Mask mask = box(24, 6, 6);
  const SpringLattice L = uncut(mask);
  const std::size_t n = L.masses.size();
  std::vector<Vec3> value(n);
  Fixed fixed(n);
  for (std::size_t m = 0; m < n; ++m) {
    const Index3& v = L.masses[m];
    const bool end = v[0] == 0 || v[0] == 23;
    value[m] = {end ? static_cast<double>(v[0]) / 23.0 : 0.0, static_cast<double>(v[1]),
                static_cast<double>(v[2])};
    fixed[m] = {end, true, true};
  }
  RelaxOptions opt;
  opt.law = SpringLaw::cubic;
  opt.tolerance = 1e-10;
  const RelaxResult r = relax(L, value, fixed, opt);
  for (std::size_t m = 0; m < n; ++m)
    EXPECT_NEAR(r.x[m][0], static_cast<double>(L.masses[m][0]) / 23.0, 1e-6);
  EXPECT_LE(r.relative_residual, 1e-8);

  const Stretched s = stretched(6);
  RelaxOptions hooke;
  const RelaxResult h = relax(s.lattice, s.value, s.fixed, hooke);
  RelaxOptions zero;
  zero.law = SpringLaw::cubic;
  zero.cubic_beta = 0;
  const RelaxResult z = relax(s.lattice, s.value, s.fixed, zero);
  EXPECT_LT(max_abs_diff(h.x, z.x), 1e-7);
  EXPECT_LE(z.relative_residual, 1e-8);
}

TEST(Relax, ReportsProgress) {
  const Stretched s = stretched(5);
  RelaxOptions opt;
  opt.law = SpringLaw::cubic;
  opt.cubic_iterations = 3;
  std::vector<double> seen;
  relax(s.lattice, s.value, s.fixed, opt, [&](std::string_view stage, double f) {
    EXPECT_EQ(stage, "relax");
    seen.push_back(f);
  });
  ASSERT_GE(seen.size(), 5u);
  EXPECT_EQ(seen.front(), 0.0);
  EXPECT_EQ(seen.back(), 1.0);
  EXPECT_TRUE(std::is_sorted(seen.begin(), seen.end()));
}

TEST(Relax, EmptyLatticeAndAllFixed) {
  const SpringLattice empty;
  const RelaxResult r = relax(empty, {}, {});
  EXPECT_TRUE(r.x.empty());
  EXPECT_EQ(r.islands, 0u);

  const SpringLattice L = uncut(box(3, 3, 3));
  const std::vector<Vec3> value(L.masses.size(), {1, 2, 3});
  const RelaxResult all = relax(L, value, Fixed(L.masses.size(), {true, true, true}));
  EXPECT_EQ(all.x, value);
  EXPECT_EQ(all.iterations, 0);
  EXPECT_EQ(all.relative_residual, 0.0);
}

TEST(Relax, BadInputIsAnInputError) {
  const SpringLattice L = uncut(box(4, 4, 4));
  const std::size_t n = L.masses.size();
  const std::vector<Vec3> value(n, {0, 0, 0});
  const Fixed fixed(n, {true, false, false});
  EXPECT_THROW(relax(L, std::vector<Vec3>(n - 1), fixed), InputError);
  EXPECT_THROW(relax(L, value, Fixed(n + 1)), InputError);
  std::vector<Vec3> nan_fixed = value;
  nan_fixed[3][0] = std::nan("");
  EXPECT_THROW(relax(L, nan_fixed, fixed), InputError);
  RelaxOptions opt;
  opt.tolerance = 0;
  EXPECT_THROW(relax(L, value, fixed, opt), InputError);
  opt = {};
  opt.max_iterations = 0;
  EXPECT_THROW(relax(L, value, fixed, opt), InputError);
  opt = {};
  opt.cubic_beta = -1;
  EXPECT_THROW(relax(L, value, fixed, opt), InputError);
  SpringLattice broken = L;
  broken.springs.push_back({0, static_cast<std::int32_t>(n)});
  EXPECT_THROW(relax(broken, value, fixed), InputError);
}

namespace {

/// Random values in [0, 1) on the surface of `mask` in all three coordinates (fixed there), the
/// interior guessed at 0.
void random_surface(const Mask& mask, const SpringLattice& L, unsigned seed,
                    std::vector<Vec3>& value, Fixed& fixed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  value.assign(L.masses.size(), {0, 0, 0});
  fixed.assign(L.masses.size(), {false, false, false});
  for (std::size_t m = 0; m < L.masses.size(); ++m)
    if (on_surface(mask, L.masses[m])) {
      value[m] = {uni(rng), uni(rng), uni(rng)};
      fixed[m] = {true, true, true};
    }
}

/// centred_ball(r) cut by half_cut, with random_surface values.
struct CutBall {
  Mask mask;
  SpringLattice lattice;
  std::vector<Vec3> value;
  Fixed fixed;
};

CutBall cut_ball(int r, unsigned seed) {
  CutBall b{sphere(r), {}, {}, {}};
  b.lattice = half_cut(b.mask);
  random_surface(b.mask, b.lattice, seed, b.value, b.fixed);
  return b;
}

/// L_ff x_f = -L_fb x_b of coordinate c, solved by sparse Cholesky (the reference).
std::vector<double> direct_solve(const SpringLattice& L, const std::vector<Vec3>& value,
                                 const Fixed& fixed, std::size_t c) {
  const std::size_t n = L.masses.size();
  std::vector<int> free_of(n, -1);
  int nf = 0;
  for (std::size_t m = 0; m < n; ++m)
    if (!fixed[m][c]) free_of[m] = nf++;
  std::vector<Eigen::Triplet<double>> t;
  Eigen::VectorXd b = Eigen::VectorXd::Zero(nf);
  auto half = [&](std::size_t a, std::size_t o) {  // the spring's terms in row a
    if (free_of[a] < 0) return;
    t.emplace_back(free_of[a], free_of[a], 1.0);
    if (free_of[o] >= 0)
      t.emplace_back(free_of[a], free_of[o], -1.0);
    else
      b[free_of[a]] += value[o][c];
  };
  for (const auto& s : L.springs) {
    half(static_cast<std::size_t>(s[0]), static_cast<std::size_t>(s[1]));
    half(static_cast<std::size_t>(s[1]), static_cast<std::size_t>(s[0]));
  }
  Eigen::SparseMatrix<double> A(nf, nf);
  A.setFromTriplets(t.begin(), t.end());
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> ldlt(A);
  EXPECT_EQ(ldlt.info(), Eigen::Success);
  const Eigen::VectorXd xf = ldlt.solve(b);
  std::vector<double> x(n);
  for (std::size_t m = 0; m < n; ++m) x[m] = free_of[m] >= 0 ? xf[free_of[m]] : value[m][c];
  return x;
}

double max_abs_diff(const std::vector<Vec3>& a, const std::vector<double>& b, std::size_t c) {
  double d = 0;
  for (std::size_t m = 0; m < a.size(); ++m) d = std::max(d, std::abs(a[m][c] - b[m]));
  return d;
}

}  // namespace

TEST(Relax, MultigridMatchesSparseDirectAndGaussSeidelOnCutBall) {
  const CutBall b = cut_ball(9, 99);
  ASSERT_GT(b.lattice.springs_cut, 100u);
  int ncomp = 0;
  lattice_components(b.lattice, &ncomp);
  ASSERT_EQ(ncomp, 1);  // a half sheet opens the ball without splitting it
  RelaxOptions opt;
  opt.tolerance = 1e-11;
  const RelaxResult mg = relax(b.lattice, b.value, b.fixed, opt);
  EXPECT_LE(mg.relative_residual, opt.tolerance);
  for (std::size_t c = 0; c < 3; ++c)
    EXPECT_LT(max_abs_diff(mg.x, direct_solve(b.lattice, b.value, b.fixed, c), c), 1e-9)
        << "coordinate " << c;
  opt.solver = RelaxSolver::gauss_seidel;
  const RelaxResult gs = relax(b.lattice, b.value, b.fixed, opt);
  EXPECT_LT(max_abs_diff(mg.x, gs.x), 1e-8);
  // The cut matters: the uncut lattice's solution is elsewhere.
  const RelaxResult whole = relax(uncut(b.mask), b.value, b.fixed);
  EXPECT_GT(max_abs_diff(mg.x, whole.x), 1e-2);
}

TEST(Relax, MultigridReachesToleranceOnCutBallInFewIterations) {
  const CutBall b = cut_ball(20, 5);
  const RelaxResult mg = relax(b.lattice, b.value, b.fixed);  // the defaults
  EXPECT_LE(mg.relative_residual, 1e-8);
  RelaxOptions opt;
  opt.solver = RelaxSolver::pcg;
  opt.preconditioner = RelaxPreconditioner::jacobi;
  const RelaxResult cg = relax(b.lattice, b.value, b.fixed, opt);
  EXPECT_LE(cg.relative_residual, 1e-8);
  EXPECT_LT(max_abs_diff(mg.x, cg.x), 1e-6);
  EXPECT_LT(mg.iterations * 4, cg.iterations);  // 3 coordinates each
}

TEST(Relax, MultigridIterationsStayFlatAsTheLatticeGrows) {
  // Balls in grids of 33^3, 65^3 and 97^3, cut by a half sheet, one coordinate free.  CG with a
  // diagonal preconditioner needs about 3x the iterations from the first to the last; multigrid
  // about the same number.
  std::vector<int> iterations;
  for (int r : {15, 31, 47}) {
    CutBall b = cut_ball(r, 17);
    for (auto& f : b.fixed) f[1] = f[2] = true;
    const RelaxResult mg = relax(b.lattice, b.value, b.fixed);
    EXPECT_LE(mg.relative_residual, 1e-8) << "r = " << r;
    iterations.push_back(mg.iterations);
  }
  EXPECT_LE(iterations[2], iterations[0] + 3)
      << iterations[0] << " " << iterations[1] << " " << iterations[2];
  EXPECT_LE(iterations[1], iterations[0] + 2);
}

TEST(Relax, DeterministicWhateverTheThreadCount) {
  // Cubic springs (so IRLS rebuilds the multigrid hierarchy with new weights), on the stretched
  // uncut ball and on a cut one.
  auto check = [](const SpringLattice& L, const std::vector<Vec3>& value, const Fixed& fixed) {
    RelaxOptions opt;
    opt.law = SpringLaw::cubic;
    opt.threads = 1;
    const RelaxResult a = relax(L, value, fixed, opt);
    const RelaxResult b = relax(L, value, fixed, opt);
    opt.threads = 2;
    const RelaxResult c = relax(L, value, fixed, opt);
    EXPECT_EQ(a.x, b.x);
    EXPECT_EQ(a.x, c.x);
    EXPECT_EQ(a.iterations, c.iterations);
    EXPECT_EQ(a.relative_residual, c.relative_residual);
    opt.solver = RelaxSolver::pcg;
    const RelaxResult cg = relax(L, value, fixed, opt);
    EXPECT_LT(max_abs_diff(a.x, cg.x), 1e-6);  // the same equilibrium
  };
  const Stretched s = stretched(7);
  check(s.lattice, s.value, s.fixed);
  const CutBall ball = cut_ball(10, 3);
  check(ball.lattice, ball.value, ball.fixed);

  // Hooke springs as in step 4: <u, v> uniform, w weighted with another fixed set, so the two
  // systems are solved on threads of their own when allowed.
  CutBall b = cut_ball(10, 5);
  const auto centre = static_cast<std::int64_t>(b.mask.geom.dims[2] / 2);
  for (std::size_t m = 0; m < b.lattice.masses.size(); ++m)
    if (b.lattice.masses[m][2] == centre) {
      b.fixed[m][2] = true;
      b.value[m][2] = 0.5;
    }
  RelaxOptions opt;
  opt.weighted_coordinates = {false, false, true};
  for (const auto& spring : b.lattice.springs)
    opt.spring_weight.push_back(1.0 + 0.1 * static_cast<double>(spring[0] % 7));
  opt.threads = 1;
  const RelaxResult one = relax(b.lattice, b.value, b.fixed, opt);
  for (int threads : {2, 3, 0}) {
    opt.threads = threads;
    const RelaxResult many = relax(b.lattice, b.value, b.fixed, opt);
    EXPECT_EQ(one.x, many.x) << threads << " threads";
    EXPECT_EQ(one.iterations, many.iterations);
  }
  EXPECT_LE(one.relative_residual, opt.tolerance);

  // As step 4 with the seam's jump: u, v and w each with its own fixed set (three systems on
  // the threads' shared queue) and a load on u and v.
  for (std::size_t m = 0; m < b.lattice.masses.size(); ++m)
    if (b.lattice.masses[m][1] == centre && !b.fixed[m][1]) {
      b.fixed[m][1] = true;
      b.value[m][1] = 0.25;
    }
  opt.force.assign(b.lattice.masses.size(), Vec3{0, 0, 0});
  for (std::size_t m = 0; m < opt.force.size(); ++m)
    opt.force[m] = {0.01 * double(m % 5) - 0.02, 0.005 * double(m % 3) - 0.005, 0};
  opt.threads = 1;
  const RelaxResult loaded = relax(b.lattice, b.value, b.fixed, opt);
  EXPECT_NE(loaded.x, one.x);
  EXPECT_LE(loaded.relative_residual, opt.tolerance);
  for (int threads : {2, 3, 0}) {
    opt.threads = threads;
    EXPECT_EQ(loaded.x, relax(b.lattice, b.value, b.fixed, opt).x) << threads << " threads";
  }
}

TEST(Relax, MultigridSolvesCoordinatesWithDifferentFixedSets) {
  // Coordinate 0: the surface fixed; 1: also the plane z = centre; 2: only the bottom cap.  Each
  // needs its own hierarchy, so one kept from the coordinate before would show.
  CutBall b = cut_ball(8, 11);
  const auto centre = static_cast<std::int64_t>(b.mask.geom.dims[2] / 2);
  for (std::size_t m = 0; m < b.lattice.masses.size(); ++m) {
    const std::int64_t z = b.lattice.masses[m][2];
    if (z == centre) {
      b.fixed[m][1] = true;
      b.value[m][1] = 2.0;
    }
    b.fixed[m][2] = b.fixed[m][2] && z < centre - 4;
  }
  RelaxOptions opt;
  opt.tolerance = 1e-11;
  const RelaxResult mg = relax(b.lattice, b.value, b.fixed, opt);
  EXPECT_EQ(mg.islands, 0u);
  EXPECT_LE(mg.relative_residual, opt.tolerance);
  for (std::size_t c = 0; c < 3; ++c)
    EXPECT_LT(max_abs_diff(mg.x, direct_solve(b.lattice, b.value, b.fixed, c), c), 1e-8)
        << "coordinate " << c;
}

TEST(Relax, MultigridPinsAnIslandCutOffBySheets) {
  // A full sheet cuts the ball in two; only the half below x = centre has fixed masses.
  const Mask mask = sphere(9);
  CutGeometry cut;
  cut.geom = mask.geom;
  const double c = static_cast<double>(mask.geom.dims[0] - 1) / 2.0, far = 30;
  add_sheet(cut, c + 0.5, -1.0, far, -1.0, far);
  const SpringLattice L = cut_lattice(mask, cut);
  std::vector<Vec3> value;
  Fixed fixed;
  random_surface(mask, L, 23, value, fixed);
  std::vector<std::int32_t> upper;
  for (std::size_t m = 0; m < L.masses.size(); ++m)
    if (static_cast<double>(L.masses[m][0]) > c) {
      fixed[m] = {false, false, false};
      upper.push_back(static_cast<std::int32_t>(m));
    }
  const RelaxResult r = relax(L, value, fixed);
  EXPECT_EQ(r.islands, 1u);
  EXPECT_EQ(r.island_masses, upper);
  EXPECT_TRUE(all_finite(r.x));
  EXPECT_LE(r.relative_residual, 1e-8);
  // The rest solves as if the island were fixed at its pinned values.
  Fixed pinned = fixed;
  for (std::int32_t m : upper) pinned[static_cast<std::size_t>(m)] = {true, true, true};
  for (std::size_t k = 0; k < 3; ++k)
    EXPECT_LT(max_abs_diff(r.x, direct_solve(L, r.x, pinned, k), k), 1e-7);
}

TEST(Relax, MassesOutOfScanOrderAndLongSpringsSolveTheSame) {
  // The adjacency places springs by their voxel offset where the lattice is a cut_lattice one;
  // masses in another order, or a spring between voxels that are not 18-neighbours, take the
  // general path.  Both must give the same equilibrium.
  const CutBall b = cut_ball(9, 31);
  const std::size_t n = b.lattice.masses.size();
  SpringLattice reversed = b.lattice;
  std::vector<Vec3> value(n);
  Fixed fixed(n);
  auto rev = [&](std::int32_t m) { return static_cast<std::int32_t>(n) - 1 - m; };
  for (std::size_t m = 0; m < n; ++m) {
    const auto r = static_cast<std::size_t>(rev(static_cast<std::int32_t>(m)));
    reversed.masses[r] = b.lattice.masses[m];
    value[r] = b.value[m];
    fixed[r] = b.fixed[m];
  }
  for (auto& s : reversed.springs) s = {rev(s[1]), rev(s[0])};
  SpringLattice longer = b.lattice;
  longer.springs.push_back({0, static_cast<std::int32_t>(n) - 1});
  for (RelaxSolver solver : {RelaxSolver::multigrid, RelaxSolver::pcg, RelaxSolver::gauss_seidel}) {
    SCOPED_TRACE(solver_name(solver));
    RelaxOptions opt;
    opt.solver = solver;
    opt.tolerance = 1e-11;
    const RelaxResult a = relax(b.lattice, b.value, b.fixed, opt);
    const RelaxResult r = relax(reversed, value, fixed, opt);
    EXPECT_LE(r.relative_residual, opt.tolerance);
    double d = 0;
    for (std::size_t m = 0; m < n; ++m)
      for (std::size_t c = 0; c < 3; ++c)
        d = std::max(d,
                     std::abs(a.x[m][c] -
                              r.x[static_cast<std::size_t>(rev(static_cast<std::int32_t>(m)))][c]));
    EXPECT_LT(d, 1e-8);
    // Masses 0 and n - 1 are fixed surface masses: the extra spring changes nothing free.
    ASSERT_TRUE(b.fixed[0][0] && b.fixed[n - 1][0]);
    const RelaxResult l = relax(longer, b.value, b.fixed, opt);
    EXPECT_LT(max_abs_diff(a.x, l.x), 1e-8);
  }
}

TEST(Relax, MultigridSolvesIsolatedFreeMasses) {
  // Free masses only at even coordinates: no spring joins two of them, so no block holds an
  // aggregate of two and the multigrid leaves the whole (diagonal) system to its direct solve.
  const SpringLattice L = uncut(box(30, 30, 12));
  const std::size_t n = L.masses.size();
  std::vector<Vec3> value(n);
  Fixed fixed(n);
  std::mt19937 rng(8);
  std::uniform_real_distribution<double> uni(0.0, 1.0);
  std::size_t free = 0;
  for (std::size_t m = 0; m < n; ++m) {
    const Index3& v = L.masses[m];
    const bool inner = v[0] > 0 && v[1] > 0 && v[2] > 0 && v[0] < 29 && v[1] < 29 && v[2] < 11;
    const bool even = v[0] % 2 == 0 && v[1] % 2 == 0 && v[2] % 2 == 0;
    fixed[m] = {!(inner && even), true, true};
    value[m] = {fixed[m][0] ? uni(rng) : 0.0, 0.0, 0.0};
    free += fixed[m][0] ? 0 : 1;
  }
  ASSERT_GT(free, 800u);  // more than the multigrid's direct limit of a first level
  const RelaxResult mg = relax(L, value, fixed);
  EXPECT_LE(mg.relative_residual, 1e-8);
  EXPECT_LT(max_abs_diff(mg.x, direct_solve(L, value, fixed, 0), 0), 1e-12);
}
