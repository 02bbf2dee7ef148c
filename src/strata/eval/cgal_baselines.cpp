// The only translation unit that includes CGAL (about 15 s to compile).
#include <CGAL/Polygon_mesh_processing/measure.h>
#include <CGAL/Simple_cartesian.h>
#include <CGAL/Surface_mesh.h>
#include <CGAL/Surface_mesh_parameterization/Barycentric_mapping_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/Discrete_authalic_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/Discrete_conformal_map_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/LSCM_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/Mean_value_coordinates_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/Two_vertices_parameterizer_3.h>
#include <CGAL/Surface_mesh_parameterization/parameterize.h>
#include <CGAL/version.h>

#include <chrono>

#include "strata/eval/baselines.h"
#include "strata/util/timing.h"

namespace strata::eval {

namespace {

namespace SMP = CGAL::Surface_mesh_parameterization;
using Kernel = CGAL::Simple_cartesian<double>;
using Mesh = CGAL::Surface_mesh<Kernel::Point_3>;
using VertexIndex = Mesh::Vertex_index;
using UvMap = Mesh::Property_map<VertexIndex, Kernel::Point_2>;

template <class Parameterizer>
BaselineUv run_one(const std::string& name, const TriMesh& disc) {
  BaselineUv r;
  r.method = name;
  const auto t0 = std::chrono::steady_clock::now();
  // A fresh mesh per method: the parameterizers add their own property maps.
  Mesh sm;
  for (const auto& p : disc.points) sm.add_vertex(Kernel::Point_3(p[0], p[1], p[2]));
  for (const auto& f : disc.triangles) {
    if (sm.add_face(VertexIndex(std::uint32_t(f[0])), VertexIndex(std::uint32_t(f[1])),
                    VertexIndex(std::uint32_t(f[2]))) == Mesh::null_face()) {
      r.error = "the cut surface is not a manifold (CGAL add_face failed)";
      return r;
    }
  }
  UvMap uv = sm.add_property_map<VertexIndex, Kernel::Point_2>("v:uv").first;
  const auto border = CGAL::Polygon_mesh_processing::longest_border(sm).first;
  if (border == Mesh::null_halfedge()) {
    r.error = "the cut surface has no border";
    return r;
  }
  const SMP::Error_code err = SMP::parameterize(sm, Parameterizer(), border, uv);
  r.seconds = seconds_since(t0);
  if (err != SMP::OK) {
    r.error = SMP::get_error_message(err);
    return r;
  }
  r.ok = true;
  r.uv.resize(disc.points.size());
  for (std::size_t v = 0; v < disc.points.size(); ++v) {
    const auto& q = uv[VertexIndex(std::uint32_t(v))];
    r.uv[v] = {q.x(), q.y()};
  }
  return r;
}

}  // namespace

const std::vector<std::string>& baseline_methods() {
  static const std::vector<std::string> m{"floater", "conformal", "barycentric", "authalic",
                                          "lscm"};
  return m;
}

const std::vector<std::string>& table_methods() {
  static const std::vector<std::string> m = [] {
    std::vector<std::string> all{"strata"};
    for (const std::string& b : baseline_methods()) all.push_back(b);
    return all;
  }();
  return m;
}

std::vector<BaselineUv> cgal_parametrizations(const TriMesh& disc) {
  std::vector<BaselineUv> out;
  out.push_back(run_one<SMP::Mean_value_coordinates_parameterizer_3<Mesh>>("floater", disc));
  out.push_back(run_one<SMP::Discrete_conformal_map_parameterizer_3<Mesh>>("conformal", disc));
  out.push_back(run_one<SMP::Barycentric_mapping_parameterizer_3<Mesh>>("barycentric", disc));
  out.push_back(run_one<SMP::Discrete_authalic_parameterizer_3<Mesh>>("authalic", disc));
  out.push_back(run_one<SMP::LSCM_parameterizer_3<Mesh, SMP::Two_vertices_parameterizer_3<Mesh>>>(
      "lscm", disc));
  return out;
}

std::string cgal_version() { return CGAL_VERSION_STR; }

}  // namespace strata::eval
