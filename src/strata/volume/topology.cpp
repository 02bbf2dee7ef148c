#include "strata/volume/topology.h"

#include <array>
#include <cstdint>

#include "strata/util/error.h"
#include "strata/volume/morphology.h"

namespace strata {
namespace {

// Each cell of the cubical complex of the grid is owned by its lowest corner vertex p: the vertex
// itself, the 3 edges, 3 faces and 1 cube that leave p in the +x, +y, +z directions.  A cell is in
// the object's complex iff one of the voxels whose closed cube contains it is in the object.  With
// the 2x2x2 voxels around p indexed bit (a + 2b + 4c) for voxel p - (1,1,1) + (a,b,c):
//   vertex: any of the 8;  x-edge: a == 1;  xy-face: a == b == 1;  cube: a == b == c == 1; etc.
// The table holds V - E + F - C of the owned cells for each of the 256 configurations.
std::array<int, 256> make_euler_table() {
  std::array<int, 256> table{};
  for (int cfg = 0; cfg < 256; ++cfg) {
    auto any = [cfg](int amask, int bmask, int cmask) {
      // amask etc.: which values of a (bit 0 -> a=0, bit 1 -> a=1) are allowed
      for (int c = 0; c < 2; ++c)
        for (int b = 0; b < 2; ++b)
          for (int a = 0; a < 2; ++a)
            if ((amask >> a & 1) && (bmask >> b & 1) && (cmask >> c & 1) &&
                (cfg >> (a + 2 * b + 4 * c) & 1))
              return 1;
      return 0;
    };
    constexpr int all = 3, one = 2;
    const int v = any(all, all, all);
    const int e = any(one, all, all) + any(all, one, all) + any(all, all, one);
    const int f = any(one, one, all) + any(one, all, one) + any(all, one, one);
    const int c = any(one, one, one);
    table[cfg] = v - e + f - c;
  }
  return table;
}

}  // namespace

long long euler_characteristic(const Mask& m) {
  require_voxel_count(m.dims(), m.size(), "mask");
  static const std::array<int, 256> table = make_euler_table();
  const auto [nx, ny, nz] = m.dims();
  long long chi = 0;
  for (std::int64_t k = 0; k <= nz; ++k)
    for (std::int64_t j = 0; j <= ny; ++j)
      for (std::int64_t i = 0; i <= nx; ++i) {
        int cfg = 0;
        for (int c = 0; c < 2; ++c)
          for (int b = 0; b < 2; ++b)
            for (int a = 0; a < 2; ++a)
              if (m.at_or(i - 1 + a, j - 1 + b, k - 1 + c, 0) != 0) cfg |= 1 << (a + 2 * b + 4 * c);
        chi += table[static_cast<std::size_t>(cfg)];
      }
  return chi;
}

Topology analyze_topology(const Mask& m) {
  Topology t;
  t.euler = euler_characteristic(m);

  const Labeling objects = label_components(m, 26);
  t.components = objects.count();
  t.component_sizes = objects.sizes;

  // Background components (6-connected); those touching the border join the outside.
  Mask background(m.geom, 0);
  for (std::size_t n = 0; n < m.size(); ++n) background.data[n] = m.data[n] == 0;
  const Labeling bg = label_components(background, 6);
  std::vector<bool> reaches_outside(bg.sizes.size() + 1, false);
  const auto [nx, ny, nz] = m.dims();
  for (std::int64_t k = 0; k < nz; ++k)
    for (std::int64_t j = 0; j < ny; ++j)
      for (std::int64_t i = 0; i < nx; ++i)
        if (i == 0 || j == 0 || k == 0 || i == nx - 1 || j == ny - 1 || k == nz - 1)
          reaches_outside[static_cast<std::size_t>(bg.labels(i, j, k))] = true;
  for (std::size_t l = 1; l < reaches_outside.size(); ++l) t.cavities += !reaches_outside[l];

  t.handles = static_cast<int>(t.components + t.cavities - t.euler);
  return t;
}

void require_genus0(const Topology& t, const std::string& subject, int close_radius,
                    const std::string& otherwise, int sealing_close) {
  if (t.components == 0)
    throw InputError(subject,
                     "mask is empty: no voxel is inside the object; choose another isovalue, "
                     "range or label, or a smaller --open");
  std::string reason;
  auto add = [&reason](const std::string& s) { reason += (reason.empty() ? "" : "; ") + s; };
  if (t.components > 1)
    add("object has " + std::to_string(t.components) + " components; keep one with --largest");
  if (t.cavities > 0)
    add("object has " + std::to_string(t.cavities) + (t.cavities == 1 ? " cavity" : " cavities") +
        "; fill " + (t.cavities == 1 ? "it" : "them") + " with --fill-cavities");
  if (t.handles != 0) {
    const std::string what = t.handles == 1 ? "one handle" : std::to_string(t.handles) + " handles";
    // --close is bounded at 64 (the CLI's range): past that, only another threshold helps.
    const std::string close = close_radius >= 64 ? std::string()
                              : close_radius > 0
                                  // Doubling: a closing of radius r fills gaps up to about 2 r
                                  // wide, and each try costs a run.
                                  ? "--close " + std::to_string(std::min(64, 2 * close_radius)) +
                                        " (twice " + std::to_string(close_radius) + ") or "
                                  : std::string("--close 2 or ");
    if (sealing_close > 0)
      add("object has genus " + std::to_string(t.handles) + " (" + what + "); --close " +
          std::to_string(sealing_close) + " seals " + (t.handles == 1 ? "it" : "them") +
          " (the smallest closing that does, tried from " + std::to_string(close_radius) +
          " up), or " + otherwise);
    else if (sealing_close == 0)
      add("object has genus " + std::to_string(t.handles) + " (" + what +
          "); no --close up to 64 seals " + (t.handles == 1 ? "it" : "them") + ": try " +
          otherwise);
    else
      add("object has genus " + std::to_string(t.handles) + " (" + what + "); try " + close +
          otherwise);
  }
  if (reason.empty()) return;
  throw InputError(subject, reason +
                                "; the parametrization needs genus 0 (one component, no "
                                "cavity, no handle)");
}

}  // namespace strata
