#include "strata/eval/mesh.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <unordered_map>

#include "strata/util/error.h"
#include "strata/volume/vec3.h"

namespace strata::eval {

namespace {

std::uint64_t edge_key(std::int64_t a, std::int64_t b) {
  if (a > b) std::swap(a, b);
  return (std::uint64_t(a) << 32) | std::uint64_t(b);
}

struct UnionFind {
  std::vector<std::int32_t> parent;
  explicit UnionFind(std::size_t n) : parent(n) { std::iota(parent.begin(), parent.end(), 0); }
  std::int32_t find(std::int32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  }
  void unite(std::int32_t a, std::int32_t b) {
    a = find(a);
    b = find(b);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
};

}  // namespace

double triangle_area(const TriMesh& m, std::size_t t) {
  const auto& f = m.triangles[t];
  return 0.5 *
         norm(cross(sub(m.points[f[1]], m.points[f[0]]), sub(m.points[f[2]], m.points[f[0]])));
}

TriMesh isosurface(const Grid<float>& volume, float iso, int step) {
  if (step < 1) throw InputError("isosurface", "step must be >= 1");
  const Index3& d = volume.dims();
  Index3 n;
  for (int a = 0; a < 3; ++a) n[a] = d[a] < 1 ? 0 : (d[a] - 1) / step + 1;
  TriMesh m;
  if (n[0] < 2 || n[1] < 2 || n[2] < 2) return m;
  if (n[0] * n[1] * n[2] >= (std::int64_t(1) << 32))
    throw InputError("isosurface", "grid too large; use a larger step");
  auto lattice_id = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return i + n[0] * (j + n[1] * k);
  };
  auto value = [&](std::int64_t i, std::int64_t j, std::int64_t k) {
    return double(volume(i * step, j * step, k * step));
  };
  std::unordered_map<std::uint64_t, std::int32_t> vertex_on_edge;
  // One vertex per crossed lattice edge, shared by every tetrahedron that has that edge.
  auto edge_vertex = [&](const Index3& pa, double fa, const Index3& pb, double fb) {
    const std::int64_t ia = lattice_id(pa[0], pa[1], pa[2]), ib = lattice_id(pb[0], pb[1], pb[2]);
    const auto [it, inserted] = vertex_on_edge.try_emplace(edge_key(ia, ib), 0);
    if (!inserted) return it->second;
    // Interpolate from the endpoint with the lower id so both directions give the same point.
    const bool swap = ib < ia;
    const Index3& p0 = swap ? pb : pa;
    const Index3& p1 = swap ? pa : pb;
    const double f0 = swap ? fb : fa, f1 = swap ? fa : fb;
    const double t = std::clamp((double(iso) - f0) / (f1 - f0), 0.01, 0.99);
    Vec3 p;
    for (int a = 0; a < 3; ++a) p[a] = double(step) * (double(p0[a]) + t * double(p1[a] - p0[a]));
    it->second = std::int32_t(m.points.size());
    m.points.push_back(p);
    return it->second;
  };
  static constexpr int kPerm[6][3] = {{0, 1, 2}, {0, 2, 1}, {1, 0, 2},
                                      {1, 2, 0}, {2, 0, 1}, {2, 1, 0}};
  for (std::int64_t k = 0; k + 1 < n[2]; ++k)
    for (std::int64_t j = 0; j + 1 < n[1]; ++j)
      for (std::int64_t i = 0; i + 1 < n[0]; ++i) {
        double f[8];
        bool any_in = false, any_out = false;
        for (int c = 0; c < 8; ++c) {
          f[c] = value(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
          (f[c] >= iso ? any_in : any_out) = true;
        }
        if (!any_in || !any_out) continue;
        for (const auto& perm : kPerm) {
          // Kuhn tetrahedron: corner 0, then one axis, then two, then corner 7.
          const int corner[4] = {0, 1 << perm[0], (1 << perm[0]) | (1 << perm[1]), 7};
          Index3 p[4];
          double fv[4];
          std::vector<int> in, out;
          for (int v = 0; v < 4; ++v) {
            const int c = corner[v];
            p[v] = {i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1)};
            fv[v] = f[c];
            (fv[v] >= iso ? in : out).push_back(v);
          }
          if (in.empty() || out.empty()) continue;
          auto ev = [&](int a, int b) { return edge_vertex(p[a], fv[a], p[b], fv[b]); };
          std::vector<std::array<std::int32_t, 3>> tris;
          if (in.size() == 1 || out.size() == 1) {
            const int lone = in.size() == 1 ? in[0] : out[0];
            const auto& rest = in.size() == 1 ? out : in;
            tris.push_back({ev(lone, rest[0]), ev(lone, rest[1]), ev(lone, rest[2])});
          } else {
            const int a = in[0], b = in[1], c = out[0], e = out[1];
            const std::int32_t ac = ev(a, c), ae = ev(a, e), be = ev(b, e), bc = ev(b, c);
            tris.push_back({ac, ae, be});
            tris.push_back({ac, be, bc});
          }
          // Orient towards the outside: from the mean inside corner to the mean outside corner.
          Vec3 dir{0, 0, 0};
          for (int v : out)
            for (int a = 0; a < 3; ++a) dir[a] += double(p[v][a]) / double(out.size());
          for (int v : in)
            for (int a = 0; a < 3; ++a) dir[a] -= double(p[v][a]) / double(in.size());
          for (auto& t : tris) {
            const Vec3 nrm =
                cross(sub(m.points[t[1]], m.points[t[0]]), sub(m.points[t[2]], m.points[t[0]]));
            if (dot(nrm, dir) < 0) std::swap(t[1], t[2]);
            m.triangles.push_back(t);
          }
        }
      }
  return m;
}

std::vector<std::int32_t> triangle_components(const TriMesh& m, int* count) {
  UnionFind uf(m.triangles.size());
  std::unordered_map<std::uint64_t, std::int32_t> first;
  for (std::size_t t = 0; t < m.triangles.size(); ++t)
    for (int e = 0; e < 3; ++e) {
      const auto [it, inserted] = first.try_emplace(
          edge_key(m.triangles[t][e], m.triangles[t][(e + 1) % 3]), std::int32_t(t));
      if (!inserted) uf.unite(it->second, std::int32_t(t));
    }
  std::vector<std::int32_t> id(m.triangles.size(), -1), root_id(m.triangles.size(), -1);
  int next = 0;
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    const std::int32_t r = uf.find(std::int32_t(t));
    if (root_id[r] < 0) root_id[r] = next++;
    id[t] = root_id[r];
  }
  if (count) *count = next;
  return id;
}

TriMesh submesh(const TriMesh& m, const std::vector<bool>& keep,
                std::vector<std::int32_t>* vertex_of) {
  TriMesh out;
  std::vector<std::int32_t> new_of(m.points.size(), -1);
  if (vertex_of) vertex_of->clear();
  for (std::size_t t = 0; t < m.triangles.size(); ++t) {
    if (!keep[t]) continue;
    std::array<std::int32_t, 3> f;
    for (int e = 0; e < 3; ++e) {
      const std::int32_t v = m.triangles[t][e];
      if (new_of[v] < 0) {
        new_of[v] = std::int32_t(out.points.size());
        out.points.push_back(m.points[v]);
        if (vertex_of) vertex_of->push_back(v);
      }
      f[e] = new_of[v];
    }
    out.triangles.push_back(f);
  }
  return out;
}

std::size_t split_nonmanifold_vertices(TriMesh& m, std::vector<std::int32_t>& vertex_of) {
  const std::size_t nv = m.points.size();
  std::vector<std::vector<std::int32_t>> star(nv);
  for (std::size_t t = 0; t < m.triangles.size(); ++t)
    for (int e = 0; e < 3; ++e) star[m.triangles[t][e]].push_back(std::int32_t(t));
  std::size_t added = 0;
  for (std::size_t v = 0; v < nv; ++v) {
    const auto& s = star[v];
    if (s.size() < 2) continue;
    // Triangles of the star are in one fan when they are linked through edges (v, x).
    UnionFind uf(s.size());
    std::unordered_map<std::int32_t, std::int32_t> by_other;
    for (std::size_t a = 0; a < s.size(); ++a)
      for (int e = 0; e < 3; ++e) {
        const std::int32_t x = m.triangles[s[a]][e];
        if (x == std::int32_t(v)) continue;
        const auto [it, inserted] = by_other.try_emplace(x, std::int32_t(a));
        if (!inserted) uf.unite(it->second, std::int32_t(a));
      }
    std::unordered_map<std::int32_t, std::int32_t> copy_of_fan;
    for (std::size_t a = 0; a < s.size(); ++a) {
      const std::int32_t r = uf.find(std::int32_t(a));
      if (r == 0) continue;  // the fan of the first triangle keeps the vertex
      auto [it, inserted] = copy_of_fan.try_emplace(r, 0);
      if (inserted) {
        it->second = std::int32_t(m.points.size());
        m.points.push_back(m.points[v]);
        vertex_of.push_back(vertex_of[v]);
        ++added;
      }
      for (auto& x : m.triangles[s[a]])
        if (x == std::int32_t(v)) x = it->second;
    }
  }
  return added;
}

std::vector<std::vector<std::int32_t>> boundary_loops(const TriMesh& m) {
  std::unordered_map<std::uint64_t, int> directed;  // (a, b) ordered -> count
  auto key = [](std::int32_t a, std::int32_t b) {
    return (std::uint64_t(std::uint32_t(a)) << 32) | std::uint32_t(b);
  };
  for (const auto& f : m.triangles)
    for (int e = 0; e < 3; ++e) ++directed[key(f[e], f[(e + 1) % 3])];
  std::vector<std::int32_t> next(m.points.size(), -1);
  std::vector<std::int32_t> starts;
  for (const auto& f : m.triangles)
    for (int e = 0; e < 3; ++e) {
      const std::int32_t a = f[e], b = f[(e + 1) % 3];
      if (directed.count(key(b, a))) continue;
      next[a] = b;
      starts.push_back(a);
    }
  std::vector<std::vector<std::int32_t>> loops;
  std::vector<bool> seen(m.points.size(), false);
  for (std::int32_t s : starts) {
    if (seen[s]) continue;
    std::vector<std::int32_t> loop;
    for (std::int32_t v = s; v >= 0 && !seen[v]; v = next[v]) {
      seen[v] = true;
      loop.push_back(v);
    }
    loops.push_back(std::move(loop));
  }
  return loops;
}

std::int64_t euler_characteristic(const TriMesh& m) {
  std::unordered_map<std::uint64_t, int> edges;
  std::vector<bool> used(m.points.size(), false);
  for (const auto& f : m.triangles)
    for (int e = 0; e < 3; ++e) {
      edges[edge_key(f[e], f[(e + 1) % 3])] = 1;
      used[f[e]] = true;
    }
  const auto v = std::int64_t(std::count(used.begin(), used.end(), true));
  return v - std::int64_t(edges.size()) + std::int64_t(m.triangles.size());
}

DiscResult largest_disc(const TriMesh& m) {
  DiscResult r;
  const std::vector<std::int32_t> comp = triangle_components(m, &r.components);
  if (r.components == 0) return r;
  std::vector<std::size_t> size(std::size_t(r.components), 0);
  std::vector<double> area(std::size_t(r.components), 0);
  double total_area = 0;
  for (std::size_t t = 0; t < comp.size(); ++t) {
    ++size[comp[t]];
    const double a = triangle_area(m, t);
    area[comp[t]] += a;
    total_area += a;
  }
  const auto best = std::int32_t(std::max_element(size.begin(), size.end()) - size.begin());
  std::vector<bool> keep(comp.size());
  for (std::size_t t = 0; t < comp.size(); ++t) {
    keep[t] = comp[t] == best;
    if (keep[t]) r.triangle_of.push_back(std::int32_t(t));
  }
  r.dropped_triangles = comp.size() - size[best];
  r.dropped_area_fraction = total_area > 0 ? 1.0 - area[best] / total_area : 0.0;
  r.mesh = submesh(m, keep, &r.vertex_of);
  r.vertices_split = split_nonmanifold_vertices(r.mesh, r.vertex_of);
  r.filler.assign(r.mesh.triangles.size(), false);
  auto loops = boundary_loops(r.mesh);
  if (loops.empty()) {
    r.euler = euler_characteristic(r.mesh);
    return r;
  }
  auto loop_length = [&](const std::vector<std::int32_t>& l) {
    double s = 0;
    for (std::size_t i = 0; i < l.size(); ++i)
      s += norm(sub(r.mesh.points[l[(i + 1) % l.size()]], r.mesh.points[l[i]]));
    return s;
  };
  std::size_t longest = 0;
  for (std::size_t i = 1; i < loops.size(); ++i)
    if (loop_length(loops[i]) > loop_length(loops[longest])) longest = i;
  for (std::size_t i = 0; i < loops.size(); ++i) {
    if (i == longest) continue;
    Vec3 c{0, 0, 0};
    for (std::int32_t v : loops[i])
      for (int a = 0; a < 3; ++a) c[a] += r.mesh.points[v][a] / double(loops[i].size());
    const auto cv = std::int32_t(r.mesh.points.size());
    r.mesh.points.push_back(c);
    r.vertex_of.push_back(-1);
    // The loop runs along the triangles' edges; the fan closes it with the opposite direction.
    for (std::size_t k = 0; k < loops[i].size(); ++k) {
      r.mesh.triangles.push_back({loops[i][(k + 1) % loops[i].size()], loops[i][k], cv});
      r.triangle_of.push_back(-1);
      r.filler.push_back(true);
    }
    ++r.holes_filled;
  }
  r.euler = euler_characteristic(r.mesh);
  r.is_disc = r.euler == 1;
  return r;
}

std::string mesh_vtp(const TriMesh& m, const std::vector<MeshArray>& point_data,
                     const std::vector<MeshArray>& cell_data, const std::string& tcoords) {
  static_assert(std::endian::native == std::endian::little, "the file says LittleEndian");
  static_assert(sizeof(Vec3) == 3 * sizeof(double) &&
                sizeof(std::array<std::int32_t, 3>) == 3 * sizeof(std::int32_t));
  const std::size_t np = m.points.size(), nt = m.triangles.size();
  // The header names each array's offset into the appended block; the block holds, per array,
  // its byte count (UInt64) and then its bytes.
  std::string header, data;
  auto append = [&](const void* bytes, std::size_t n) {
    const std::uint64_t size = n;
    data.append(reinterpret_cast<const char*>(&size), sizeof size);
    data.append(static_cast<const char*>(bytes), n);
  };
  auto array_tag = [&](const std::string& type, const std::string& name, int components) {
    std::string t = "        <DataArray type=\"" + type + "\"";
    if (!name.empty()) t += " Name=\"" + name + "\"";
    t += " NumberOfComponents=\"" + std::to_string(components) +
         "\" format=\"appended\" offset=\"" + std::to_string(data.size()) + "\"/>\n";
    return t;
  };
  auto arrays = [&](const std::vector<MeshArray>& list, std::size_t count, const char* what) {
    for (const MeshArray& a : list) {
      if (a.components < 1 || a.values.size() != count * std::size_t(a.components))
        throw std::invalid_argument(std::string("mesh_vtp: ") + what + " array " + a.name +
                                    " has " + std::to_string(a.values.size()) + " values for " +
                                    std::to_string(count) + " x " + std::to_string(a.components));
      header += array_tag("Float32", a.name, a.components);
      append(a.values.data(), a.values.size() * sizeof(float));
    }
  };
  header += "    <Piece NumberOfPoints=\"" + std::to_string(np) +
            "\" NumberOfVerts=\"0\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"" +
            std::to_string(nt) + "\">\n";
  header += "      <PointData" +
            (tcoords.empty() ? std::string() : " TCoords=\"" + tcoords + "\"") + ">\n";
  arrays(point_data, np, "point");
  header += "      </PointData>\n      <CellData>\n";
  arrays(cell_data, nt, "cell");
  header += "      </CellData>\n      <Points>\n";
  header += array_tag("Float64", "", 3);
  append(m.points.data(), np * sizeof(Vec3));
  header += "      </Points>\n      <Polys>\n";
  header += array_tag("Int32", "connectivity", 1);
  append(m.triangles.data(), nt * sizeof(std::array<std::int32_t, 3>));
  std::vector<std::int32_t> offsets(nt);
  for (std::size_t t = 0; t < nt; ++t) offsets[t] = std::int32_t(3 * (t + 1));
  header += array_tag("Int32", "offsets", 1);
  append(offsets.data(), nt * sizeof(std::int32_t));
  header += "      </Polys>\n    </Piece>\n";
  return "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" "
         "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n" +
         header + "  </PolyData>\n  <AppendedData encoding=\"raw\">\n   _" + data +
         "\n  </AppendedData>\n</VTKFile>\n";
}

}  // namespace strata::eval
