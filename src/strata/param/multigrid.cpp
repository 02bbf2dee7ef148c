// Aggregation multigrid (multigrid.h): the hierarchy (2x2x2 block aggregates split by
// connectivity, Galerkin coarse matrices), the symmetric Gauss-Seidel cycle with a K-cycle
// coarse correction, and the outer flexible CG.
#include "strata/param/multigrid.h"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <utility>

namespace strata {

namespace {

constexpr std::size_t kCoarsest = 800;  ///< solve directly at or below this many unknowns
/// Stop coarsening when a level keeps more than this fraction of its unknowns (a lattice cut
/// into pieces smaller than a block): the next level would cost nearly as much and help little.
constexpr double kMaxCoarseRatio = 0.6;
constexpr std::size_t kMaxLevels = 24;

double dot(const std::vector<double>& a, const std::vector<double>& b) {
  double s = 0;
  for (std::size_t i = 0; i < a.size(); ++i) s += a[i] * b[i];
  return s;
}

/// y = A x.
void multiply(const CsrMatrix& A, const double* x, double* y) {
  const std::size_t n = A.rows();
  for (std::size_t i = 0; i < n; ++i) {
    double s = 0;
    for (std::size_t e = A.start[i]; e < A.start[i + 1]; ++e)
      s += A.val[e] * x[static_cast<std::size_t>(A.col[e])];
    y[i] = s;
  }
}

/// The aggregate of each unknown, and the lattice point of each aggregate (its block).
/// Aggregates are numbered block by block in scan order of the blocks, so the coarse unknowns keep
/// the locality of the fine ones.
std::vector<std::int32_t> aggregate(const CsrMatrix& A, const std::vector<LatticePoint>& point,
                                    std::vector<LatticePoint>& coarse_point) {
  const std::size_t n = A.rows();
  LatticePoint lo{std::numeric_limits<std::int32_t>::max(),
                  std::numeric_limits<std::int32_t>::max(),
                  std::numeric_limits<std::int32_t>::max()};
  LatticePoint hi{0, 0, 0};
  for (const LatticePoint& p : point)
    for (std::size_t a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a] / 2);
      hi[a] = std::max(hi[a], p[a] / 2);
    }
  const auto ext = [&](std::size_t a) { return static_cast<std::size_t>(hi[a] - lo[a]) + 1; };
  std::vector<std::size_t> key(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto b = [&](std::size_t a) { return static_cast<std::size_t>(point[i][a] / 2 - lo[a]); };
    key[i] = b(0) + ext(0) * (b(1) + ext(1) * b(2));
  }
  // Counting sort by block (stable: increasing unknown within a block).
  std::vector<std::uint32_t> bstart(ext(0) * ext(1) * ext(2) + 1, 0);
  for (std::size_t k : key) ++bstart[k + 1];
  for (std::size_t k = 1; k < bstart.size(); ++k) bstart[k] += bstart[k - 1];
  std::vector<std::int32_t> order(n);
  {
    std::vector<std::uint32_t> fill(bstart.begin(), bstart.end() - 1);
    for (std::size_t i = 0; i < n; ++i) order[fill[key[i]]++] = static_cast<std::int32_t>(i);
  }
  std::vector<std::int32_t> agg(n, -1);
  std::vector<std::int32_t> stack;
  std::int32_t nc = 0;
  for (const std::int32_t u : order) {
    const auto su = static_cast<std::size_t>(u);
    if (agg[su] >= 0) continue;
    // A new aggregate: the component of u in the graph restricted to u's block.
    agg[su] = nc;
    coarse_point.push_back({point[su][0] / 2, point[su][1] / 2, point[su][2] / 2});
    stack.assign(1, u);
    while (!stack.empty()) {
      const auto v = static_cast<std::size_t>(stack.back());
      stack.pop_back();
      for (std::size_t e = A.start[v]; e < A.start[v + 1]; ++e) {
        const auto j = static_cast<std::size_t>(A.col[e]);
        if (agg[j] >= 0 || key[j] != key[v]) continue;
        agg[j] = nc;
        stack.push_back(A.col[e]);
      }
    }
    ++nc;
  }
  return agg;
}

/// P^T A P for the piecewise-constant prolongation of `agg`: entry (I, J) sums a_ij over i in I,
/// j in J (so the diagonal sums the aggregate's diagonal and internal couplings).  Summed in a
/// fixed order: members of I increasing, their row entries in column order.
CsrMatrix galerkin(const CsrMatrix& A, const std::vector<std::int32_t>& agg, std::size_t nc) {
  const std::size_t n = A.rows();
  std::vector<std::size_t> mstart(nc + 1, 0);
  for (std::int32_t a : agg) ++mstart[static_cast<std::size_t>(a) + 1];
  for (std::size_t k = 1; k <= nc; ++k) mstart[k] += mstart[k - 1];
  std::vector<std::int32_t> member(n);
  {
    std::vector<std::size_t> fill(mstart.begin(), mstart.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      member[fill[static_cast<std::size_t>(agg[i])]++] = static_cast<std::int32_t>(i);
  }
  CsrMatrix C;
  C.start.reserve(nc + 1);
  C.col.reserve(A.col.size() / 4);
  C.val.reserve(A.col.size() / 4);
  constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
  std::vector<std::size_t> where(nc, kNone);
  for (std::size_t I = 0; I < nc; ++I) {
    const std::size_t row = C.col.size();
    for (std::size_t m = mstart[I]; m < mstart[I + 1]; ++m) {
      const auto i = static_cast<std::size_t>(member[m]);
      for (std::size_t e = A.start[i]; e < A.start[i + 1]; ++e) {
        const auto J = static_cast<std::size_t>(agg[static_cast<std::size_t>(A.col[e])]);
        if (where[J] == kNone) {
          where[J] = C.col.size();
          C.col.push_back(static_cast<std::int32_t>(J));
          C.val.push_back(A.val[e]);
        } else {
          C.val[where[J]] += A.val[e];
        }
      }
    }
    // Columns in increasing order (insertion sort: a row has at most 19 entries).
    for (std::size_t e = row + 1; e < C.col.size(); ++e)
      for (std::size_t f = e; f > row && C.col[f - 1] > C.col[f]; --f) {
        std::swap(C.col[f - 1], C.col[f]);
        std::swap(C.val[f - 1], C.val[f]);
      }
    for (std::size_t e = row; e < C.col.size(); ++e)
      where[static_cast<std::size_t>(C.col[e])] = kNone;
    C.start.push_back(C.col.size());
  }
  return C;
}

}  // namespace

struct AggregationMultigrid::Impl {
  struct Level {
    CsrMatrix A;
    std::vector<std::size_t> diag;  ///< index of each row's diagonal entry
    std::vector<double> inv_diag;
    std::vector<std::int32_t> agg;       ///< unknown -> next level's unknown (not on the coarsest)
    std::vector<double> rc, ec;          ///< the next level's right-hand side and correction
    std::vector<double> c, v, r2, d, w;  ///< K-cycle work on this level
  };
  std::vector<Level> level;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> direct;
  Eigen::VectorXd direct_b, direct_x;
  std::vector<double> res, z, p, q;  ///< outer flexible CG

  void add_level(CsrMatrix A) {
    Level L;
    L.A = std::move(A);
    const std::size_t n = L.A.rows();
    L.diag.resize(n);
    L.inv_diag.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      std::size_t e = L.A.start[i];
      while (static_cast<std::size_t>(L.A.col[e]) != i) ++e;
      L.diag[i] = e;
      L.inv_diag[i] = 1.0 / L.A.val[e];
    }
    level.push_back(std::move(L));
  }

  void factor_coarsest() {
    const CsrMatrix& A = level.back().A;
    const auto n = static_cast<Eigen::Index>(A.rows());
    // Symmetric, so the compressed rows are also the compressed columns.
    Eigen::SparseMatrix<double> M(n, n);
    M.resizeNonZeros(static_cast<Eigen::Index>(A.col.size()));
    for (std::size_t i = 0; i <= A.rows(); ++i) M.outerIndexPtr()[i] = static_cast<int>(A.start[i]);
    std::copy(A.col.begin(), A.col.end(), M.innerIndexPtr());
    std::copy(A.val.begin(), A.val.end(), M.valuePtr());
    direct.compute(M);
    direct_b.resize(n);
    direct_x.resize(n);
  }

  void solve_coarsest(const double* b, double* x) {
    const auto n = direct_b.size();
    std::copy(b, b + n, direct_b.data());
    direct_x = direct.solve(direct_b);
    std::copy(direct_x.data(), direct_x.data() + n, x);
  }

  /// One forward Gauss-Seidel sweep on A x = r from x = 0, and the restriction of its residual
  /// into L.rc.  After the sweep, row j's residual is -sum over k > j of a_jk x_k, so it is
  /// scattered from the lower triangle of the later rows as they are swept: the upper triangle is
  /// never read.
  static void presmooth(Level& L, const double* r, double* x) {
    const CsrMatrix& A = L.A;
    std::fill(L.rc.begin(), L.rc.end(), 0.0);
    const std::size_t n = A.rows();
    for (std::size_t i = 0; i < n; ++i) {
      double s = r[i];
      for (std::size_t e = A.start[i]; e < L.diag[i]; ++e)
        s -= A.val[e] * x[static_cast<std::size_t>(A.col[e])];
      const double xi = s * L.inv_diag[i];
      x[i] = xi;
      for (std::size_t e = A.start[i]; e < L.diag[i]; ++e)
        L.rc[static_cast<std::size_t>(L.agg[static_cast<std::size_t>(A.col[e])])] -= A.val[e] * xi;
    }
  }

  /// x += P ec, then one backward Gauss-Seidel sweep (the transpose of the pre-smoother, so the
  /// cycle is symmetric).
  static void postsmooth(const Level& L, const double* r, double* x) {
    const CsrMatrix& A = L.A;
    const std::size_t n = A.rows();
    for (std::size_t i = 0; i < n; ++i) x[i] += L.ec[static_cast<std::size_t>(L.agg[i])];
    for (std::size_t i = n; i-- > 0;) {
      double s = r[i];
      for (std::size_t e = A.start[i]; e < A.start[i + 1]; ++e)
        if (e != L.diag[i]) s -= A.val[e] * x[static_cast<std::size_t>(A.col[e])];
      x[i] = s * L.inv_diag[i];
    }
  }

  /// x = B_l r: the cycle of level l.
  void cycle(std::size_t l, const double* r, double* x) {
    if (l + 1 == level.size()) {
      solve_coarsest(r, x);
      return;
    }
    Level& L = level[l];
    presmooth(L, r, x);
    if (l + 2 == level.size())
      solve_coarsest(L.rc.data(), L.ec.data());
    else
      kcycle(l + 1, L.rc.data(), L.ec.data());
    postsmooth(L, r, x);
  }

  /// x ~ A_l^{-1} r by two steps of flexible CG preconditioned by B_l, from x = 0.
  void kcycle(std::size_t l, const double* r, double* x) {
    Level& L = level[l];
    const std::size_t n = L.A.rows();
    cycle(l, r, L.c.data());
    multiply(L.A, L.c.data(), L.v.data());
    double rho1 = 0, alpha1 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      rho1 += L.c[i] * L.v[i];
      alpha1 += L.c[i] * r[i];
    }
    if (!(rho1 > 0)) {
      std::fill(x, x + n, 0.0);
      return;
    }
    const double a1 = alpha1 / rho1;
    for (std::size_t i = 0; i < n; ++i) L.r2[i] = r[i] - a1 * L.v[i];
    cycle(l, L.r2.data(), L.d.data());
    multiply(L.A, L.d.data(), L.w.data());
    double gamma = 0, beta = 0, alpha2 = 0;
    for (std::size_t i = 0; i < n; ++i) {
      gamma += L.d[i] * L.v[i];
      beta += L.d[i] * L.w[i];
      alpha2 += L.d[i] * L.r2[i];
    }
    const double rho2 = beta - gamma * gamma / rho1;
    if (!(rho2 > 0)) {
      for (std::size_t i = 0; i < n; ++i) x[i] = a1 * L.c[i];
      return;
    }
    const double a2 = alpha2 / rho2;
    const double ac = a1 - gamma * a2 / rho1;
    for (std::size_t i = 0; i < n; ++i) x[i] = ac * L.c[i] + a2 * L.d[i];
  }

  void residual(const std::vector<double>& b, const std::vector<double>& x) {
    multiply(level[0].A, x.data(), res.data());
    for (std::size_t i = 0; i < res.size(); ++i) res[i] = b[i] - res[i];
  }
};

AggregationMultigrid::AggregationMultigrid(CsrMatrix A, std::vector<LatticePoint> point)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.add_level(std::move(A));
  while (m.level.size() < kMaxLevels && m.level.back().A.rows() > kCoarsest) {
    Impl::Level& L = m.level.back();
    std::vector<LatticePoint> coarse_point;
    std::vector<std::int32_t> agg = aggregate(L.A, point, coarse_point);
    const std::size_t nc = coarse_point.size();
    if (static_cast<double>(nc) > kMaxCoarseRatio * static_cast<double>(L.A.rows())) break;
    CsrMatrix C = galerkin(L.A, agg, nc);
    L.agg = std::move(agg);
    L.rc.resize(nc);
    L.ec.resize(nc);
    point = std::move(coarse_point);
    m.add_level(std::move(C));
  }
  for (std::size_t l = 1; l + 1 < m.level.size(); ++l) {
    Impl::Level& L = m.level[l];
    const std::size_t n = L.A.rows();
    for (auto* v : {&L.c, &L.v, &L.r2, &L.d, &L.w}) v->resize(n);
  }
  m.factor_coarsest();
  const std::size_t n = m.level[0].A.rows();
  for (auto* v : {&m.res, &m.z, &m.p, &m.q}) v->resize(n);
}

AggregationMultigrid::~AggregationMultigrid() = default;
AggregationMultigrid::AggregationMultigrid(AggregationMultigrid&&) noexcept = default;
AggregationMultigrid& AggregationMultigrid::operator=(AggregationMultigrid&&) noexcept = default;

std::size_t AggregationMultigrid::levels() const { return impl_->level.size(); }

std::size_t AggregationMultigrid::unknowns(std::size_t level) const {
  return impl_->level.at(level).A.rows();
}

double AggregationMultigrid::operator_complexity() const {
  double total = 0;
  for (const auto& L : impl_->level) total += static_cast<double>(L.A.col.size());
  return total / static_cast<double>(std::max<std::size_t>(1, impl_->level[0].A.col.size()));
}

MultigridStats AggregationMultigrid::solve(const std::vector<double>& b, std::vector<double>& x,
                                           double tolerance, int max_iterations) {
  Impl& m = *impl_;
  const CsrMatrix& A = m.level[0].A;
  const std::size_t n = A.rows();
  std::vector<double>&r = m.res, &z = m.z, &p = m.p, &q = m.q;
  const double nb = std::sqrt(dot(b, b));
  const double scale = nb > 0 ? nb : 1.0;
  const double target = tolerance * scale;
  MultigridStats st;
  m.residual(b, x);
  double rn = std::sqrt(dot(r, r));
  bool restart = true;
  while (rn > target && st.iterations < max_iterations) {
    m.cycle(0, r.data(), z.data());
    if (restart) {
      p = z;
    } else {
      // Flexible CG: make the new direction A-orthogonal to the last one (q = A p).
      const double beta = -dot(z, q) / dot(p, q);
      for (std::size_t i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
    }
    restart = false;
    multiply(A, p.data(), q.data());
    const double pq = dot(p, q);
    if (!(pq > 0)) break;
    const double alpha = dot(p, r) / pq;
    double rr = 0;
    for (std::size_t i = 0; i < n; ++i) {
      x[i] += alpha * p[i];
      r[i] -= alpha * q[i];
      rr += r[i] * r[i];
    }
    ++st.iterations;
    rn = std::sqrt(rr);
    if (rn <= target) {
      // The recursive residual drifts from the true one: confirm, and go on from the true one
      // (restarting the directions) if it is not yet met.
      m.residual(b, x);
      rn = std::sqrt(dot(r, r));
      restart = true;
    }
  }
  st.residual = rn / scale;
  return st;
}

}  // namespace strata
