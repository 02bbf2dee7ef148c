// The cut mass-spring lattice (§3.3): 18-neighbourhood springs, those crossing the cut removed.
//
// Exactness: segment_crosses_triangle evaluates orientation determinants in double.  Its inputs
// are voxel centres (integers, or half-integers in general), so every coordinate difference is a
// multiple of 1/2, every product of three differences a multiple of 1/8, and for differences
// below 2^15 voxels every product and every partial sum of a determinant is exactly
// representable: the signs are exact, not approximations.
#include "strata/cut/spring_lattice.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "strata/util/error.h"
#include "strata/volume/vec3.h"

namespace strata {

namespace {

/// det[b - a, c - a, d - a]: positive when d lies on the side of plane (a, b, c) that
/// (b - a) x (c - a) points to.
double orient(const Vec3& a, const Vec3& b, const Vec3& c, const Vec3& d) {
  const Vec3 u = sub(b, a), v = sub(c, a), w = sub(d, a);
  return u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0]) +
         u[2] * (v[0] * w[1] - v[1] * w[0]);
}

bool degenerate(const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 u = sub(b, a), v = sub(c, a);
  return u[1] * v[2] - u[2] * v[1] == 0 && u[2] * v[0] - u[0] * v[2] == 0 &&
         u[0] * v[1] - u[1] * v[0] == 0;
}

constexpr std::int64_t kCell = 4;  ///< bucket edge (voxels)

}  // namespace

const std::array<Index3, 9>& spring_offsets() {
  static const std::array<Index3, 9> offsets{{{1, 0, 0},
                                              {0, 1, 0},
                                              {0, 0, 1},
                                              {1, 1, 0},
                                              {1, -1, 0},
                                              {1, 0, 1},
                                              {1, 0, -1},
                                              {0, 1, 1},
                                              {0, 1, -1}}};
  return offsets;
}

bool segment_crosses_triangle(const Vec3& p, const Vec3& q, const Vec3& a, const Vec3& b,
                              const Vec3& c) {
  if (degenerate(a, b, c)) return false;
  // Sides of the plane, a point on the plane counting as positive.
  const bool p_pos = orient(a, b, c, p) >= 0, q_pos = orient(a, b, c, q) >= 0;
  if (p_pos == q_pos) return false;
  // One endpoint is strictly off the plane and the other is on the other side or on it, so the
  // line p-q meets the plane in one point, and that point lies on the segment.  It lies in the
  // closed triangle iff the line passes no edge on the wrong side: the three orientations of the
  // line against the edges have no two strictly opposite signs (zeros: on an edge or a vertex).
  const double e0 = orient(p, q, a, b), e1 = orient(p, q, b, c), e2 = orient(p, q, c, a);
  const bool any_neg = e0 < 0 || e1 < 0 || e2<0, any_pos = e0> 0 || e1 > 0 || e2 > 0;
  return !(any_neg && any_pos);
}

SpringLattice cut_lattice(const Mask& outer, const CutGeometry& cut) {
  SpringLattice L;
  L.geom = outer.geom;
  const Geometry& g = outer.geom;
  const Index3 dims = g.dims;
  const std::size_t n = outer.size();
  L.mass_of_voxel.assign(n, -1);
  for (std::size_t v = 0; v < n; ++v) {
    if (!outer.data[v]) continue;
    if (L.masses.size() >= static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max()))
      throw InputError("spring lattice", "more than 2^31 object voxels");
    L.mass_of_voxel[v] = static_cast<std::int32_t>(L.masses.size());
    L.masses.push_back(g.unlinear(v));
  }

  // Buckets: every triangle in every cell its bounding box (expanded by one voxel) touches.
  const Index3 cdims{(dims[0] + kCell - 1) / kCell, (dims[1] + kCell - 1) / kCell,
                     (dims[2] + kCell - 1) / kCell};
  const std::size_t ncells = static_cast<std::size_t>(cdims[0] * cdims[1] * cdims[2]);
  auto cell_of = [&](std::int64_t x, std::int64_t axis) {
    return std::clamp<std::int64_t>(x / kCell, 0, cdims[axis] - 1);
  };
  auto cell_range = [&](const std::array<int, 3>& tri, Index3& lo, Index3& hi) {
    for (std::int64_t ax = 0; ax < 3; ++ax) {
      double mn = cut.vertices[tri[0]][ax], mx = mn;
      for (int t = 1; t < 3; ++t) {
        mn = std::min(mn, cut.vertices[tri[t]][ax]);
        mx = std::max(mx, cut.vertices[tri[t]][ax]);
      }
      const auto mn_i = static_cast<std::int64_t>(std::floor(mn - 1.0));
      const auto mx_i = static_cast<std::int64_t>(std::ceil(mx + 1.0));
      lo[ax] = cell_of(std::max<std::int64_t>(mn_i, 0), ax);
      hi[ax] = cell_of(std::min<std::int64_t>(mx_i, dims[ax] - 1), ax);
    }
  };
  std::vector<std::uint32_t> cell_start(ncells + 1, 0);
  std::vector<std::uint32_t> cell_tris;
  std::vector<std::uint8_t> tri_ok(cut.triangles.size(), 0);
  for (int pass = 0; pass < 2; ++pass) {
    std::vector<std::uint32_t> fill;
    if (pass == 1) {
      std::partial_sum(cell_start.begin(), cell_start.end(), cell_start.begin());
      cell_tris.resize(cell_start[ncells]);
      fill.assign(cell_start.begin(), cell_start.end() - 1);
    }
    for (std::size_t t = 0; t < cut.triangles.size(); ++t) {
      const auto& tri = cut.triangles[t];
      if (pass == 0) {
        bool valid = true;
        for (int c = 0; c < 3; ++c)
          valid = valid && tri[c] >= 0 && static_cast<std::size_t>(tri[c]) < cut.vertices.size();
        if (!valid) throw InputError("spring lattice", "cut triangle with a bad vertex index");
        tri_ok[t] = !degenerate(cut.vertices[tri[0]], cut.vertices[tri[1]], cut.vertices[tri[2]]);
      }
      if (!tri_ok[t]) continue;
      Index3 lo, hi;
      cell_range(tri, lo, hi);
      for (std::int64_t cz = lo[2]; cz <= hi[2]; ++cz)
        for (std::int64_t cy = lo[1]; cy <= hi[1]; ++cy)
          for (std::int64_t cx = lo[0]; cx <= hi[0]; ++cx) {
            const auto cell = static_cast<std::size_t>(cx + cdims[0] * (cy + cdims[1] * cz));
            if (pass == 0)
              ++cell_start[cell + 1];
            else
              cell_tris[fill[cell]++] = static_cast<std::uint32_t>(t);
          }
    }
  }

  // Springs, in scan order of their first voxel, then in spring_offsets() order.
  std::vector<std::uint64_t> stamp(cut.triangles.size(), 0);
  std::uint64_t spring_id = 0;
  // The first triangle (bucket order) that the spring v-w crosses, or -1.
  auto crossing = [&](const Index3& v, const Index3& w) -> std::int32_t {
    const Index3 lo{std::min(v[0], w[0]), std::min(v[1], w[1]), std::min(v[2], w[2])};
    const Index3 hi{std::max(v[0], w[0]), std::max(v[1], w[1]), std::max(v[2], w[2])};
    const Index3 clo{lo[0] / kCell, lo[1] / kCell, lo[2] / kCell};
    const Index3 chi{hi[0] / kCell, hi[1] / kCell, hi[2] / kCell};
    const Vec3 p{static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2])};
    const Vec3 q{static_cast<double>(w[0]), static_cast<double>(w[1]), static_cast<double>(w[2])};
    ++spring_id;
    for (std::int64_t cz = clo[2]; cz <= chi[2]; ++cz)
      for (std::int64_t cy = clo[1]; cy <= chi[1]; ++cy)
        for (std::int64_t cx = clo[0]; cx <= chi[0]; ++cx) {
          const auto cell = static_cast<std::size_t>(cx + cdims[0] * (cy + cdims[1] * cz));
          for (std::uint32_t k = cell_start[cell]; k < cell_start[cell + 1]; ++k) {
            const std::uint32_t t = cell_tris[k];
            if (stamp[t] == spring_id) continue;  // already tested from another cell
            stamp[t] = spring_id;
            const auto& tri = cut.triangles[t];
            if (segment_crosses_triangle(p, q, cut.vertices[tri[0]], cut.vertices[tri[1]],
                                         cut.vertices[tri[2]]))
              return static_cast<std::int32_t>(t);
          }
        }
    return -1;
  };
  const auto& offs = spring_offsets();
  L.springs.reserve(L.masses.size() * 9);
  for (std::size_t m = 0; m < L.masses.size(); ++m) {
    const Index3& v = L.masses[m];
    for (const Index3& o : offs) {
      const Index3 w{v[0] + o[0], v[1] + o[1], v[2] + o[2]};
      if (!g.contains(w[0], w[1], w[2])) continue;
      const std::int32_t mw = L.mass_of_voxel[g.linear(w[0], w[1], w[2])];
      if (mw < 0) continue;
      ++L.springs_total;
      const auto mv = static_cast<std::int32_t>(m);
      if (!cell_tris.empty()) {
        const std::int32_t t = crossing(v, w);
        if (t >= 0) {
          ++L.springs_cut;
          L.cut_springs.push_back({std::min(mv, mw), std::max(mv, mw), t});
          continue;
        }
      }
      L.springs.push_back({std::min(mv, mw), std::max(mv, mw)});
    }
  }
  return L;
}

std::vector<std::int32_t> lattice_components(const SpringLattice& lattice, int* count) {
  const std::size_t n = lattice.masses.size();
  std::vector<std::int32_t> parent(n);
  std::iota(parent.begin(), parent.end(), 0);
  auto find = [&](std::int32_t x) {
    while (parent[x] != x) {
      parent[x] = parent[parent[x]];
      x = parent[x];
    }
    return x;
  };
  for (const auto& s : lattice.springs) {
    const std::int32_t ra = find(s[0]), rb = find(s[1]);
    if (ra != rb) parent[std::max(ra, rb)] = std::min(ra, rb);
  }
  // Roots are the smallest mass of their component, so ids follow scan order.
  std::vector<std::int32_t> id(n, -1);
  std::int32_t next = 0;
  for (std::size_t m = 0; m < n; ++m) {
    const std::int32_t r = find(static_cast<std::int32_t>(m));
    if (id[r] < 0) id[r] = next++;
    id[m] = id[r];
  }
  if (count) *count = next;
  return id;
}

std::size_t reattach_pockets(SpringLattice& lattice, std::size_t max_pocket) {
  int count = 0;
  const std::vector<std::int32_t> comp = lattice_components(lattice, &count);
  if (count <= 1) return 0;
  std::vector<std::size_t> size(static_cast<std::size_t>(count), 0);
  for (auto c : comp) ++size[static_cast<std::size_t>(c)];
  const auto largest =
      static_cast<std::int32_t>(std::max_element(size.begin(), size.end()) - size.begin());
  auto pocket = [&](std::int32_t m) {
    const std::int32_t c = comp[static_cast<std::size_t>(m)];
    return c != largest && size[static_cast<std::size_t>(c)] <= max_pocket;
  };
  // Every 18-neighbour spring of a pocket mass that is not kept was cut: restore it.
  std::vector<std::array<std::int32_t, 2>> restored;
  for (std::size_t m = 0; m < lattice.masses.size(); ++m) {
    if (!pocket(static_cast<std::int32_t>(m))) continue;
    const Index3 v = lattice.masses[m];
    for (const Index3& o : spring_offsets())
      for (int sgn : {1, -1}) {
        const Index3 w{v[0] + sgn * o[0], v[1] + sgn * o[1], v[2] + sgn * o[2]};
        if (!lattice.geom.contains(w[0], w[1], w[2])) continue;
        const std::int32_t n = lattice.mass_of_voxel[lattice.geom.linear(w[0], w[1], w[2])];
        if (n < 0 || comp[static_cast<std::size_t>(n)] == comp[m]) continue;
        const auto a = std::min(static_cast<std::int32_t>(m), n),
                   b = std::max(static_cast<std::int32_t>(m), n);
        restored.push_back({a, b});
      }
  }
  std::sort(restored.begin(), restored.end());
  restored.erase(std::unique(restored.begin(), restored.end()), restored.end());
  lattice.springs.insert(lattice.springs.end(), restored.begin(), restored.end());
  std::sort(lattice.springs.begin(), lattice.springs.end());
  lattice.springs_cut -= std::min(lattice.springs_cut, restored.size());
  std::erase_if(lattice.cut_springs, [&](const CutSpring& c) {
    return std::binary_search(restored.begin(), restored.end(),
                              std::array<std::int32_t, 2>{c.a, c.b});
  });
  return restored.size();
}

}  // namespace strata
