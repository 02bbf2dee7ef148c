// Aggregation multigrid (multigrid.h): the hierarchy (2x2x2 block aggregates split by
// connectivity, Galerkin coarse matrices), the symmetric Gauss-Seidel cycle with a K-cycle
// coarse correction, and the outer flexible CG.
#include "strata/param/multigrid.h"

#include <Eigen/Sparse>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <utility>

namespace strata {

namespace {

constexpr std::size_t kCoarsest = 800;  ///< solve directly at or below this many unknowns
/// Stop coarsening when a level keeps more than this fraction of its unknowns (a lattice cut
/// into pieces smaller than a block): the next level would cost nearly as much and help little.
/// Only while the direct solve is affordable, though: a larger level coarsens on regardless
/// (the blocks double in size with every level, so the pieces merge eventually).
constexpr double kMaxCoarseRatio = 0.6;
constexpr std::size_t kMaxDirect = 20000;
constexpr std::size_t kMaxLevels = 24;

using Point = std::array<std::int32_t, 3>;

/// Where a level's off-diagonal values come from: all -1 (the finest level of a Hooke lattice),
/// stored per entry (coarse levels), or -weight[spring[e]] (the finest level of a weighted one).
enum class Values { unit, entry, spring };

/// A level's matrix as the solver reads it: the diagonal apart, the off-diagonal entries in
/// compressed rows (columns increasing).  The finest level points into the lattice's adjacency
/// and has rows of fixed masses (zero diagonal and inverse diagonal: never changed) and entries
/// to them (their values multiply zeros in every correction); coarse levels own their storage
/// (the pointers stay valid when an Operator is moved: a moved vector keeps its buffer).
struct Operator {
  const std::size_t* start = nullptr;
  const std::int32_t* col = nullptr;
  const float* val = nullptr;
  const std::int32_t* spring = nullptr;
  const double* weight = nullptr;
  Values values = Values::entry;
  std::vector<double> diag;  ///< empty for unit values: the diagonal is the row's length
  std::vector<double> inv_diag;
  std::vector<std::size_t> own_start;
  std::vector<std::int32_t> own_col;
  std::vector<float> own_val;
  std::size_t rows() const { return inv_diag.size(); }
};

template <Values V>
double offdiag(const Operator& A, std::size_t e) {
  if constexpr (V == Values::unit)
    return -1.0;
  else if constexpr (V == Values::entry)
    return static_cast<double>(A.val[e]);
  else
    return -A.weight[A.spring[e]];
}

template <Values V>
double diagonal(const Operator& A, std::size_t i) {
  if constexpr (V == Values::unit)
    return A.inv_diag[i] == 0 ? 0.0 : static_cast<double>(A.start[i + 1] - A.start[i]);
  else
    return A.diag[i];
}

/// Calls f.template operator()<V>() for the operator's kind of values (kernels are instantiated
/// for each, so the inner loops have no branch on it).
template <class F>
decltype(auto) dispatch(const Operator& A, F&& f) {
  switch (A.values) {
    case Values::unit:
      return f.template operator()<Values::unit>();
    case Values::spring:
      return f.template operator()<Values::spring>();
    case Values::entry:
      break;
  }
  return f.template operator()<Values::entry>();
}

/// The diagonal of a weighted finest level, from the current weights.
void weigh_diagonal(Operator& A, const std::vector<std::uint8_t>& fixed) {
  for (std::size_t i = 0; i < A.rows(); ++i) {
    if (fixed[i]) continue;
    double d = 0;
    for (std::size_t e = A.start[i]; e < A.start[i + 1]; ++e) d -= offdiag<Values::spring>(A, e);
    A.diag[i] = d;
    A.inv_diag[i] = 1.0 / d;
  }
}

/// The finest level, on the lattice's arrays.
Operator lattice_operator(const LatticeLaplacian& lat) {
  Operator A;
  A.start = lat.start->data();
  A.col = lat.nbr->data();
  A.spring = lat.spring->data();
  A.values = lat.weight->empty() ? Values::unit : Values::spring;
  A.weight = lat.weight->data();
  const std::size_t n = lat.fixed->size();
  A.inv_diag.assign(n, 0.0);
  if (A.values == Values::unit) {
    for (std::size_t i = 0; i < n; ++i)
      if (!(*lat.fixed)[i]) A.inv_diag[i] = 1.0 / static_cast<double>(A.start[i + 1] - A.start[i]);
    return A;
  }
  A.diag.assign(n, 0.0);
  weigh_diagonal(A, *lat.fixed);
  return A;
}

/// Does nothing with a row's result (the kernels below take a callback per row, so that dot
/// products of the result ride on the kernel's pass instead of passes of their own).
struct NoRow {
  void operator()(std::size_t, double) const {}
};

/// y = A x on the rows that are not fixed; 0 on the fixed ones.  Calls row(i, y_i) for each row
/// in increasing order.
template <class Row = NoRow>
void multiply(const Operator& A, const double* x, double* y, Row&& row = {}) {
  dispatch(A, [&]<Values V>() {
    const std::size_t n = A.rows();
    for (std::size_t i = 0; i < n; ++i) {
      double s = 0;
      if (A.inv_diag[i] != 0) {
        s = diagonal<V>(A, i) * x[i];
        for (std::size_t e = A.start[i]; e < A.start[i + 1]; ++e)
          s += offdiag<V>(A, e) * x[A.col[e]];
      }
      y[i] = s;
      row(i, s);
    }
  });
}

/// One forward Gauss-Seidel sweep on A x = r from x = 0, and the restriction of its residual
/// into rc (rc[agg] of a fixed mass is a discarded slot).  After the sweep, row j's residual is
/// -sum over k > j of a_jk x_k, so it is scattered from the lower triangle of the later rows as
/// they are swept: the upper triangle is never read.
void presmooth(const Operator& A, const std::int32_t* agg, const double* r, double* x, double* rc) {
  dispatch(A, [&]<Values V>() {
    const std::size_t n = A.rows();
    for (std::size_t i = 0; i < n; ++i) {
      const auto row = static_cast<std::int32_t>(i);
      std::size_t e1 = A.start[i];
      double s = r[i];
      for (; e1 < A.start[i + 1] && A.col[e1] < row; ++e1) s -= offdiag<V>(A, e1) * x[A.col[e1]];
      const double xi = s * A.inv_diag[i];
      x[i] = xi;
      for (std::size_t e = A.start[i]; e < e1; ++e) rc[agg[A.col[e]]] -= offdiag<V>(A, e) * xi;
    }
  });
}

/// x += P ec, then one backward Gauss-Seidel sweep (the transpose of the pre-smoother, so the
/// cycle is symmetric).  Calls row(i, x_i) for each row as it is swept (decreasing order).
template <class Row = NoRow>
void postsmooth(const Operator& A, const std::int32_t* agg, const double* ec, const double* r,
                double* x, Row&& row = {}) {
  dispatch(A, [&]<Values V>() {
    const std::size_t n = A.rows();
    for (std::size_t i = 0; i < n; ++i) x[i] += ec[agg[i]];
    for (std::size_t i = n; i-- > 0;) {
      double s = r[i];
      for (std::size_t e = A.start[i]; e < A.start[i + 1]; ++e) s -= offdiag<V>(A, e) * x[A.col[e]];
      x[i] = s * A.inv_diag[i];
      row(i, x[i]);
    }
  });
}

/// The aggregate of each unknown (fixed ones: the discarded slot, numbered after the last
/// aggregate), and the lattice point of each aggregate (its block).  Aggregates are numbered block
/// by block in scan order of the blocks, so the coarse unknowns keep the locality of the fine
/// ones.
/// point(i): the lattice point of unknown i.
template <class PointOf>
std::vector<std::int32_t> aggregate(const Operator& A, const PointOf& point,
                                    std::vector<Point>& coarse_point) {
  const std::size_t n = A.rows();
  constexpr std::int32_t kFree = -1, kFixed = -2;
  std::vector<std::int32_t> agg(n, kFree);
  Point lo{std::numeric_limits<std::int32_t>::max(), std::numeric_limits<std::int32_t>::max(),
           std::numeric_limits<std::int32_t>::max()};
  Point hi{0, 0, 0};
  for (std::size_t i = 0; i < n; ++i) {
    if (A.inv_diag[i] == 0) agg[i] = kFixed;
    const Point p = point(i);
    for (std::size_t a = 0; a < 3; ++a) {
      lo[a] = std::min(lo[a], p[a] / 2);
      hi[a] = std::max(hi[a], p[a] / 2);
    }
  }
  const auto ext = [&](std::size_t a) { return static_cast<std::size_t>(hi[a] - lo[a]) + 1; };
  // Block keys in 32 bits: blocks of at most 2^32 (grids up to 3200^3).
  std::vector<std::uint32_t> key(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Point p = point(i);
    const auto b = [&](std::size_t a) { return static_cast<std::size_t>(p[a] / 2 - lo[a]); };
    key[i] = static_cast<std::uint32_t>(b(0) + ext(0) * (b(1) + ext(1) * b(2)));
  }
  // Counting sort by block (stable: increasing unknown within a block).
  std::vector<std::uint32_t> bstart(ext(0) * ext(1) * ext(2) + 1, 0);
  for (std::size_t k : key) ++bstart[k + 1];
  for (std::size_t k = 1; k < bstart.size(); ++k) bstart[k] += bstart[k - 1];
  std::vector<std::int32_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[bstart[key[i]]++] = static_cast<std::int32_t>(i);
  std::vector<std::int32_t> stack;
  std::int32_t nc = 0;
  for (const std::int32_t u : order) {
    const auto su = static_cast<std::size_t>(u);
    if (agg[su] != kFree) continue;
    // A new aggregate: the component of u in the graph restricted to u's block.
    agg[su] = nc;
    const Point p = point(su);
    coarse_point.push_back({p[0] / 2, p[1] / 2, p[2] / 2});
    stack.assign(1, u);
    while (!stack.empty()) {
      const auto v = static_cast<std::size_t>(stack.back());
      stack.pop_back();
      for (std::size_t e = A.start[v]; e < A.start[v + 1]; ++e) {
        const auto j = static_cast<std::size_t>(A.col[e]);
        if (agg[j] != kFree || key[j] != key[v]) continue;
        agg[j] = nc;
        stack.push_back(A.col[e]);
      }
    }
    ++nc;
  }
  for (std::int32_t& a : agg)
    if (a == kFixed) a = nc;
  return agg;
}

/// P^T A P for the piecewise-constant prolongation of `agg`: entry (I, J) sums a_ij over i in I,
/// j in J (so the diagonal sums the aggregate's diagonal and internal couplings); entries to
/// fixed masses (J = nc) are left out.  Summed in double, in a fixed order (members of I
/// increasing, each one's diagonal, then its row in column order); the off-diagonal values are
/// then kept in single precision: coarse levels only precondition, their reads are most of a
/// cycle's memory traffic after the finest level's, and Hooke lattices' coarse values are
/// integers, exact in a float.
Operator galerkin(const Operator& A, const std::vector<std::int32_t>& agg, std::size_t nc) {
  const std::size_t n = A.rows();
  std::vector<std::size_t> mstart(nc + 2, 0);
  for (std::int32_t a : agg) ++mstart[static_cast<std::size_t>(a) + 1];
  for (std::size_t k = 1; k < mstart.size(); ++k) mstart[k] += mstart[k - 1];
  std::vector<std::int32_t> member(n);
  {
    std::vector<std::size_t> fill(mstart.begin(), mstart.end() - 1);
    for (std::size_t i = 0; i < n; ++i)
      member[fill[static_cast<std::size_t>(agg[i])]++] = static_cast<std::int32_t>(i);
  }
  Operator C;
  C.diag.assign(nc, 0.0);
  C.inv_diag.resize(nc);
  C.own_start.reserve(nc + 1);
  C.own_start.push_back(0);
  C.own_col.reserve(nc * 18);
  C.own_val.reserve(nc * 18);
  constexpr std::size_t kNone = std::numeric_limits<std::size_t>::max();
  std::vector<std::size_t> where(nc + 1, kNone);
  std::vector<std::pair<std::int32_t, double>> row;  // one coarse row's off-diagonal entries
  dispatch(A, [&]<Values V>() {
    for (std::size_t I = 0; I < nc; ++I) {
      row.clear();
      double d = 0;
      for (std::size_t m = mstart[I]; m < mstart[I + 1]; ++m) {
        const auto i = static_cast<std::size_t>(member[m]);
        d += diagonal<V>(A, i);
        for (std::size_t e = A.start[i]; e < A.start[i + 1]; ++e) {
          const auto J = static_cast<std::size_t>(agg[static_cast<std::size_t>(A.col[e])]);
          if (J == I) {
            d += offdiag<V>(A, e);
          } else if (J != nc) {
            if (where[J] == kNone) {
              where[J] = row.size();
              row.emplace_back(static_cast<std::int32_t>(J), 0.0);
            }
            row[where[J]].second += offdiag<V>(A, e);
          }
        }
      }
      // Columns in increasing order (insertion sort: a row has about 18 entries).
      for (std::size_t e = 1; e < row.size(); ++e)
        for (std::size_t f = e; f > 0 && row[f - 1].first > row[f].first; --f)
          std::swap(row[f - 1], row[f]);
      for (const auto& [J, v] : row) {
        where[static_cast<std::size_t>(J)] = kNone;
        C.own_col.push_back(J);
        C.own_val.push_back(static_cast<float>(v));
      }
      C.own_start.push_back(C.own_col.size());
      C.diag[I] = d;
      C.inv_diag[I] = 1.0 / d;
    }
  });
  C.start = C.own_start.data();
  C.col = C.own_col.data();
  C.val = C.own_val.data();
  C.values = Values::entry;
  return C;
}

}  // namespace

struct AggregationMultigrid::Impl {
  struct Level {
    Operator A;
    std::vector<std::int32_t> agg;       ///< unknown -> next level's unknown (not on the coarsest)
    std::vector<double> rc, ec;          ///< the next level's right-hand side and correction
    std::vector<double> c, v, r2, d, w;  ///< K-cycle work on this level
  };
  LatticeLaplacian lattice;
  std::vector<Level> level;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> direct;
  Eigen::VectorXd direct_b, direct_x;
  std::vector<double> res, z, p, q;  ///< outer flexible CG

  void factor_coarsest() {
    const Operator& A = level.back().A;
    const std::size_t n = A.rows();
    std::vector<Eigen::Triplet<double>> t;
    dispatch(A, [&]<Values V>() {
      for (std::size_t i = 0; i < n; ++i) {
        const auto ii = static_cast<int>(i);
        // A fixed mass (only where the finest level is the coarsest): the identity row.
        t.emplace_back(ii, ii, A.inv_diag[i] == 0 ? 1.0 : diagonal<V>(A, i));
        if (A.inv_diag[i] == 0) continue;
        for (std::size_t e = A.start[i]; e < A.start[i + 1]; ++e)
          if (A.inv_diag[static_cast<std::size_t>(A.col[e])] != 0)
            t.emplace_back(ii, A.col[e], offdiag<V>(A, e));
      }
    });
    Eigen::SparseMatrix<double> M(static_cast<Eigen::Index>(n), static_cast<Eigen::Index>(n));
    M.setFromTriplets(t.begin(), t.end());
    direct.compute(M);
    direct_b.resize(static_cast<Eigen::Index>(n));
    direct_x.resize(static_cast<Eigen::Index>(n));
  }

  void solve_coarsest(const double* b, double* x) {
    const auto n = direct_b.size();
    std::copy(b, b + n, direct_b.data());
    direct_x = direct.solve(direct_b);
    std::copy(direct_x.data(), direct_x.data() + n, x);
  }

  /// x = B_l r: the cycle of level l; row(i, x_i) as each entry of x is final.
  template <class Row = NoRow>
  void cycle(std::size_t l, const double* r, double* x, Row&& row = {}) {
    if (l + 1 == level.size()) {
      solve_coarsest(r, x);
      for (std::size_t i = 0; i < level[l].A.rows(); ++i) row(i, x[i]);
      return;
    }
    Level& L = level[l];
    std::fill(L.rc.begin(), L.rc.end(), 0.0);
    presmooth(L.A, L.agg.data(), r, x, L.rc.data());
    if (l + 2 == level.size())
      solve_coarsest(L.rc.data(), L.ec.data());
    else
      kcycle(l + 1, L.rc.data(), L.ec.data());
    postsmooth(L.A, L.agg.data(), L.ec.data(), r, x, row);
  }

  /// x ~ A_l^{-1} r by two steps of flexible CG preconditioned by B_l, from x = 0.
  void kcycle(std::size_t l, const double* r, double* x) {
    Level& L = level[l];
    const std::size_t n = L.A.rows();
    double rho1 = 0, alpha1 = 0;
    cycle(l, r, L.c.data(), [&](std::size_t i, double c) { alpha1 += c * r[i]; });
    multiply(L.A, L.c.data(), L.v.data(), [&](std::size_t i, double v) { rho1 += L.c[i] * v; });
    if (!(rho1 > 0)) {
      std::fill(x, x + n, 0.0);
      return;
    }
    const double a1 = alpha1 / rho1;
    for (std::size_t i = 0; i < n; ++i) L.r2[i] = r[i] - a1 * L.v[i];
    double gamma = 0, beta = 0, alpha2 = 0;
    cycle(l, L.r2.data(), L.d.data(), [&](std::size_t i, double d) {
      gamma += d * L.v[i];
      alpha2 += d * L.r2[i];
    });
    multiply(L.A, L.d.data(), L.w.data(), [&](std::size_t i, double w) { beta += L.d[i] * w; });
    const double rho2 = beta - gamma * gamma / rho1;
    if (!(rho2 > 0)) {
      for (std::size_t i = 0; i < n; ++i) x[i] = a1 * L.c[i];
      return;
    }
    const double a2 = alpha2 / rho2;
    const double ac = a1 - gamma * a2 / rho1;
    for (std::size_t i = 0; i < n; ++i) x[i] = ac * L.c[i] + a2 * L.d[i];
  }

  /// res = -A x on the free masses (the force on each; the fixed values of x enter here).
  /// Returns |res|.
  double residual(const std::vector<double>& x, const std::vector<double>* force) {
    double rr = 0;
    multiply(level[0].A, x.data(), res.data(), [&](std::size_t i, double v) {
      res[i] = (force && level[0].A.inv_diag[i] != 0 ? (*force)[i] : 0.0) - v;
      rr += res[i] * res[i];
    });
    return std::sqrt(rr);
  }

  /// |b| = |L_fb x_b|: the pull of the fixed values on the free masses.
  double load(const std::vector<double>& x, const std::vector<double>* force) const {
    const Operator& A = level[0].A;
    double bb = 0;
    dispatch(A, [&]<Values V>() {
      for (std::size_t i = 0; i < A.rows(); ++i) {
        if (A.inv_diag[i] == 0) continue;
        double b = force ? (*force)[i] : 0.0;
        for (std::size_t e = A.start[i]; e < A.start[i + 1]; ++e)
          if (A.inv_diag[static_cast<std::size_t>(A.col[e])] == 0)
            b -= offdiag<V>(A, e) * x[A.col[e]];
        bb += b * b;
      }
    });
    return std::sqrt(bb);
  }
};

AggregationMultigrid::AggregationMultigrid(const LatticeLaplacian& lattice)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.lattice = lattice;
  std::vector<Point> point;  // of the coarse unknowns of the last level
  const auto fine_point = [&](std::size_t i) {
    const Index3& v = (*lattice.point)[i];
    return Point{static_cast<std::int32_t>(v[0]), static_cast<std::int32_t>(v[1]),
                 static_cast<std::int32_t>(v[2])};
  };
  const auto coarse_point_of = [&](std::size_t i) { return point[i]; };
  m.level.push_back({lattice_operator(lattice), {}, {}, {}, {}, {}, {}, {}, {}});
  std::size_t free = 0;
  for (double d : m.level[0].A.inv_diag) free += d != 0;
  while (m.level.size() < kMaxLevels && free > kCoarsest) {
    Impl::Level& L = m.level.back();
    std::vector<Point> coarse_point;
    std::vector<std::int32_t> agg = m.level.size() == 1
                                        ? aggregate(L.A, fine_point, coarse_point)
                                        : aggregate(L.A, coarse_point_of, coarse_point);
    const std::size_t nc = coarse_point.size();
    const bool poor = static_cast<double>(nc) > kMaxCoarseRatio * static_cast<double>(free);
    // No aggregate of two at all: no spring inside any block (isolated free masses), left to
    // the direct solve, which such a matrix costs little.
    if (nc == free || (poor && free <= kMaxDirect)) break;
    Operator C = galerkin(L.A, agg, nc);
    L.agg = std::move(agg);
    L.rc.resize(nc + 1);  // + the discarded slot of the fixed masses
    L.ec.assign(nc + 1, 0.0);
    point = std::move(coarse_point);
    free = nc;
    m.level.push_back({std::move(C), {}, {}, {}, {}, {}, {}, {}, {}});
  }
  for (std::size_t l = 1; l + 1 < m.level.size(); ++l) {
    Impl::Level& L = m.level[l];
    for (auto* v : {&L.c, &L.v, &L.r2, &L.d, &L.w}) v->resize(L.A.rows());
  }
  m.factor_coarsest();
  for (auto* v : {&m.res, &m.z, &m.p, &m.q}) v->resize(m.level[0].A.rows());
}

AggregationMultigrid::~AggregationMultigrid() = default;
AggregationMultigrid::AggregationMultigrid(AggregationMultigrid&&) noexcept = default;
AggregationMultigrid& AggregationMultigrid::operator=(AggregationMultigrid&&) noexcept = default;

void AggregationMultigrid::reweigh() {
  Operator& A = impl_->level[0].A;
  if (A.values == Values::spring && impl_->level.size() > 1)
    weigh_diagonal(A, *impl_->lattice.fixed);
  else
    *this = AggregationMultigrid(impl_->lattice);
}

std::size_t AggregationMultigrid::levels() const { return impl_->level.size(); }

std::size_t AggregationMultigrid::unknowns(std::size_t level) const {
  return impl_->level.at(level).A.rows();
}

MultigridStats AggregationMultigrid::solve(std::vector<double>& x, double tolerance,
                                           int max_iterations, const std::vector<double>* force) {
  Impl& m = *impl_;
  const Operator& A = m.level[0].A;
  const std::size_t n = A.rows();
  std::vector<double>&r = m.res, &z = m.z, &p = m.p, &q = m.q;
  MultigridStats st;
  const double scale = m.load(x, force);
  if (scale == 0) {  // b = 0: the solution is x_f = 0 exactly
    for (std::size_t i = 0; i < n; ++i)
      if (A.inv_diag[i] != 0) x[i] = 0;
    return st;
  }
  const double target = tolerance * scale;
  double rn = m.residual(x, force);
  bool exact = true;  // rn is the true residual, not the recursive one
  bool restart = true;
  double pq = 0;
  while (rn > target && st.iterations < max_iterations) {
    double zq = 0;
    m.cycle(0, r.data(), z.data(), [&](std::size_t i, double zi) { zq += zi * q[i]; });
    if (restart) {
      p = z;
    } else {
      // Flexible CG: make the new direction A-orthogonal to the last one (q = A p, pq = p.q).
      const double beta = -zq / pq;
      for (std::size_t i = 0; i < n; ++i) p[i] = z[i] + beta * p[i];
    }
    restart = false;
    double pr = 0;
    pq = 0;
    multiply(A, p.data(), q.data(), [&](std::size_t i, double qi) {
      pq += p[i] * qi;
      pr += p[i] * r[i];
    });
    if (!(pq > 0)) break;
    const double alpha = pr / pq;
    double rr = 0;
    for (std::size_t i = 0; i < n; ++i) {
      if (A.inv_diag[i] != 0) x[i] += alpha * p[i];  // the fixed values stay bit-exact
      r[i] -= alpha * q[i];
      rr += r[i] * r[i];
    }
    ++st.iterations;
    rn = std::sqrt(rr);
    exact = false;
    if (rn <= target) {
      // The recursive residual drifts from the true one: confirm, and go on from the true one
      // (restarting the directions) if it is not yet met.
      rn = m.residual(x, force);
      exact = true;
      restart = true;
    }
  }
  st.residual = (exact ? rn : m.residual(x, force)) / scale;
  return st;
}

}  // namespace strata
