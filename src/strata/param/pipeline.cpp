// Steps 1-5 in one call; see pipeline.h.
#include "strata/param/pipeline.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <optional>
#include <string>

#include "strata/cut/seam_tree.h"
#include "strata/util/atomic_file.h"
#include "strata/util/error.h"
#include "strata/util/timing.h"
#include "strata/volume/topology.h"

namespace strata {

namespace {

using Clock = std::chrono::steady_clock;

std::size_t count_inside(const Mask& region, const Mask& outer) {
  std::size_t n = 0;
  for (std::size_t i = 0; i < region.data.size() && i < outer.data.size(); ++i)
    n += region.data[i] && outer.data[i];
  return n;
}

/// PipelineOptions::search_open: steps 1-3 per radius until one's outer surface folds at most
/// opt.fold_limit; fills r's skeleton, cut, skeleton_open, opening_tries and seconds, and `step3`
/// with the kept radius's boundary uv.
void search_opening(const Mask& outer, const Mask& skeleton_of, const PipelineOptions& opt,
                    const ProgressFn& progress, PipelineResult& r, BoundaryUv& step3,
                    double& seconds_step3) {
  std::vector<int> radii{opt.skeleton.open_radius};
  for (const int x : opt.open_radii)
    if (x > radii.back()) radii.push_back(x);
  struct Kept {
    SkeletonResult skeleton;
    Cut cut;
    BoundaryUv uv;
    double s_skeleton = 0, s_cut = 0, s_uv = 0;
  };
  std::optional<Kept> best;
  double all_seconds = 0;
  std::string last_failure;
  for (const int radius : radii) {
    const std::string prefix = "skeleton-open " + std::to_string(radius) + ": ";
    const ProgressFn named = progress ? ProgressFn([&](std::string_view stage, double f) {
      progress(prefix + std::string(stage), f);
    })
                                      : ProgressFn{};
    OpeningTry t;
    t.radius = radius;
    Kept k;
    const auto start = Clock::now();
    try {
      SkeletonOptions so = opt.skeleton;
      so.open_radius = radius;
      auto t0 = Clock::now();
      k.skeleton = curve_skeleton(skeleton_of, so, named);
      k.s_skeleton = seconds_since(t0);
      t.branches = k.skeleton.tree.branches.size();
      t0 = Clock::now();
      k.cut = volumetric_cut(outer, k.skeleton.tree, opt.cut, named);
      k.s_cut = seconds_since(t0);
      t0 = Clock::now();
      if (named) named("boundary uv", 0);
      k.uv = boundary_uv(outer, k.cut, opt.param.boundary);
      if (named) named("boundary uv", 1);
      k.s_uv = seconds_since(t0);
      t.outer_folded = k.uv.folded_fraction;
    } catch (const MemoryLimitError&) {
      throw;  // a larger radius needs the same field
    } catch (const InputError& e) {
      t.failure = e.what();
      last_failure = e.what();
    }
    t.seconds = seconds_since(start);
    all_seconds += t.seconds;
    r.opening_tries.push_back(t);
    if (!t.failure.empty()) {
      // An opening that removes the object removes it at every larger radius too.
      if (t.failure.find("removes the whole object") != std::string::npos) break;
      continue;
    }
    if (!best || k.uv.folded_fraction < best->uv.folded_fraction) {
      best = std::move(k);
      r.skeleton_open = radius;
    }
    if (best->uv.folded_fraction <= opt.fold_limit) break;
  }
  if (!best) {
    std::string tried;
    for (const auto& t : r.opening_tries)
      tried += (tried.empty() ? "" : ", ") + std::to_string(t.radius);
    throw InputError("--skeleton-open auto", "no opening radius of " + tried +
                                                 " gave a seam tree; the last: " + last_failure);
  }
  if (best->uv.folded_fraction > opt.fold_limit) {
    char buf[160];
    std::snprintf(buf, sizeof buf,
                  "--skeleton-open auto: no radius kept the outer surface's map from folding "
                  "over more than %.0f %%; radius %d, the least folded (%.0f %%), is used",
                  100 * opt.fold_limit, r.skeleton_open, 100 * best->uv.folded_fraction);
    r.warnings.push_back(buf);
  }
  r.skeleton = std::move(best->skeleton);
  r.cut = std::move(best->cut);
  step3 = std::move(best->uv);
  r.seconds_skeleton = best->s_skeleton;
  r.seconds_cut = best->s_cut;
  seconds_step3 = best->s_uv;
  r.seconds_search = all_seconds - best->s_skeleton - best->s_cut - best->s_uv;
}

}  // namespace

PipelineResult parametrize_volume(const Mask& outer, const std::vector<LayerOfInterest>& layers,
                                  const PipelineOptions& opt, const ProgressFn& caller_progress) {
  const ProgressFn progress = serialized(caller_progress);
  require_voxel_count(outer.dims(), outer.size(), "outer object");
  if (opt.check_genus0) require_genus0(analyze_topology(outer), "outer object");
  PipelineResult r;
  // The innermost layer: fewest voxels in its solid region (kept for the checks below).
  const LayerOfInterest* inner = nullptr;
  Mask inner_region;
  std::size_t inner_count = 0;
  for (const auto& l : layers) {
    if (!l.region.geom.same_grid(outer.geom) || l.region.data.size() != outer.data.size())
      throw InputError(l.name, "the layer of interest is not on the outer volume's grid");
    Mask solid = solid_layer_region(l.region, outer);
    const std::size_t c = count_inside(solid, outer);
    if (!inner || c < inner_count) inner = &l, inner_count = c, inner_region = std::move(solid);
  }
  if (opt.skeleton_from_layer && !inner)
    throw InputError("--skeleton-from-layer", "needs at least one layer of interest");

  if (opt.skeleton_from_layer) r.skeleton_source = inner->name;
  const Mask& skeleton_of = opt.skeleton_from_layer ? inner_region : outer;
  auto t0 = Clock::now();
  BoundaryUv step3;
  double seconds_step3 = 0;
  if (!opt.search_open) {
    r.skeleton = curve_skeleton(skeleton_of, opt.skeleton, progress);
    r.skeleton_open = opt.skeleton.open_radius;
    r.seconds_skeleton = seconds_since(t0);
    t0 = Clock::now();
    r.cut = volumetric_cut(outer, r.skeleton.tree, opt.cut, progress);
    r.seconds_cut = seconds_since(t0);
  } else {
    search_opening(outer, skeleton_of, opt, progress, r, step3, seconds_step3);
  }
  if (inner) {
    r.skeleton_outside_innermost = skeleton_outside_fraction(r.skeleton.tree, inner_region);
    if (!opt.skeleton_from_layer && r.skeleton_outside_innermost > opt.outside_warning_fraction) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.1f %%", 100.0 * r.skeleton_outside_innermost);
      // A layer that fills little of its own bounding box is a shell, open (a skull open at
      // the foramen magnum or the scan's edge) or thin: no skeleton lies inside it, and one
      // computed from its voxels (--skeleton-from-layer) runs through the shell itself.  A
      // ball fills 52 % of its box, an open skull about a tenth.
      const VoxelBox vb = voxel_box(inner_region);
      double box = 1;
      for (std::size_t a = 0; a < 3; ++a)
        box *= double(std::max<std::int64_t>(0, vb.hi[a] - vb.lo[a] + 1));
      const bool open_shell = double(inner_count) < 0.25 * box;
      if (open_shell)
        r.warnings.push_back("the curve-skeleton lies outside the innermost layer of interest (" +
                             inner->name + ") for " + buf +
                             " of its voxels: the layer is a shell (open, or thin; it fills "
                             "little of its bounding box), so no skeleton lies inside it; it "
                             "still holds its w");
      else
        r.warnings.push_back("the curve-skeleton lies outside the innermost layer of interest (" +
                             inner->name + ") for " + buf +
                             " of its voxels, so w is not monotone through that layer; "
                             "--skeleton-from-layer computes the skeleton inside it (compare "
                             "the two runs' flipped fractions: for a layer far from the outer "
                             "surface's shape it can raise it)");
    }
  }
  t0 = Clock::now();
  r.param = parametrize(outer, r.skeleton.tree, r.cut, layers, opt.param, progress,
                        opt.search_open ? &step3 : nullptr);
  if (opt.search_open) r.param.seconds_boundary_uv = seconds_step3;
  r.seconds_param = seconds_since(t0) + (opt.search_open ? seconds_step3 : 0.0);
  for (auto& w : quality_warnings(r.param)) r.warnings.push_back(std::move(w));
  return r;
}

std::vector<std::string> quality_warnings(const ParamVolume& p) {
  std::vector<std::string> out;
  // What the quality figures mean for the picture, where they are far from what the shared
  // scans and the phantoms give (flipped: the phantoms 0.2 %, the cranium and the tooth 1-6 %,
  // headsq 0.2-0.6 %; the brain-skull masks at full resolution 21-43 % with --skeleton-open 6,
  // whose outer surface's <u,v> folds, 1.4 % with the search's 8; every layer's uv covering the
  // square).
  const ParamQuality& q = p.quality;
  // Where the frame is flipped, <u,v> runs mirrored or w runs against the depth.  A 2D texture
  // on a surface depends only on that surface's own map (strata eval counts its flipped
  // triangles), so a checker can look right over a flipped frame; displacement (along grad w)
  // and textures over w ranges fold.  The figure near the surfaces says which part of the
  // volume it is: deep inside a layer the harmonic <u,v> turns freely.
  if (q.flipped_fraction > 0.10) {
    char pct[128];
    std::snprintf(pct, sizeof pct,
                  "%.0f %% of the voxels' uvw frames are flipped (%.0f %% within 2 voxels of the "
                  "outer surface and the layers; ",
                  100 * q.flipped_fraction, 100 * q.flipped_near_surfaces);
    out.push_back(std::string(pct) +
                  "the cranium and the tooth CT give 1-6 % in all): there <u,v> is mirrored or "
                  "w runs against the depth, which folds displacement and textures over w "
                  "ranges (--keep-stages writes flipped.nrrd: where); another --skeleton-open "
                  "or --skeleton-from-layer, a smoother object (--close, a smaller --open) or, "
                  "on a downsampled grid, a finer one usually helps");
  }
  if (q.outer_uv_coverage < 0.5)
    out.push_back("the uv of the outer surface covers " +
                  std::to_string(int(std::lround(100 * q.outer_uv_coverage))) +
                  " % of the texture square: a texture on it shows only that part");
  for (const auto& l : p.layers)
    if (l.uv_coverage < 0.5)
      out.push_back("the uv of layer " + l.name + " covers " +
                    std::to_string(int(std::lround(100 * l.uv_coverage))) +
                    " % of the texture square: a texture on it shows only that part");
  return out;
}

nlohmann::ordered_json pipeline_report(const PipelineResult& r) {
  using json = nlohmann::ordered_json;
  const ParamVolume& p = r.param;
  const ParamQuality& q = p.quality;
  json layers = json::array();
  layers.push_back(
      {{"name", "outer"}, {"w", 1.0}, {"d", p.d_o}, {"uv_coverage", q.outer_uv_coverage}});
  for (const auto& l : p.layers)
    layers.push_back({{"name", l.name},
                      {"w", l.w},
                      {"w_source", l.user_w ? "user" : "d_f/d_o"},
                      {"d_f", l.d_f},
                      {"shell_voxels", l.shell_voxels},
                      {"uv_coverage", l.uv_coverage}});
  json seam_nodes = json::array(), seam_paths = json::array();
  for (const Index3& v : r.cut.seam.nodes) seam_nodes.push_back({v[0], v[1], v[2]});
  for (const auto& path : r.cut.seam.paths)
    seam_paths.push_back({{"a", path.a}, {"b", path.b}, {"voxels", path.voxels.size()}});
  const SkeletonTree& t = r.skeleton.tree;
  json tries = json::array();
  for (const OpeningTry& o : r.opening_tries) {
    json j{{"radius", o.radius}, {"seconds", o.seconds}};
    if (o.failure.empty())
      j["branches"] = o.branches, j["outer_surface_folded"] = o.outer_folded;
    else
      j["failure"] = o.failure;
    tries.push_back(j);
  }
  return json{
      {"layers", layers},
      {"skeleton",
       {{"source", r.skeleton_source},
        {"nodes", t.nodes.size()},
        {"leaves", t.leaves()},
        {"forks", t.forks()},
        {"branches", t.branches.size()},
        {"open_radius", r.skeleton_open},
        {"open_tries", tries},
        {"voxels_outside_innermost_layer", r.skeleton_outside_innermost}}},
      {"seam_tree",
       {{"nodes", seam_nodes},
        {"paths", seam_paths},
        {"length_voxels", r.cut.seam.length},
        {"isomorphic", r.cut.isomorphic}}},
      {"cut",
       {{"triangles", r.cut.geometry.triangles.size()},
        {"springs_total", r.cut.lattice.springs_total},
        {"springs_cut", r.cut.lattice.springs_cut},
        {"voxels_next_to_cut", p.cut_adjacent}}},
      {"quality",
       {{"relative_residual", q.relative_residual},
        {"boundary_relative_residual", q.boundary_residual},
        {"separated_springs", q.separated_springs},
        {"seam_nodes_reordered", q.seam_nodes_reordered},
        {"outer_surface_folded", q.outer_folded},
        {"flipped_fraction", q.flipped_fraction},
        {"jacobian_voxels", q.jacobian_voxels},
        {"flipped_near_surfaces", q.flipped_near_surfaces},
        {"near_surface_voxels", q.near_surface_voxels},
        {"w_monotone_fraction", q.w_monotone_fraction},
        {"islands", q.islands},
        {"solver_iterations", q.iterations}}},
      {"warnings", r.warnings},
      {"seconds",
       {{"skeleton", r.seconds_skeleton},
        {"cut", r.seconds_cut},
        {"boundary_uv", p.seconds_boundary_uv},
        {"relax", p.seconds_relax},
        {"relax_uv", p.seconds_relax_uv},
        {"relax_w", p.seconds_relax_w},
        {"linear_solves", p.seconds_solve},
        {"w_adaption", p.seconds_adapt},
        {"quality", p.seconds_quality},
        {"opening_search", r.seconds_search},
        {"total", r.seconds_skeleton + r.seconds_cut + r.seconds_param + r.seconds_search}}}};
}

void write_surface_uv_vtp(const std::filesystem::path& path, const Mask& outer,
                          const ParamVolume& p) {
  const Mask surf = outer_surface(outer);
  std::string pts, us, vs, conn, off;
  std::size_t n = 0;
  char buf[128];
  for (std::size_t i = 0; i < surf.data.size(); ++i) {
    if (!surf.data[i]) continue;
    const Index3 v = outer.geom.unlinear(i);
    const Vec3 w = outer.geom.index_to_world(
        {static_cast<double>(v[0]), static_cast<double>(v[1]), static_cast<double>(v[2])});
    std::snprintf(buf, sizeof buf, "%.6g %.6g %.6g ", w[0], w[1], w[2]);
    pts += buf;
    std::snprintf(buf, sizeof buf, "%.7g ", static_cast<double>(p.u[i]));
    us += buf;
    std::snprintf(buf, sizeof buf, "%.7g ", static_cast<double>(p.v[i]));
    vs += buf;
    conn += std::to_string(n) + " ";
    ++n;
    off += std::to_string(n) + " ";
  }
  const std::string N = std::to_string(n);
  std::string s =
      "<?xml version=\"1.0\"?>\n<VTKFile type=\"PolyData\" version=\"1.0\" "
      "byte_order=\"LittleEndian\" header_type=\"UInt64\">\n  <PolyData>\n";
  s += "    <Piece NumberOfPoints=\"" + N + "\" NumberOfVerts=\"" + N +
       "\" NumberOfLines=\"0\" NumberOfStrips=\"0\" NumberOfPolys=\"0\">\n";
  s += "      <PointData Scalars=\"u\">\n        <DataArray type=\"Float32\" Name=\"u\" "
       "format=\"ascii\">" +
       us +
       "</DataArray>\n        <DataArray type=\"Float32\" Name=\"v\" "
       "format=\"ascii\">" +
       vs + "</DataArray>\n      </PointData>\n";
  s += "      <Points>\n        <DataArray type=\"Float64\" NumberOfComponents=\"3\" "
       "format=\"ascii\">" +
       pts + "</DataArray>\n      </Points>\n";
  s += "      <Verts>\n        <DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">" +
       conn + "</DataArray>\n        <DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">" +
       off + "</DataArray>\n      </Verts>\n    </Piece>\n  </PolyData>\n</VTKFile>\n";
  write_text_atomically(path, s);
}

}  // namespace strata
