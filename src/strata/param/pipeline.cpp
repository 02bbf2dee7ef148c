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

/// Failures of steps 1-3 that another opening radius can change (a simpler skeleton tree, a seam
/// tree that fits the surface); anything else (a bad option, a cancel) is no reason to retry.
bool radius_dependent(const InputError& e) {
  const std::string& s = e.subject();
  const std::string& r = e.reason();
  auto has = [&r](const char* t) { return r.find(t) != std::string::npos; };
  if (s == "skeleton") return has("removes the whole object");
  if (s == "seam tree")
    return has("cannot connect seam nodes") || has("not isomorphic") || has("cannot place");
  if (s == "cut") return has("splits the object");
  if (s == "cut geometry") return true;
  if (s == "boundary uv")
    return has("Euler tour") || has("not on the outer surface") || has("visits a voxel twice");
  return false;
}

/// A failure as the search reports it: without the advice to try a larger --skeleton-open (what
/// the search does) that the errors carry.
std::string search_reason(const InputError& e, int radius, const std::string& what) {
  if (e.reason().find("removes the whole object") != std::string::npos)
    return "skeleton: opening by " + std::to_string(radius) + " voxels removes the whole " + what;
  std::string t = e.what();
  // The seam tree's hint is a parenthesis at the end, the Euler tour's a clause.
  if (const auto q = t.rfind(" (the outer surface is too narrow"); q != std::string::npos)
    t.erase(q);
  else if (const auto h = t.find("; try a larger --skeleton-open"); h != std::string::npos)
    t.erase(h);
  return t;
}

/// PipelineOptions::search_open: steps 1-3 per radius until one's outer surface folds at most
/// opt.fold_limit; fills r's skeleton, cut, skeleton_open, opening_tries and seconds, and `step3`
/// with the kept radius's boundary uv.  Only the try at hand is held (a try's lattice and
/// surface are as large as the potential field's budget allows): where no radius meets the
/// limit, the least folded one's steps 1-3 run again.
void search_opening(const Mask& outer, const Mask& skeleton_of, const std::string& what,
                    const PipelineOptions& opt, const ProgressFn& progress, PipelineResult& r,
                    BoundaryUv& step3, double& seconds_step3) {
  std::vector<int> radii{opt.skeleton.open_radius};
  for (const int x : opt.open_radii)
    if (x > radii.back()) radii.push_back(x);
  struct Try {
    SkeletonResult skeleton;
    Cut cut;
    BoundaryUv uv;
    double s_skeleton = 0, s_cut = 0, s_uv = 0;
  };
  bool cancelled = false;  // the caller's callback threw: passed on, never a radius's failure
  auto run = [&](int radius) {
    const std::string prefix = "skeleton-open " + std::to_string(radius) + ": ";
    const ProgressFn named = progress ? ProgressFn([&](std::string_view stage, double f) {
      try {
        progress(prefix + std::string(stage), f);
      } catch (...) {
        cancelled = true;
        throw;
      }
    })
                                      : ProgressFn{};
    Try k;
    SkeletonOptions so = opt.skeleton;
    so.open_radius = radius;
    auto t0 = Clock::now();
    k.skeleton = curve_skeleton(skeleton_of, so, named);
    k.s_skeleton = seconds_since(t0);
    t0 = Clock::now();
    k.cut = volumetric_cut(outer, k.skeleton.tree, opt.cut, named);
    k.s_cut = seconds_since(t0);
    t0 = Clock::now();
    if (named) named("boundary uv", 0);
    k.uv = boundary_uv(outer, k.cut, opt.param.boundary);
    if (named) named("boundary uv", 1);
    k.s_uv = seconds_since(t0);
    return k;
  };
  std::optional<Try> kept;
  int best_radius = -1;
  double best_fold = 2, all_seconds = 0;
  for (const int radius : radii) {
    OpeningTry t;
    t.radius = radius;
    const auto start = Clock::now();
    std::optional<Try> k;
    try {
      k = run(radius);
      t.branches = k->skeleton.tree.branches.size();
      t.outer_folded = k->uv.folded_fraction;
    } catch (const InputError& e) {
      // A memory limit holds at every radius (the field's box is the mask's); a cancel or a bad
      // option is the caller's.
      if (cancelled || dynamic_cast<const MemoryLimitError*>(&e) || !radius_dependent(e)) throw;
      t.failure = search_reason(e, radius, what);
    }
    t.seconds = seconds_since(start);
    all_seconds += t.seconds;
    r.opening_tries.push_back(t);
    if (!k) {
      // An opening that removes the object removes it at every larger radius too.
      if (t.failure.find("removes the whole") != std::string::npos) break;
      continue;
    }
    if (t.outer_folded < best_fold) best_fold = t.outer_folded, best_radius = radius;
    if (t.outer_folded <= opt.fold_limit) {
      kept = std::move(k);
      break;
    }
  }
  if (best_radius < 0) {
    std::string tries;
    for (const auto& t : r.opening_tries)
      tries += (tries.empty() ? "" : "; ") + std::to_string(t.radius) + ": " + t.failure;
    throw InputError("--skeleton-open auto",
                     "no opening radius gave a seam tree (" + tries +
                         "); a larger --close (a smoother surface) may help");
  }
  if (!kept) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "--skeleton-open auto: no radius kept the outer surface's map from folding "
                  "over more than %.0f %%; radius %d, the least folded (%.0f %%), is used",
                  100 * opt.fold_limit, best_radius, 100 * best_fold);
    r.warnings.push_back(buf);
    const auto start = Clock::now();
    kept = run(best_radius);  // deterministic: the same steps 1-3 as its try
    all_seconds += seconds_since(start);
  }
  r.skeleton_open = best_radius;
  r.skeleton = std::move(kept->skeleton);
  r.cut = std::move(kept->cut);
  step3 = std::move(kept->uv);
  r.seconds_skeleton = kept->s_skeleton;
  r.seconds_cut = kept->s_cut;
  seconds_step3 = kept->s_uv;
  r.seconds_search = all_seconds - kept->s_skeleton - kept->s_cut - kept->s_uv;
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
    search_opening(outer, skeleton_of,
                   opt.skeleton_from_layer ? "innermost layer (" + inner->name + ")" : "object",
                   opt, progress, r, step3, seconds_step3);
  }
  bool inner_is_shell = false;
  if (inner) {
    // A layer that fills little of its own bounding box is a shell, open (a skull open at the
    // foramen magnum or the scan's edge) or thin: no skeleton lies inside it, and one computed
    // from its voxels (--skeleton-from-layer) runs through the shell itself.  A ball fills 52 %
    // of its box, an open skull about a tenth.
    const VoxelBox vb = voxel_box(inner_region);
    double box = 1;
    for (std::size_t a = 0; a < 3; ++a)
      box *= double(std::max<std::int64_t>(0, vb.hi[a] - vb.lo[a] + 1));
    inner_is_shell = double(inner_count) < 0.25 * box;
    if (opt.skeleton_from_layer && inner_is_shell)
      r.warnings.push_back("--skeleton-from-layer: the innermost layer of interest (" +
                           inner->name +
                           ") is a shell (open, or thin; it fills little of its bounding box), "
                           "so its skeleton runs through the shell itself; the outer object's "
                           "skeleton (without the option) usually folds the map less");
    r.skeleton_outside_innermost = skeleton_outside_fraction(r.skeleton.tree, inner_region);
    if (!opt.skeleton_from_layer && r.skeleton_outside_innermost > opt.outside_warning_fraction) {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.1f %%", 100.0 * r.skeleton_outside_innermost);
      // For a shell nothing is to be done: a note, not a warning (a skull gives it every run).
      if (inner_is_shell)
        r.notes.push_back("the curve-skeleton lies outside the innermost layer of interest (" +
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
  const QualityContext context{.skeleton_from_layer = opt.skeleton_from_layer,
                               .inner_is_shell = inner_is_shell,
                               .searched_open = opt.search_open,
                               .skeleton_open = r.skeleton_open};
  for (auto& w : quality_warnings(r.param, context)) r.warnings.push_back(std::move(w));
  return r;
}

std::vector<std::string> quality_warnings(const ParamVolume& p, const QualityContext& c) {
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
  if (q.flipped_fraction > 0.08) {
    char pct[128];
    std::snprintf(pct, sizeof pct,
                  "%.0f %% of the voxels' uvw frames are flipped (%.0f %% within 2 voxels of the "
                  "outer surface and the layers",
                  100 * q.flipped_fraction, 100 * q.flipped_near_surfaces);
    // Which surface, where there are layers: the outer surface's map, or a layer's shell.
    std::string where = pct;
    if (!p.layers.empty()) {
      char one[64];
      std::snprintf(one, sizeof one, ": the outer surface %.0f %%", 100 * q.flipped_near_outer);
      where += one;
      for (const auto& l : p.layers) {
        std::snprintf(one, sizeof one, " %.0f %%", 100 * l.flipped_near);
        where += ", " + l.name + one;
      }
    }
    where += "; ";
    // Only what the run has not done already.
    std::string tries;
    auto add = [&tries](const std::string& t) { tries += (tries.empty() ? "" : ", ") + t; };
    if (c.searched_open)
      add("a larger --skeleton-open than the " + std::to_string(c.skeleton_open) +
          " that auto chose (it judges the outer surface's map alone)");
    else
      add("another --skeleton-open (auto, the default, searches)");
    if (c.skeleton_from_layer)
      add("the outer object's skeleton (without --skeleton-from-layer)");
    else if (!p.layers.empty() && !c.inner_is_shell)
      add("--skeleton-from-layer");
    add("a smoother object (--close, a smaller --open) or, on a downsampled grid, a finer one");
    out.push_back(where +
                  "the README's commands give 1-6 % in all): there <u,v> is mirrored or w runs "
                  "against the depth, which folds displacement and textures over w ranges "
                  "(--keep-stages writes flipped.nrrd: where); try " +
                  tries);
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
  layers.push_back({{"name", "outer"},
                    {"w", 1.0},
                    {"d", p.d_o},
                    {"uv_coverage", q.outer_uv_coverage},
                    {"flipped_near", q.flipped_near_outer},
                    {"near_voxels", q.near_outer_voxels}});
  for (const auto& l : p.layers)
    layers.push_back({{"name", l.name},
                      {"w", l.w},
                      {"w_source", l.user_w ? "user" : "d_f/d_o"},
                      {"d_f", l.d_f},
                      {"shell_voxels", l.shell_voxels},
                      {"uv_coverage", l.uv_coverage},
                      {"flipped_near", l.flipped_near},
                      {"near_voxels", l.near_voxels}});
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
      {"notes", r.notes},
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
