// The relaxation of step 4 (§3.3): per-coordinate Laplacian solves on the cut lattice, Hooke or
// mixed cubic springs (IRLS), multigrid-preconditioned CG (the default), Eigen's PCG or the plain
// Gauss-Seidel reference.
//
// The lattice is turned into an adjacency list (per mass: neighbours in increasing mass order,
// with the index of the spring where the springs are weighted), which serves all the pieces: the
// finest level of the multigrid (read in place), the assembly of L_ff for Eigen (whose columns
// come out sorted, so it is written straight into Eigen's compressed storage), the Gauss-Seidel
// sweeps, and the residuals, which are always recomputed from the springs rather than taken from
// the solver's recursive estimate.
#include "strata/param/relax.h"

#include <Eigen/IterativeLinearSolvers>
#include <Eigen/Sparse>
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <exception>
#include <functional>
#include <limits>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <utility>

#include "strata/param/multigrid.h"
#include "strata/util/error.h"
#include "strata/util/timing.h"

namespace strata {

namespace {

constexpr double kEta = 0.7;          ///< IRLS damping: x <- (1 - eta) x + eta x_new
constexpr int kGaussSeidelCheck = 8;  ///< Gauss-Seidel: sweeps between residual checks

struct Adjacency {
  std::vector<std::size_t> start;    ///< per mass, into nbr/spring; size masses + 1
  std::vector<std::int32_t> nbr;     ///< neighbour masses, increasing per mass
  std::vector<std::int32_t> spring;  ///< the spring to each neighbour (empty for unit weights)
};

/// Springs with a < b, in non-decreasing a, as cut_lattice lists them (by voxel, then by offset):
/// row m is its lower neighbours (the springs (a, m), met in increasing a) followed by its upper
/// ones (the springs (m, b), at most 9 here), so one pass in spring order fills every row with
/// its lower part sorted, and a short insertion sort puts each upper part in order.  `lower`
/// counts each mass's lower neighbours.  False when the springs are not in that order or one is
/// there twice.
bool place_in_order(const SpringLattice& lattice, Adjacency& adj,
                    const std::vector<std::int32_t>& lower, bool with_springs) {
  const auto& springs = lattice.springs;
  for (std::size_t s = 0; s < springs.size(); ++s)
    if (springs[s][0] >= springs[s][1] || (s > 0 && springs[s - 1][0] > springs[s][0]))
      return false;
  const std::size_t n = lattice.masses.size();
  std::vector<std::size_t> low(adj.start.begin(), adj.start.end() - 1);
  std::vector<std::size_t> up(n);
  for (std::size_t m = 0; m < n; ++m) up[m] = low[m] + static_cast<std::size_t>(lower[m]);
  for (std::size_t s = 0; s < springs.size(); ++s) {
    const auto a = static_cast<std::size_t>(springs[s][0]);
    const auto b = static_cast<std::size_t>(springs[s][1]);
    const std::size_t ea = up[a]++, eb = low[b]++;
    adj.nbr[ea] = springs[s][1];
    adj.nbr[eb] = springs[s][0];
    if (with_springs) adj.spring[ea] = adj.spring[eb] = static_cast<std::int32_t>(s);
  }
  for (std::size_t m = 0; m < n; ++m) {
    const std::size_t first = adj.start[m] + static_cast<std::size_t>(lower[m]);
    for (std::size_t e = first + 1; e < adj.start[m + 1]; ++e)
      for (std::size_t f = e; f > first && adj.nbr[f - 1] > adj.nbr[f]; --f) {
        std::swap(adj.nbr[f - 1], adj.nbr[f]);
        if (with_springs) std::swap(adj.spring[f - 1], adj.spring[f]);
      }
    for (std::size_t e = first + 1; e < adj.start[m + 1]; ++e)
      if (adj.nbr[e - 1] == adj.nbr[e]) return false;  // a spring listed twice
  }
  return true;
}

/// Any springs: filled in spring order, then each row put in neighbour order by a stable
/// insertion sort.
void place_and_sort(const SpringLattice& lattice, Adjacency& adj, bool with_springs) {
  const std::size_t n = lattice.masses.size();
  std::vector<std::size_t> fill(adj.start.begin(), adj.start.end() - 1);
  std::vector<std::int32_t> spring(adj.nbr.size());
  for (std::size_t s = 0; s < lattice.springs.size(); ++s)
    for (std::size_t end = 0; end < 2; ++end) {
      const std::size_t e = fill[static_cast<std::size_t>(lattice.springs[s][end])]++;
      adj.nbr[e] = lattice.springs[s][1 - end];
      spring[e] = static_cast<std::int32_t>(s);
    }
  for (std::size_t m = 0; m < n; ++m)
    for (std::size_t e = adj.start[m] + 1; e < adj.start[m + 1]; ++e)
      for (std::size_t f = e; f > adj.start[m] && adj.nbr[f - 1] > adj.nbr[f]; --f) {
        std::swap(adj.nbr[f - 1], adj.nbr[f]);
        std::swap(spring[f - 1], spring[f]);
      }
  if (with_springs) adj.spring = std::move(spring);
}

/// The spring indices are only kept `with_springs` (for weighted springs): the adjacency is the
/// largest array of the relaxation after the lattice, and memory that is new to the process is
/// slow to touch.
Adjacency build_adjacency(const SpringLattice& lattice, bool with_springs) {
  const std::size_t n = lattice.masses.size();
  Adjacency adj;
  adj.start.assign(n + 1, 0);
  std::vector<std::int32_t> lower(n, 0);
  for (const auto& s : lattice.springs) {
    ++adj.start[static_cast<std::size_t>(s[0]) + 1];
    ++adj.start[static_cast<std::size_t>(s[1]) + 1];
    ++lower[static_cast<std::size_t>(std::max(s[0], s[1]))];
  }
  for (std::size_t m = 0; m < n; ++m) adj.start[m + 1] += adj.start[m];
  adj.nbr.resize(adj.start[n]);
  if (with_springs) adj.spring.resize(adj.start[n]);
  if (!place_in_order(lattice, adj, lower, with_springs))
    place_and_sort(lattice, adj, with_springs);
  return adj;
}

/// One scalar system: the masses fixed in this coordinate and the spring weights (empty: all 1).
struct System {
  const Adjacency& adj;
  const std::vector<std::uint8_t>& fixed;
  const std::vector<double>& weight;
  /// Identifies the values of `weight`, so a multigrid hierarchy can be reused (0: all 1).
  std::uint64_t weight_version = 0;
  const std::vector<Index3>* masses = nullptr;  ///< lattice points, for multigrid's aggregates
  const std::vector<double>* force = nullptr;   ///< per mass, this coordinate's load (or none)
  double w(std::size_t e) const {
    return weight.empty() ? 1.0 : weight[static_cast<std::size_t>(adj.spring[e])];
  }
  double f(std::size_t i) const { return force ? (*force)[i] : 0.0; }
};

/// |b - A x| / |b| over the free masses, where b_i = sum over fixed neighbours of w x_j + f_i
/// and (b - A x)_i = sum over all neighbours of w (x_j - x_i) + f_i: the force on free mass i.
/// Where b = 0 the absolute residual |A x|.
double relative_residual(const System& sys, const std::vector<double>& x) {
  double num = 0, den = 0;
  const std::size_t n = sys.fixed.size();
  for (std::size_t i = 0; i < n; ++i) {
    if (sys.fixed[i]) continue;
    double r = sys.f(i), b = sys.f(i);
    for (std::size_t e = sys.adj.start[i]; e < sys.adj.start[i + 1]; ++e) {
      const auto j = static_cast<std::size_t>(sys.adj.nbr[e]);
      const double wj = sys.w(e);
      r += wj * (x[j] - x[i]);
      if (sys.fixed[j]) b += wj * x[j];
    }
    num += r * r;
    den += b * b;
  }
  return den > 0 ? std::sqrt(num / den) : std::sqrt(num);
}

/// Calls f(i, b_i) for every free mass i, b_i = sum over its fixed neighbours of w x_j plus its
/// load.
template <class F>
void for_each_rhs(const System& sys, const std::vector<double>& x, F&& f) {
  for (std::size_t i = 0; i < sys.fixed.size(); ++i) {
    if (sys.fixed[i]) continue;
    double b = sys.f(i);
    for (std::size_t e = sys.adj.start[i]; e < sys.adj.start[i + 1]; ++e) {
      const auto j = static_cast<std::size_t>(sys.adj.nbr[e]);
      if (sys.fixed[j]) b += sys.w(e) * x[j];
    }
    f(i, b);
  }
}

/// |b| == 0: the solution is x_f = 0 (L_ff is SPD).  Returns true when it applied.
bool solve_trivial(const System& sys, std::vector<double>& x) {
  bool zero = true;
  for_each_rhs(sys, x, [&](std::size_t, double b) { zero = zero && b == 0; });
  if (!zero) return false;
  for (std::size_t i = 0; i < sys.fixed.size(); ++i)
    if (!sys.fixed[i]) x[i] = 0;
  return true;
}

struct LinearStats {
  int iterations = 0;
  double residual = 0;
};

template <class Preconditioner>
int run_cg(const Eigen::SparseMatrix<double>& A, const Eigen::VectorXd& b, Eigen::VectorXd& xf,
           const RelaxOptions& opt, bool* preconditioner_ok) {
  Eigen::ConjugateGradient<Eigen::SparseMatrix<double>, Eigen::Lower | Eigen::Upper, Preconditioner>
      cg;
  cg.setTolerance(opt.tolerance);
  cg.setMaxIterations(opt.max_iterations);
  cg.compute(A);
  if (preconditioner_ok) {
    *preconditioner_ok = cg.preconditioner().info() == Eigen::Success;
    if (!*preconditioner_ok) return 0;
  }
  const Eigen::VectorXd guess = xf;
  xf = cg.solveWithGuess(b, guess);
  return static_cast<int>(cg.iterations());
}

/// The free unknowns of a system: their numbering, and for each free mass its index (or -1).
struct FreeSet {
  std::vector<std::int32_t> free_of;
  std::int32_t count = 0;
};

FreeSet free_set(const System& sys) {
  FreeSet fs;
  fs.free_of.assign(sys.fixed.size(), -1);
  for (std::size_t i = 0; i < sys.fixed.size(); ++i)
    if (!sys.fixed[i]) fs.free_of[i] = fs.count++;
  return fs;
}

/// Number of stored entries of L_ff (the diagonal and the free-free springs).
std::size_t count_entries(const System& sys) {
  std::size_t nnz = 0;
  for (std::size_t i = 0; i < sys.fixed.size(); ++i) {
    if (sys.fixed[i]) continue;
    ++nnz;
    for (std::size_t e = sys.adj.start[i]; e < sys.adj.start[i + 1]; ++e)
      nnz += sys.fixed[static_cast<std::size_t>(sys.adj.nbr[e])] ? 0 : 1;
  }
  return nnz;
}

/// b = -L_fb x_b and the guess x_f, over the free masses.
void right_hand_side(const System& sys, const FreeSet& fs, const std::vector<double>& x, double* b,
                     double* xf) {
  for_each_rhs(sys, x, [&](std::size_t i, double bi) {
    b[fs.free_of[i]] = bi;
    xf[fs.free_of[i]] = x[i];
  });
}

/// Writes L_ff in compressed rows (= compressed columns: it is symmetric) into outer/inner/val,
/// sized by count_entries.  Row i holds the free neighbours in increasing order (so increasing
/// free index) with the diagonal inserted in its place.
template <class Outer>
void assemble(const System& sys, const FreeSet& fs, Outer* outer, std::int32_t* inner,
              double* val) {
  Outer k = 0;
  for (std::size_t i = 0; i < sys.fixed.size(); ++i) {
    if (sys.fixed[i]) continue;
    const auto fi = static_cast<std::size_t>(fs.free_of[i]);
    outer[fi] = k;
    double diag = 0;
    bool placed = false;
    Outer diag_at = 0;
    for (std::size_t e = sys.adj.start[i]; e < sys.adj.start[i + 1]; ++e) {
      const auto j = static_cast<std::size_t>(sys.adj.nbr[e]);
      const double wj = sys.w(e);
      diag += wj;
      if (sys.fixed[j]) continue;
      if (!placed && static_cast<std::size_t>(fs.free_of[j]) > fi) {
        diag_at = k++;
        placed = true;
      }
      inner[k] = fs.free_of[j];
      val[k++] = -wj;
    }
    if (!placed) diag_at = k++;
    inner[diag_at] = static_cast<std::int32_t>(fi);
    val[diag_at] = diag;
  }
  outer[fs.count] = k;
}

void scatter_free(const System& sys, const FreeSet& fs, const double* xf, std::vector<double>& x) {
  for (std::size_t i = 0; i < sys.fixed.size(); ++i)
    if (!sys.fixed[i]) x[i] = xf[fs.free_of[i]];
}

LinearStats solve_pcg(const System& sys, std::vector<double>& x, const RelaxOptions& opt) {
  const FreeSet fs = free_set(sys);
  if (fs.count == 0 || solve_trivial(sys, x)) return {};
  Eigen::SparseMatrix<double> A(fs.count, fs.count);
  A.resizeNonZeros(static_cast<Eigen::Index>(count_entries(sys)));
  Eigen::VectorXd b(fs.count), xf(fs.count);
  assemble(sys, fs, A.outerIndexPtr(), A.innerIndexPtr(), A.valuePtr());
  right_hand_side(sys, fs, x, b.data(), xf.data());

  LinearStats st;
  bool ic_ok = false;
  if (opt.preconditioner == RelaxPreconditioner::incomplete_cholesky)
    st.iterations = run_cg<Eigen::IncompleteCholesky<double>>(A, b, xf, opt, &ic_ok);
  if (!ic_ok) st.iterations = run_cg<Eigen::DiagonalPreconditioner<double>>(A, b, xf, opt, nullptr);
  scatter_free(sys, fs, xf.data(), x);
  st.residual = relative_residual(sys, x);
  return st;
}

/// The multigrid hierarchy of the last system solved, reused while the next system has the same
/// fixed set (the coordinates of one step often share it); only one is kept, as a hierarchy with
/// its work vectors is about as large as the lattice's adjacency.
struct MultigridCache {
  std::vector<std::uint8_t> fixed;
  const std::vector<double>* weight = nullptr;
  std::uint64_t weight_version = 0;
  std::optional<AggregationMultigrid> mg;
};

LinearStats solve_multigrid(const System& sys, std::vector<double>& x, const RelaxOptions& opt,
                            MultigridCache& cache) {
  if (std::find(sys.fixed.begin(), sys.fixed.end(), 0) == sys.fixed.end()) return {};
  // New IRLS weights: the finest level takes them up, the coarse levels stay (the weights change
  // little from step to step, and the iteration counts measured the same as with new levels).
  if (cache.mg && cache.weight == &sys.weight && cache.weight_version != sys.weight_version &&
      cache.fixed == sys.fixed) {
    cache.weight_version = sys.weight_version;
    cache.mg->reweigh();
  }
  if (!cache.mg || cache.weight != &sys.weight || cache.weight_version != sys.weight_version ||
      cache.fixed != sys.fixed) {
    cache.mg.reset();  // free the old hierarchy before building the new one
    cache.fixed = sys.fixed;
    cache.weight = &sys.weight;
    cache.weight_version = sys.weight_version;
    // The multigrid reads the adjacency, the weights and cache.fixed in place.
    cache.mg.emplace(LatticeLaplacian{&sys.adj.start, &sys.adj.nbr, &sys.adj.spring, &sys.weight,
                                      &cache.fixed, sys.masses});
  }
  // The multigrid finds |b| and the final true residual (from the springs) itself, and handles
  // b = 0: two passes over the lattice fewer than the other solvers.
  const MultigridStats ms = cache.mg->solve(x, opt.tolerance, opt.max_iterations, sys.force);
  return {ms.iterations, ms.residual};
}

LinearStats solve_gauss_seidel(const System& sys, std::vector<double>& x, const RelaxOptions& opt,
                               const std::function<void(double)>& report) {
  LinearStats st;
  if (solve_trivial(sys, x)) return st;
  const std::size_t n = sys.fixed.size();
  const double r0 = relative_residual(sys, x);
  st.residual = r0;
  if (!(r0 > opt.tolerance)) return st;
  const double span = std::log(r0 / opt.tolerance);
  while (st.iterations < opt.max_iterations) {
    for (std::size_t i = 0; i < n; ++i) {
      if (sys.fixed[i]) continue;
      double num = sys.f(i), den = 0;
      for (std::size_t e = sys.adj.start[i]; e < sys.adj.start[i + 1]; ++e) {
        const double wj = sys.w(e);
        num += wj * x[static_cast<std::size_t>(sys.adj.nbr[e])];
        den += wj;
      }
      x[i] = num / den;
    }
    ++st.iterations;
    if (st.iterations % kGaussSeidelCheck == 0 || st.iterations == opt.max_iterations) {
      st.residual = relative_residual(sys, x);
      if (st.residual <= opt.tolerance) break;
      if (report) report(std::clamp(std::log(r0 / st.residual) / span, 0.0, 1.0));
    }
  }
  return st;
}

LinearStats solve_with(const System& sys, std::vector<double>& x, const RelaxOptions& opt,
                       MultigridCache& cache, const std::function<void(double)>& report) {
  switch (opt.solver) {
    case RelaxSolver::multigrid:
      return solve_multigrid(sys, x, opt, cache);
    case RelaxSolver::pcg:
      return solve_pcg(sys, x, opt);
    case RelaxSolver::gauss_seidel:
      break;
  }
  return solve_gauss_seidel(sys, x, opt, report);
}

/// The chosen solver, its time added to *seconds (unless null).
LinearStats solve(const System& sys, std::vector<double>& x, const RelaxOptions& opt,
                  MultigridCache& cache, const std::function<void(double)>& report,
                  double* seconds) {
  const auto t0 = std::chrono::steady_clock::now();
  const LinearStats st = solve_with(sys, x, opt, cache, report);
  if (seconds) *seconds += seconds_since(t0);
  return st;
}

double length(const std::array<std::vector<double>, 3>& x, const std::array<std::int32_t, 2>& s) {
  const auto a = static_cast<std::size_t>(s[0]), b = static_cast<std::size_t>(s[1]);
  const double d0 = x[0][a] - x[0][b], d1 = x[1][a] - x[1][b], d2 = x[2][a] - x[2][b];
  return std::sqrt(d0 * d0 + d1 * d1 + d2 * d2);
}

void check_input(const SpringLattice& lattice, const std::vector<Vec3>& value,
                 const std::vector<std::array<bool, 3>>& fixed, const RelaxOptions& opt) {
  const std::size_t n = lattice.masses.size();
  if (value.size() != n)
    throw InputError("relax", "value has " + std::to_string(value.size()) +
                                  " entries, the lattice " + std::to_string(n) + " masses");
  if (fixed.size() != n)
    throw InputError("relax", "fixed has " + std::to_string(fixed.size()) +
                                  " entries, the lattice " + std::to_string(n) + " masses");
  for (const auto& s : lattice.springs)
    if (s[0] < 0 || s[1] < 0 || static_cast<std::size_t>(s[0]) >= n ||
        static_cast<std::size_t>(s[1]) >= n || s[0] == s[1])
      throw InputError("relax", "spring (" + std::to_string(s[0]) + ", " + std::to_string(s[1]) +
                                    ") is not a pair of distinct masses");
  for (std::size_t m = 0; m < n; ++m)
    for (int c = 0; c < 3; ++c)
      if (fixed[m][static_cast<std::size_t>(c)] &&
          !std::isfinite(value[m][static_cast<std::size_t>(c)]))
        throw InputError("relax", "fixed value of mass " + std::to_string(m) + " coordinate " +
                                      std::to_string(c) + " is not finite");
  if (!(opt.tolerance > 0) || !std::isfinite(opt.tolerance))
    throw InputError("relax", "tolerance must be positive");
  if (opt.max_iterations < 1) throw InputError("relax", "max_iterations must be at least 1");
  if (!(opt.cubic_beta >= 0) || !std::isfinite(opt.cubic_beta))
    throw InputError("relax", "cubic_beta must be non-negative");
  if (opt.cubic_iterations < 0) throw InputError("relax", "cubic_iterations must be >= 0");
  if (opt.threads < 0) throw InputError("relax", "threads must be >= 0");
  if (!opt.force.empty()) {
    if (opt.force.size() != n)
      throw InputError("relax", "force has " + std::to_string(opt.force.size()) +
                                    " entries, the lattice " + std::to_string(n) + " masses");
    if (opt.law != SpringLaw::hooke)
      throw InputError("relax", "a force needs Hooke springs (the cubic law has none)");
    for (const Vec3& f : opt.force)
      if (!std::isfinite(f[0]) || !std::isfinite(f[1]) || !std::isfinite(f[2]))
        throw InputError("relax", "forces must be finite");
  }
  if (!opt.spring_weight.empty()) {
    if (opt.spring_weight.size() != lattice.springs.size())
      throw InputError("relax", "spring_weight has " + std::to_string(opt.spring_weight.size()) +
                                    " entries, the lattice " +
                                    std::to_string(lattice.springs.size()) + " springs");
    for (double w : opt.spring_weight)
      if (!(w > 0) || !std::isfinite(w))
        throw InputError("relax", "spring weights must be positive and finite");
  }
}

}  // namespace

RelaxResult relax(const SpringLattice& lattice, const std::vector<Vec3>& value,
                  const std::vector<std::array<bool, 3>>& fixed, const RelaxOptions& opt,
                  const ProgressFn& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  check_input(lattice, value, fixed, opt);
  const std::size_t n = lattice.masses.size();
  RelaxResult res;

  std::array<std::vector<double>, 3> x, load;
  std::array<std::vector<std::uint8_t>, 3> fx;
  for (std::size_t c = 0; c < 3; ++c) {
    x[c].resize(n);
    fx[c].resize(n);
    for (std::size_t m = 0; m < n; ++m) {
      const double v = value[m][c];
      x[c][m] = std::isfinite(v) ? v : 0.0;
      fx[c][m] = fixed[m][c] ? 1 : 0;
    }
    bool any = false;
    for (const Vec3& f : opt.force) any = any || f[c] != 0;
    if (any) {
      load[c].resize(n);
      for (std::size_t m = 0; m < n; ++m) load[c][m] = opt.force[m][c];
    }
  }

  // Islands: components with no mass fixed in some coordinate; pin them at their mean.
  int ncomp = 0;
  const std::vector<std::int32_t> comp = lattice_components(lattice, &ncomp);
  const auto nc = static_cast<std::size_t>(ncomp);
  std::vector<std::uint8_t> island(nc, 0);
  for (std::size_t c = 0; c < 3; ++c) {
    std::vector<std::uint8_t> has_fixed(nc, 0);
    std::vector<double> sum(nc, 0.0);
    std::vector<std::size_t> count(nc, 0);
    for (std::size_t m = 0; m < n; ++m) {
      const auto k = static_cast<std::size_t>(comp[m]);
      has_fixed[k] |= fx[c][m];
      sum[k] += x[c][m];
      ++count[k];
    }
    for (std::size_t m = 0; m < n; ++m) {
      const auto k = static_cast<std::size_t>(comp[m]);
      if (has_fixed[k]) continue;
      island[k] = 1;
      x[c][m] = sum[k] / static_cast<double>(count[k]);
      fx[c][m] = 1;
    }
  }
  for (std::size_t k = 0; k < nc; ++k) res.islands += island[k];
  for (std::size_t m = 0; m < n; ++m)
    if (island[static_cast<std::size_t>(comp[m])])
      res.island_masses.push_back(static_cast<std::int32_t>(m));

  const bool cubic = opt.law == SpringLaw::cubic;
  // Per-spring indices are needed for any weights: IRLS, or a given stiffness.
  const Adjacency adj = build_adjacency(lattice, cubic || !opt.spring_weight.empty());
  const double stages = 3.0 * (1.0 + (cubic ? opt.cubic_iterations : 0));
  double stage = 0;
  auto report = [&](double within) {
    if (progress) progress("relax", std::min(1.0, (stage + within) / stages));
  };
  if (progress) progress("relax", 0.0);

  // Hooke.  Coordinates with the same fixed set and weighting share a multigrid hierarchy and
  // are solved one after the other; different groups (<u, v> and w in step 4) are independent
  // systems, solved on threads of their own when allowed.  Each solve is serial and reads only
  // its own group's data, so the result does not depend on the thread count.
  const std::vector<double>& stiffness = opt.spring_weight;  // empty: all 1
  const std::vector<double> unit;
  auto weighted = [&](std::size_t c) { return opt.weighted_coordinates[c] && !stiffness.empty(); };
  std::vector<std::vector<std::size_t>> groups;
  for (std::size_t c = 0; c < 3; ++c) {
    auto same = [&](const std::vector<std::size_t>& g) {
      return weighted(g[0]) == weighted(c) && fx[g[0]] == fx[c];
    };
    const auto it = std::find_if(groups.begin(), groups.end(), same);
    if (it != groups.end())
      it->push_back(c);
    else
      groups.push_back({c});
  }
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t workers = std::min<std::size_t>(
      groups.size(), opt.threads == 0 ? hw : static_cast<std::size_t>(opt.threads));
  const bool parallel = workers > 1 && opt.solver != RelaxSolver::gauss_seidel;
  std::array<LinearStats, 3> hooke{};
  std::mutex progress_mutex;
  auto solve_group = [&](const std::vector<std::size_t>& group, double* seconds) {
    MultigridCache cache;
    for (std::size_t c : group) {
      // Versions tell the multigrid cache the two weightings apart.
      const System sys{adj,
                       fx[c],
                       weighted(c) ? stiffness : unit,
                       weighted(c) ? 1u : 0u,
                       &lattice.masses,
                       load[c].empty() ? nullptr : &load[c]};
      // Progress within a solve only when serial (reports must come in order).
      const std::function<void(double)> within =
          parallel ? std::function<void(double)>{} : std::function<void(double)>{report};
      hooke[c] = solve(sys, x[c], opt, cache, within, seconds);
      // The groups' threads report here only, one at a time (the stage count is shared too).
      const std::lock_guard lock(progress_mutex);
      ++stage;
      report(0.0);
    }
  };
  if (parallel) {
    const auto t_solve = std::chrono::steady_clock::now();
    std::vector<std::exception_ptr> error(groups.size());
    // Each worker takes the next group when it is free; the weighted group (w in step 4, the
    // slowest to solve) goes first, so that with <u, v> held apart (three groups on two cores)
    // one core solves w while the other solves u and then v.  Which thread solves a group does
    // not change its result.
    std::stable_partition(groups.begin(), groups.end(),
                          [&](const std::vector<std::size_t>& g) { return weighted(g[0]); });
    std::atomic<std::size_t> next{0};
    {
      std::vector<std::jthread> pool;
      for (std::size_t w = 0; w < workers; ++w)
        pool.emplace_back([&] {
          for (std::size_t g = next++; g < groups.size(); g = next++) {
            try {
              solve_group(groups[g], nullptr);  // timed as a whole below
            } catch (...) {
              error[g] = std::current_exception();
            }
          }
        });
    }
    for (const auto& e : error)
      if (e) std::rethrow_exception(e);
    res.solve_seconds += seconds_since(t_solve);
  } else {
    for (const auto& group : groups) solve_group(group, &res.solve_seconds);
  }
  for (const LinearStats& st : hooke) {
    res.iterations += st.iterations;
    res.relative_residual = std::max(res.relative_residual, st.residual);
  }
  MultigridCache cache;  // for the IRLS steps

  // Mixed cubic springs by IRLS.
  if (cubic && !lattice.springs.empty()) {
    double l0 = 0;
    for (const auto& s : lattice.springs) l0 += length(x, s);
    l0 /= static_cast<double>(lattice.springs.size());
    std::vector<double> weight(lattice.springs.size(), 1.0);
    std::uint64_t weight_version = 0;
    auto update_weights = [&] {
      ++weight_version;
      for (std::size_t s = 0; s < weight.size(); ++s) {
        const double l = length(x, lattice.springs[s]);
        weight[s] = (l0 > 0 ? 1.0 + opt.cubic_beta * l * l / (l0 * l0) : 1.0) *
                    (stiffness.empty() ? 1.0 : stiffness[s]);
      }
    };
    auto nonlinear_residual = [&] {
      update_weights();
      double r = 0;
      for (std::size_t c = 0; c < 3; ++c)
        r = std::max(r, relative_residual(System{adj, fx[c], weight, weight_version}, x[c]));
      return r;
    };
    res.relative_residual = nonlinear_residual();
    for (int t = 0; t < opt.cubic_iterations && res.relative_residual > opt.tolerance; ++t) {
      // `weight` holds the weights of the current positions (set by nonlinear_residual).
      for (std::size_t c = 0; c < 3; ++c) {
        std::vector<double> xn = x[c];
        const System sys{adj, fx[c], weight, weight_version, &lattice.masses};
        const LinearStats st = solve(sys, xn, opt, cache, report, &res.solve_seconds);
        res.iterations += st.iterations;
        for (std::size_t m = 0; m < n; ++m)  // fixed values stay bit-exact
          if (!fx[c][m]) x[c][m] = (1.0 - kEta) * x[c][m] + kEta * xn[m];
        ++stage;
        report(0.0);
      }
      res.relative_residual = nonlinear_residual();
    }
  }

  res.x.resize(n);
  for (std::size_t m = 0; m < n; ++m) res.x[m] = {x[0][m], x[1][m], x[2][m]};
  if (progress) progress("relax", 1.0);
  res.seconds = seconds_since(t0);
  return res;
}

}  // namespace strata
