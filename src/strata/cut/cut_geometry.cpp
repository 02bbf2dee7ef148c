// The cut geometry (§3.2, Fig. 6): triangle strips between skeleton branches and seam paths.
//
// Orientation: every triangle of a strip is wound the same way, so a planar strip has one normal
// (spring_lattice.cpp relies on this: a point on the sheet counts as lying on its positive side,
// and that side must be the same for every triangle of the sheet).  A seam move from s to s' with
// the skeleton cursor at k gives (s, s', k); a skeleton move from k to k' with the seam cursor at
// s gives (k', k, s): both are the two halves of the quad (k, s, s', k') wound k -> s -> s' -> k'.
#include "strata/cut/cut_geometry.h"

#include <cstdio>
#include <map>
#include <sstream>
#include <string>
#include <utility>

#include "strata/util/atomic_file.h"
#include "strata/util/error.h"
#include "strata/volume/vec3.h"

namespace strata {

namespace {

/// Zero area: the cross product of two edges is exactly zero (integer coordinates).
bool degenerate(const Index3& a, const Index3& b, const Index3& c) {
  const std::int64_t u0 = b[0] - a[0], u1 = b[1] - a[1], u2 = b[2] - a[2];
  const std::int64_t v0 = c[0] - a[0], v1 = c[1] - a[1], v2 = c[2] - a[2];
  return u1 * v2 - u2 * v1 == 0 && u2 * v0 - u0 * v2 == 0 && u0 * v1 - u1 * v0 == 0;
}

enum Kind : std::uint8_t { skeleton_kind = 0, seam_kind = 1 };

class Builder {
 public:
  explicit Builder(CutGeometry& cut) : cut_(cut) {}

  int vertex(const Index3& v, Kind kind) {
    const auto key = std::make_pair(v, kind);
    const auto it = index_.find(key);
    if (it != index_.end()) return it->second;
    const int id = static_cast<int>(cut_.vertices.size());
    cut_.vertices.push_back(
        {static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2])});
    cut_.vertex_on_seam.push_back(kind == seam_kind ? 1 : 0);
    index_.emplace(key, id);
    return id;
  }

  /// Adds the triangle unless it has zero area.
  void triangle(const Index3& a, Kind ka, const Index3& b, Kind kb, const Index3& c, Kind kc,
                int branch) {
    if (degenerate(a, b, c)) return;
    cut_.triangles.push_back({vertex(a, ka), vertex(b, kb), vertex(c, kc)});
    cut_.triangle_branch.push_back(branch);
  }

 private:
  CutGeometry& cut_;
  std::map<std::pair<Index3, Kind>, int> index_;
};

/// The two-cursor march of Fig. 6 between skeleton polyline `k` and seam polyline `s`.
void march(Builder& out, const std::vector<Index3>& k, const std::vector<Index3>& s, int branch) {
  std::size_t i = 0, j = 0;  // i: skeleton cursor, j: seam cursor
  while (i + 1 < k.size() || j + 1 < s.size()) {
    bool move_seam;
    if (i + 1 >= k.size())
      move_seam = true;  // skeleton cursor at its end: fan around it
    else if (j + 1 >= s.size())
      move_seam = false;  // seam cursor at its end: fan around it
    else
      move_seam = dist2(s[j + 1], k[i]) <= dist2(k[i + 1], s[j]);  // ties move the seam cursor
    if (move_seam) {
      out.triangle(s[j], seam_kind, s[j + 1], seam_kind, k[i], skeleton_kind, branch);
      ++j;
    } else {
      out.triangle(k[i + 1], skeleton_kind, k[i], skeleton_kind, s[j], seam_kind, branch);
      ++i;
    }
  }
}

}  // namespace

CutGeometry cut_geometry(const SkeletonTree& skeleton, const SeamTree& seam) {
  CutGeometry cut;
  cut.geom = skeleton.geom;
  Builder out(cut);
  if (seam.single_node) {
    if (skeleton.nodes.size() != 1 || !skeleton.branches.empty())
      throw InputError("cut geometry", "a single-node seam needs a skeleton of one node");
    if (seam.paths.size() != 1 || seam.paths[0].voxels.size() < 2)
      throw InputError("cut geometry", "a single-node seam needs one path of two voxels or more");
    const Index3& node = skeleton.nodes[0].voxel;
    const std::vector<Index3>& s = seam.paths[0].voxels;
    for (std::size_t j = 0; j + 1 < s.size(); ++j)
      out.triangle(s[j], seam_kind, s[j + 1], seam_kind, node, skeleton_kind, -1);
    return cut;
  }
  if (seam.paths.size() != skeleton.branches.size())
    throw InputError("cut geometry", "the seam tree has " + std::to_string(seam.paths.size()) +
                                         " paths but the skeleton has " +
                                         std::to_string(skeleton.branches.size()) + " branches");
  for (std::size_t b = 0; b < skeleton.branches.size(); ++b) {
    const std::vector<Index3>& k = skeleton.branches[b].voxels;
    const std::vector<Index3>& s = seam.paths[b].voxels;
    if (k.empty() || s.empty())
      throw InputError("cut geometry", "branch " + std::to_string(b) + " has an empty " +
                                           (k.empty() ? "skeleton polyline" : "seam path"));
    march(out, k, s, static_cast<int>(b));
  }
  return cut;
}

void write_cut_ply(const std::filesystem::path& path, const CutGeometry& cut) {
  std::ostringstream os;
  os << "ply\nformat ascii 1.0\ncomment strata cut geometry (world coordinates)\n"
     << "element vertex " << cut.vertices.size() << "\n"
     << "property double x\nproperty double y\nproperty double z\nproperty uchar seam\n"
     << "element face " << cut.triangles.size() << "\n"
     << "property list uchar int vertex_indices\nproperty int branch\nend_header\n";
  char buf[128];
  for (std::size_t n = 0; n < cut.vertices.size(); ++n) {
    const Vec3 w = cut.geom.index_to_world(cut.vertices[n]);
    const int seam = n < cut.vertex_on_seam.size() ? cut.vertex_on_seam[n] : 0;
    std::snprintf(buf, sizeof buf, "%.17g %.17g %.17g %d\n", w[0], w[1], w[2], seam);
    os << buf;
  }
  for (std::size_t t = 0; t < cut.triangles.size(); ++t) {
    const auto& tri = cut.triangles[t];
    const int branch = t < cut.triangle_branch.size() ? cut.triangle_branch[t] : -1;
    os << "3 " << tri[0] << ' ' << tri[1] << ' ' << tri[2] << ' ' << branch << '\n';
  }
  write_text_atomically(path, os.str());
}

}  // namespace strata
