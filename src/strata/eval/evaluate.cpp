#include "strata/eval/evaluate.h"

#include <algorithm>
#include <charconv>
#include <chrono>
#include <cmath>
#include <fstream>
#include <iomanip>
#include <limits>
#include <map>
#include <sstream>
#include <utility>

#include "strata/eval/baselines.h"
#include "strata/eval/mesh.h"
#include "strata/eval/readback.h"
#include "strata/eval/sweep.h"
#include "strata/eval/volume_metrics.h"
#include "strata/param/parametrize.h"
#include "strata/param/pipeline.h"
#include "strata/render/analytic_uvw.h"
#include "strata/render/renderer.h"
#include "strata/render/scene.h"
#include "strata/util/error.h"
#include "strata/util/timing.h"
#include "strata/volume/classify.h"
#include "strata/volume/orientation.h"
#include "strata/volume/phantom.h"

namespace strata::eval {

namespace {

nlohmann::ordered_json stretch_json(const Stretch& s) {
  return {{"l2", s.l2},
          {"linf", s.linf},
          {"l2_raw", s.l2_raw},
          {"flipped", s.flipped},
          {"l2_trimmed", s.l2_trimmed},
          {"l2_median", s.l2_median},
          // Infinite (flipped triangles hold half the area) is written as null: JSON has no inf.
          {"l2_median_flips_infinite", std::isfinite(s.l2_median_flips_infinite)
                                           ? nlohmann::ordered_json(s.l2_median_flips_infinite)
                                           : nlohmann::ordered_json(nullptr)},
          {"flipped_area_fraction", s.flipped_area_fraction},
          {"linf_raw", s.linf_raw},
          {"triangles", s.triangles},
          {"degenerate", s.degenerate},
          {"mirrored", s.mirrored}};
}

/// A method's name as the table and the pictures give it.
std::string method_label(const std::string& key) {
  static const std::map<std::string, std::string> names{
      {"strata", "Strata (read back)"}, {"floater", "Floater (MVC)"}, {"conformal", "conformal"},
      {"barycentric", "barycentric"},   {"authalic", "authalic"},     {"lscm", "LSCM"}};
  const auto it = names.find(key);
  return it == names.end() ? key : it->second;
}

nlohmann::ordered_json profile_json(const DeltaProfile& d) {
  return {{"w", d.w_center},  {"mean", d.mean},   {"std", d.stddev},
          {"count", d.count}, {"pairs", d.pairs}, {"seam_pairs", d.seam_pairs}};
}

/// uv scaled uniformly into the unit square (its bounding box), so that every method's
/// checkerboard has squares of comparable size whatever the extent of its uv domain.
std::vector<Vec2> unit_box(const std::vector<Vec2>& uv) {
  double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
  for (const auto& q : uv)
    for (int a = 0; a < 2; ++a) lo[a] = std::min(lo[a], q[a]), hi[a] = std::max(hi[a], q[a]);
  const double ext = std::max({hi[0] - lo[0], hi[1] - lo[1], 1e-12});
  std::vector<Vec2> out(uv.size());
  for (std::size_t i = 0; i < uv.size(); ++i)
    out[i] = {(uv[i][0] - lo[0]) / ext, (uv[i][1] - lo[1]) / ext};
  return out;
}

/// The lowest and highest value of the scan (0, 0 when empty).
std::pair<float, float> value_range(const Grid<float>& scan) {
  if (scan.data.empty()) return {0.0f, 0.0f};
  const auto [lo, hi] = std::minmax_element(scan.data.begin(), scan.data.end());
  return {*lo, *hi};
}

/// The surface's key in the report: "iso:500", sealed "iso:750:3" (two --iso of one value and
/// different sealing are two surfaces).
std::string surface_name(const SurfaceSpec& sp) {
  // The shortest decimal that reads back as the isovalue: "500", "0.1", "500.0001".
  char buf[32];
  const auto end = std::to_chars(buf, buf + sizeof buf, sp.iso).ptr;
  std::string s = "iso:" + std::string(buf, end);
  if (sp.close >= 0) s += ":" + std::to_string(sp.close);
  return s;
}

}  // namespace

SurfaceSpec parse_surface_spec(const std::string& given) {
  SurfaceSpec s;
  // "iso:500" as --outer and --layer write it: the same surface as "500".
  const std::string text = given.rfind("iso:", 0) == 0 ? given.substr(4) : given;
  const auto colon = text.rfind(':');
  try {
    std::size_t used = 0;
    const std::string v = text.substr(0, colon);
    s.iso = std::stof(v, &used);
    if (used != v.size() || !std::isfinite(s.iso)) throw std::invalid_argument("value");
    if (colon != std::string::npos) {
      const std::string r = text.substr(colon + 1);
      s.close = std::stoi(r, &used);
      if (used != r.size() || s.close < 0 || s.close > 64) throw std::invalid_argument("radius");
    }
  } catch (const std::exception&) {
    throw InputError("--iso " + given,
                     "expected V or iso:V (an isovalue) or V:R (sealed, "
                     "closing radius R in 0..64)");
  }
  return s;
}

Grid<float> sealed_field(const Grid<float>& scan, float iso, int close, const Mask* outer) {
  Mask region;
  region.geom = scan.geom;
  region.data.resize(scan.data.size());
  for (std::size_t n = 0; n < scan.data.size(); ++n) region.data[n] = scan.data[n] >= iso;
  region = clean_mask(std::move(region),
                      {.largest = true, .fill_cavities = true, .close_radius = close});
  if (outer) region = solid_layer_region(region, *outer);
  const auto [lo, hi] = value_range(scan);
  const float delta = std::max(1e-3f * (hi - lo), 1e-6f);
  Grid<float> f = scan;
  for (std::size_t n = 0; n < f.data.size(); ++n) {
    if (region.data[n])
      f.data[n] = std::max(f.data[n], iso + delta);
    else
      f.data[n] = std::min(f.data[n], iso - delta);
  }
  return f;
}

SurfaceEval evaluate_surface(const Grid<float>& scan, const render::UvwVolume& uvw,
                             const SurfaceSpec& surface, const EvalOptions& opt,
                             const Mask* outer) {
  SurfaceEval out;
  const float iso = surface.iso;
  out.name = surface_name(surface);
  auto& info = out.info;
  const auto t0 = std::chrono::steady_clock::now();
  const TriMesh mesh =
      surface.close >= 0 ? isosurface(sealed_field(scan, iso, surface.close, outer), iso, opt.step)
                         : isosurface(scan, iso, opt.step);
  info["sealed_close_radius"] = surface.close;
  info["step"] = opt.step;
  info["vertices"] = mesh.points.size();
  info["triangles"] = mesh.triangles.size();
  if (mesh.triangles.empty()) {
    info["error"] = "no isosurface at this value";
    return out;
  }
  const SurfaceUv suv = read_back_uv(mesh, uvw, opt.tau, 0);  // uvw is padded by evaluate()
  info["seam_triangles"] = suv.seam_triangles;
  info["seam_area_fraction"] = suv.seam_area_fraction;
  info["invalid_triangles"] = suv.invalid_triangles;
  info["invalid_area_fraction"] = suv.invalid_area_fraction;
  // A parametrization of this scan's object gives every point of its isosurfaces a (u, v, w)
  // (0 % without one on the real scans' and the phantoms' surfaces); most of the area without
  // one is another object's parametrization, whose figures on the fragments left would compare
  // nothing (a sphere measured with a cylinder's uvw came out "lower" than CGAL's).
  if (suv.invalid_area_fraction > 0.5)
    throw InputError("uvw", out.name + ": gives no (u, v, w) on " +
                                std::to_string(int(std::lround(100 * suv.invalid_area_fraction))) +
                                " % of this isosurface's area: it is not the parametrization of "
                                "the object this isosurface bounds (another object's or scan's, "
                                "or an isovalue outside the parametrized object)");
  if (suv.invalid_area_fraction > 0.05)
    info["warning"] = "the uvw gives no (u, v, w) on " +
                      std::to_string(int(std::lround(100 * suv.invalid_area_fraction))) +
                      " % of this isosurface's area; every method is measured on the rest only";

  // The surface cut along the seam: every triangle that straddles it (or has no uv) removed.
  std::vector<bool> keep(mesh.triangles.size());
  for (std::size_t t = 0; t < keep.size(); ++t) keep[t] = !suv.seam[t] && !suv.invalid[t];
  std::vector<std::int32_t> cut_vertex_of;
  const TriMesh cut = submesh(mesh, keep, &cut_vertex_of);
  const DiscResult disc = largest_disc(cut);
  info["components"] = disc.components;
  info["dropped_triangles"] = disc.dropped_triangles;
  info["dropped_area_fraction"] = disc.dropped_area_fraction;
  info["holes_filled"] = disc.holes_filled;
  info["vertices_split"] = disc.vertices_split;
  info["euler"] = disc.euler;
  info["is_disc"] = disc.is_disc;

  // Stretch in world units (the scan's spacing), on the disc's own triangles (not the fillers).
  TriMesh world = disc.mesh;
  for (auto& p : world.points) p = scan.geom.index_to_world(p);
  std::vector<bool> use(world.triangles.size());
  for (std::size_t t = 0; t < use.size(); ++t) use[t] = !disc.filler[t];
  info["disc_triangles"] = std::count(use.begin(), use.end(), true);
  std::vector<Vec2> strata_uv(world.points.size(), Vec2{0, 0});
  for (std::size_t v = 0; v < strata_uv.size(); ++v)
    if (disc.vertex_of[v] >= 0) strata_uv[v] = suv.uv[cut_vertex_of[disc.vertex_of[v]]];
  // The mesh file's arrays (EvalOptions::meshes), one pair per method measured.
  std::vector<MeshArray> point_arrays, cell_arrays;
  auto measure = [&](const std::string& method, const std::vector<Vec2>& uv) {
    std::vector<float> l2;
    out.stretch[method] =
        sander_stretch(world.points, uv, world.triangles, &use, opt.meshes ? &l2 : nullptr);
    if (!opt.meshes) return;
    MeshArray tc{"uv_" + method, 2, {}}, flipped{"flipped_" + method, 1, {}};
    tc.values.reserve(2 * uv.size());
    for (const Vec2& x : uv) tc.values.insert(tc.values.end(), {float(x[0]), float(x[1])});
    flipped.values.resize(l2.size());
    for (std::size_t t = 0; t < l2.size(); ++t) {
      flipped.values[t] = std::isinf(l2[t]) ? 1.0f : 0.0f;
      if (std::isinf(l2[t])) l2[t] = std::numeric_limits<float>::quiet_NaN();  // colour maps
    }
    point_arrays.push_back(std::move(tc));
    cell_arrays.push_back({"l2_" + method, 1, std::move(l2)});
    cell_arrays.push_back(std::move(flipped));
  };
  measure("strata", strata_uv);
  auto render_checker = [&](const std::string& method, const std::vector<Vec2>& uv) {
    if (opt.checker_size > 0) {
      out.checker[method] = checker_render(world.points, method == "strata" ? uv : unit_box(uv),
                                           world.triangles, use, 30, 20, opt.checker_size);
      caption_image(out.checker[method], method_label(method) + ", " + out.name);
    }
  };
  render_checker("strata", strata_uv);
  {
    // Strata on every triangle with uv off the seam (all components): for reference.
    TriMesh all_world = mesh;
    for (auto& p : all_world.points) p = scan.geom.index_to_world(p);
    info["strata_all_surface"] =
        stretch_json(sander_stretch(all_world.points, suv.uv, all_world.triangles, &keep));
  }
  info["seconds_mesh_readback"] = seconds_since(t0);
  auto write_vtp = [&] {
    if (!opt.meshes) return;
    MeshArray filler{"filler", 1, {}};
    for (const bool f : disc.filler) filler.values.push_back(f ? 1.0f : 0.0f);
    cell_arrays.push_back(std::move(filler));
    out.vtp = mesh_vtp(world, point_arrays, cell_arrays, "uv_strata");
  };
  if (!opt.baselines) {
    write_vtp();
    return out;
  }
  if (!disc.is_disc) {
    info["baselines_error"] = "Euler characteristic " + std::to_string(disc.euler) +
                              ", a disc has 1: CGAL's parametrizations need a disc";
    write_vtp();
    return out;
  }
  for (const BaselineUv& b : cgal_parametrizations(world)) {
    info["seconds_" + b.method] = b.seconds;
    if (!b.ok) {
      info["error_" + b.method] = b.error;
      continue;
    }
    measure(b.method, b.uv);
    render_checker(b.method, b.uv);
  }
  write_vtp();
  return out;
}

EvalReport evaluate(const Grid<float>& scan, const render::UvwVolume& uvw, const EvalOptions& opt,
                    const ProgressFn& progress) {
  if (!scan.geom.same_grid(uvw.geom))
    throw InputError("eval", "the scan and the parametrization volume are not on the same grid");
  EvalReport r;
  auto& j = r.json;
  auto report = [&](std::string_view stage, double f) {
    if (progress) progress(stage, f);
  };
  const auto [value_lo, value_hi] = value_range(scan);
  std::vector<std::string> specs;
  for (const auto& sp : opt.surfaces) {
    specs.push_back(surface_name(sp));
    if (std::count(specs.begin(), specs.end(), specs.back()) > 1)
      throw InputError("--iso " + specs.back(), "given twice");
    // Inside is value >= iso: no surface unless some voxels are below and some reach it.
    if (!(sp.iso > value_lo && sp.iso <= value_hi)) {
      std::ostringstream why;
      why << "no isosurface there: the scan's values run from " << value_lo << " to " << value_hi;
      throw InputError("--iso " + specs.back(), why.str());
    }
  }
  j["options"] = {{"surfaces", specs},   {"step", opt.step},
                  {"tau", opt.tau},      {"baselines", opt.baselines},
                  {"bins", opt.bins},    {"phantom_size", opt.phantom_size},
                  {"pad", opt.pad},      {"delta_relative", opt.delta_relative},
                  {"meshes", opt.meshes}};
  nlohmann::ordered_json stretch = nlohmann::ordered_json::object(),
                         surfaces = nlohmann::ordered_json::object(),
                         seconds = nlohmann::ordered_json::object();
  Mask object;  // the parametrized object, which sealed surfaces are layers of
  object.geom = uvw.geom;
  object.data.resize(uvw.data.size());
  for (std::size_t n = 0; n < object.data.size(); ++n) object.data[n] = uvw.data[n][3] > 0.5f;
  // Before any surface's minutes of baselines: an unsealed surface's boundary voxels (at or
  // above its isovalue, a face neighbour below) must mostly lie on the parametrized object
  // (themselves or a face neighbour valid), so that another object's parametrization is refused
  // at once rather than after the earlier surfaces' baselines.  evaluate_surface checks the
  // exact area fraction; a sealed surface is a layer of the object by construction.
  {
    const Index3 n = scan.dims();
    auto at = [&](std::int64_t x, std::int64_t y, std::int64_t z) {
      return std::size_t(x + n[0] * (y + n[1] * z));
    };
    for (const auto& sp : opt.surfaces) {
      if (sp.close >= 0) continue;
      std::size_t boundary = 0, covered = 0;
      for (std::int64_t z = 0; z < n[2]; ++z)
        for (std::int64_t y = 0; y < n[1]; ++y)
          for (std::int64_t x = 0; x < n[0]; ++x) {
            if (!(scan(x, y, z) >= sp.iso)) continue;
            bool edge = false, valid = object.data[at(x, y, z)] != 0;
            const std::int64_t d[6][3] = {{1, 0, 0},  {-1, 0, 0}, {0, 1, 0},
                                          {0, -1, 0}, {0, 0, 1},  {0, 0, -1}};
            for (const auto& o : d) {
              const std::int64_t X = x + o[0], Y = y + o[1], Z = z + o[2];
              if (X < 0 || Y < 0 || Z < 0 || X >= n[0] || Y >= n[1] || Z >= n[2]) {
                edge = true;
                continue;
              }
              edge = edge || scan(X, Y, Z) < sp.iso;
              valid = valid || object.data[at(X, Y, Z)] != 0;
            }
            if (!edge) continue;
            ++boundary;
            covered += valid ? 1 : 0;
          }
      if (boundary > 0 && 2 * covered < boundary)
        throw InputError(
            "uvw", surface_name(sp) + ": gives no (u, v, w) on " +
                       std::to_string(int(
                           std::lround(100.0 * double(boundary - covered) / double(boundary)))) +
                       " % of this isosurface's voxels: it is not the parametrization of the "
                       "object this isosurface bounds (another object's or scan's, or an "
                       "isovalue outside the parametrized object)");
    }
  }
  const render::UvwVolume padded = pad_uvw(uvw, opt.pad, opt.tau);
  for (std::size_t i = 0; i < opt.surfaces.size(); ++i) {
    report("isosurfaces", double(i) / double(opt.surfaces.size()));
    const SurfaceEval s = evaluate_surface(scan, padded, opt.surfaces[i], opt, &object);
    nlohmann::ordered_json row = nlohmann::ordered_json::object();
    for (const std::string& m : table_methods())
      if (auto it = s.stretch.find(m); it != s.stretch.end()) row[m] = stretch_json(it->second);
    stretch[s.name] = row;
    nlohmann::ordered_json info = s.info;
    for (auto it = info.begin(); it != info.end();) {
      if (it.key().rfind("seconds", 0) == 0) {
        seconds[s.name][it.key()] = it.value();
        it = info.erase(it);
      } else {
        ++it;
      }
    }
    surfaces[s.name] = info;
    for (const auto& [method, img] : s.checker)
      r.images["checker_" + std::to_string(i) + "_" + method + ".png"] = img;
    if (!s.vtp.empty()) r.files["mesh_" + std::to_string(i) + ".vtp"] = s.vtp;
  }
  j["stretch"] = stretch;
  j["surfaces"] = surfaces;

  // Fig. 18: the delta profile of the input, and of the capped cylinder, natural and Strata's.
  report("delta profile", 0);
  const DeltaProfile input_profile = delta_profile(uvw, opt.bins, opt.tau);
  nlohmann::ordered_json dp;
  dp["input"] = profile_json(input_profile);
  std::vector<Series> series{{input_profile.w_center, input_profile.mean, input_profile.stddev,
                              Rgb{200, 30, 30}, "this parametrization (world units)"}};
  if (opt.phantom_size > 0) {
    const auto t0 = std::chrono::steady_clock::now();
    const PhantomOptions po{.size = opt.phantom_size};
    const DeltaProfile nat =
        delta_profile(render::analytic_uvw(PhantomKind::cylinder, po), opt.bins, opt.tau);
    dp["cylinder_natural"] = profile_json(nat);
    const Phantom ph = make_phantom(PhantomKind::cylinder, po);
    Mask outer = clean_mask(classify(Volume{ph.volume}, parse_spec("iso:500")),
                            {.largest = true, .fill_cavities = true});
    const PipelineResult pr = parametrize_volume(outer, {});
    const DeltaProfile cyl = delta_profile(render::to_uvw(pr.param), opt.bins, opt.tau);
    dp["cylinder_strata"] = profile_json(cyl);
    series.push_back(
        {nat.w_center, nat.mean, nat.stddev, Rgb{30, 30, 200}, "phantom, natural (per voxel)"});
    series.push_back({cyl.w_center, cyl.mean, cyl.stddev, Rgb{30, 150, 30},
                      "phantom, the pipeline (per voxel)"});
    seconds["cylinder_phantom"] = seconds_since(t0);
  }
  dp["relative_to_outer_bin"] = opt.delta_relative;
  if (opt.delta_relative) {
    const char* keys[] = {"input", "cylinder_natural", "cylinder_strata"};
    for (std::size_t k = 0; k < series.size(); ++k) {
      Series& s = series[k];
      // The outermost bin with pairs: the curve's value on the surface.
      double outer = 0;
      for (std::size_t i = s.y.size(); i-- > 0 && outer <= 0;) outer = s.y[i];
      if (outer <= 0) continue;
      for (double& y : s.y) y /= outer;
      for (double& e : s.err) e /= outer;
      dp["plotted"][keys[k]] = s.y;
      // Each curve is its own ratio now: the units of the raw profiles no longer apply.
      const std::string_view units[] = {" (world units)", " (per voxel)"};
      for (const std::string_view u : units)
        if (const auto at = s.name.find(u); at != std::string::npos) s.name.erase(at, u.size());
      s.name += " (relative)";
    }
  }
  double ymax = 0;
  for (const auto& s : series)
    for (std::size_t i = 0; i < s.y.size(); ++i) ymax = std::max(ymax, s.y[i] + s.err[i]);
  dp["plot_y_max"] = nice_ceiling(ymax);  // the axis' top, as the caption gives it
  j["delta_profile"] = dp;
  r.images["delta_profile.png"] =
      line_plot(series, 0, 1, 0, nice_ceiling(ymax),
                {"Fig. 18: delta profile", "w",
                 opt.delta_relative ? "delta / delta at the surface (mean, 1 s.d. band)"
                                    : "|delta uv| / |delta p| (mean, 1 s.d. band)"});

  // Fig. 17: w of the pipeline against harmonic w, histograms and mid slices.
  report("harmonic w", 0);
  const std::vector<bool> valid = valid_voxels(uvw);
  const std::vector<float> w = w_of(uvw);
  nlohmann::ordered_json wh;
  wh["bins"] = opt.bins;
  const auto hs = w_histogram(w, valid, opt.bins);
  wh["strata"] = hs;
  std::vector<float> w_shown = w;
  for (std::size_t n = 0; n < w_shown.size(); ++n)
    if (!valid[n]) w_shown[n] = std::nanf("");
  const Index3& d = uvw.geom.dims;
  auto to_fraction = [](const std::vector<std::size_t>& h) {
    double total = 0;
    for (auto c : h) total += double(c);
    std::vector<double> f;
    for (auto c : h) f.push_back(total > 0 ? double(c) / total : 0);
    return f;
  };
  std::vector<double> centers;
  for (int b = 0; b < opt.bins; ++b) centers.push_back((b + 0.5) / opt.bins);
  std::vector<Series> hist{{centers, to_fraction(hs), {}, Rgb{200, 30, 30}, "the pipeline's w"}};
  r.images["w_strata_z.png"] = slice_image(w_shown, d, uvw.geom.spacing, 2, d[2] / 2);
  r.images["w_strata_y.png"] = slice_image(w_shown, d, uvw.geom.spacing, 1, d[1] / 2);
  if (opt.harmonic) {
    const HarmonicW h = harmonic_w(uvw);
    const auto hh = w_histogram(h.w, valid, opt.bins);
    wh["harmonic"] = hh;
    wh["harmonic_solve"] = {{"skeleton_voxels", h.skeleton_voxels},
                            {"surface_voxels", h.surface_voxels},
                            {"relative_residual", h.relative_residual}};
    seconds["harmonic"] = h.seconds;
    hist.push_back({centers, to_fraction(hh), {}, Rgb{30, 30, 200}, "harmonic w"});
    r.images["w_harmonic_z.png"] = slice_image(h.w, d, uvw.geom.spacing, 2, d[2] / 2);
    r.images["w_harmonic_y.png"] = slice_image(h.w, d, uvw.geom.spacing, 1, d[1] / 2);
  }
  double hmax = 0;
  for (const auto& s : hist)
    for (double y : s.y) hmax = std::max(hmax, y);
  // A fraction: the axis never runs past 1.
  const double hist_top = std::min(1.0, nice_ceiling(hmax * 1.05));
  wh["plot_y_max"] = hist_top;
  j["w_histogram"] = wh;
  r.images["w_histogram.png"] = line_plot(
      hist, 0, 1, 0, hist_top, {"Fig. 17: w against harmonic w", "w", "fraction of the voxels"});
  // Fig. 13: the torus segment from nearly open to nearly closed, each parametrized by the
  // pipeline, and the share of the parameter cube it reaches.
  if (opt.phantom_size > 0 && !opt.torus_closures.empty()) {
    report("torus series", 0);
    const auto t0 = std::chrono::steady_clock::now();
    nlohmann::ordered_json ts = nlohmann::ordered_json::array();
    std::vector<double> xs, ys_uvw, ys_uv, ys_layer;
    for (double c : opt.torus_closures) {
      const PhantomOptions po{.size = opt.phantom_size, .torus_closure = c};
      const Phantom ph = make_phantom(PhantomKind::torus, po);
      Mask outer = clean_mask(classify(Volume{ph.volume}, parse_spec("iso:500")),
                              {.largest = true, .fill_cavities = true});
      nlohmann::ordered_json row{{"closure", c}};
      try {
        // The inner torus segment is a layer of interest, as in the figure: its <u,v> is the
        // outer surface's carried inwards, and how much of the uv square it reaches shows how
        // the map degrades as the outer segment closes around it.
        LayerOfInterest inner{
            "inner torus segment", classify(Volume{ph.volume}, parse_spec("iso:1500")), {}};
        const PipelineResult pr = parametrize_volume(outer, {inner});
        const CubeCoverage cov = cube_coverage(render::to_uvw(pr.param));
        row["cube_coverage"] = cov.uvw;
        row["uv_coverage"] = cov.uv;
        row["flipped_fraction"] = pr.param.quality.flipped_fraction;
        if (!pr.param.layers.empty()) {
          row["layer_w"] = pr.param.layers[0].w;
          row["layer_uv_coverage"] = pr.param.layers[0].uv_coverage;
        }
        xs.push_back(c);
        ys_uvw.push_back(cov.uvw);
        ys_uv.push_back(cov.uv);
        ys_layer.push_back(pr.param.layers.empty() ? 0.0 : pr.param.layers[0].uv_coverage);
      } catch (const InputError& e) {
        row["error"] = e.what();  // the limit itself: e.g. a segment that closes into genus 1
      }
      ts.push_back(row);
    }
    j["torus_series"] = ts;
    seconds["torus_series"] = seconds_since(t0);
    r.images["torus_series.png"] =
        line_plot({{xs, ys_uvw, {}, Rgb{200, 30, 30}, "parameter cube cells reached"},
                   {xs, ys_uv, {}, Rgb{30, 30, 200}, "uv square cells reached"},
                   {xs, ys_layer, {}, Rgb{30, 150, 30}, "... by the inner segment's shell"}},
                  0, 1, 0, 1, {"Fig. 13: the torus series", "closure", "coverage"});
  }
  // Fig. 11: the paper's skeleton settings on an elongated and a branching phantom.
  if (opt.phantom_size > 0 && !opt.sweep_settings.empty()) {
    report("skeleton sweep", 0);
    const auto t0 = std::chrono::steady_clock::now();
    std::vector<SweepSetting> settings;
    for (const auto& [order, share] : opt.sweep_settings) settings.push_back({order, share});
    nlohmann::ordered_json sw = nlohmann::ordered_json::array();
    for (PhantomKind kind : {PhantomKind::cylinder, PhantomKind::hand}) {
      const Phantom ph = make_phantom(kind, {.size = opt.phantom_size});
      const Mask mask = clean_mask(classify(Volume{ph.volume}, parse_spec("iso:500")),
                                   {.largest = true, .fill_cavities = true});
      for (SweepCell& c : skeleton_sweep(mask, settings)) {
        const std::string name = "sweep_" + std::string(to_string(kind)) + "_m" +
                                 std::to_string(c.order) + "_d" +
                                 std::to_string(int(std::lround(c.divergence_percent))) + ".png";
        nlohmann::ordered_json row{{"phantom", to_string(kind)},
                                   {"order", c.order},
                                   {"divergence_percent", c.divergence_percent},
                                   {"leaves", c.leaves},
                                   {"forks", c.forks},
                                   {"branches", c.branches},
                                   {"skeleton_voxels", c.skeleton_voxels},
                                   {"outside_voxels", c.outside_voxels},
                                   {"cut_triangles", c.cut_triangles},
                                   {"image", name}};
        if (!c.error.empty()) row["error"] = c.error;
        sw.push_back(row);
        r.images[name] = std::move(c.image);
      }
    }
    j["skeleton_sweep"] = sw;
    seconds["skeleton_sweep"] = seconds_since(t0);
  }
  // Fig. 15: each surface ray cast with the checkerboard of <u,v> (no layer of interest needed:
  // the parametrization is the volume's, so internal isosurfaces have their uv too).
  if (opt.raycast_size > 0 && !opt.surfaces.empty()) {
    report("ray-cast checkerboards", 0);
    const auto t0 = std::chrono::steady_clock::now();
    render::Renderer ren;
    const auto [mn, mx] = std::minmax_element(scan.data.begin(), scan.data.end());
    const float ramp = 1e-3f * std::max(1.0f, *mx - *mn);
    // Only the parametrized object: the scan farther than a voxel from it (a CT's table and
    // headrest, noise in the air) is blanked, so that the picture shows what was measured.
    Grid<float> shown = scan;
    const Index3 n = scan.dims();
    auto valid_at = [&](std::int64_t x, std::int64_t y, std::int64_t z) {
      return x >= 0 && y >= 0 && z >= 0 && x < n[0] && y < n[1] && z < n[2] &&
             uvw.data[std::size_t(x + n[0] * (y + n[1] * z))][3] > 0.5f;
    };
    for (std::int64_t z = 0; z < n[2]; ++z)
      for (std::int64_t y = 0; y < n[1]; ++y)
        for (std::int64_t x = 0; x < n[0]; ++x) {
          bool near = false;
          for (int dz = -1; dz <= 1 && !near; ++dz)
            for (int dy = -1; dy <= 1 && !near; ++dy)
              for (int dx = -1; dx <= 1 && !near; ++dx) near = valid_at(x + dx, y + dy, z + dz);
          if (!near) shown(x, y, z) = *mn;
        }
    // Shown as strata render shows the scan: the patient upright (the uvw copied only when the
    // scan's axes need reordering: it is 16 bytes a voxel).
    if (nearest_world_axes(scan.geom.direction).identity()) {
      ren.set_volume(shown);
      ren.set_uvw(uvw);
    } else {
      render::UvwVolume shown_uvw = uvw;
      render::orient_for_display(shown, &shown_uvw);
      ren.set_volume(shown);
      ren.set_uvw(shown_uvw);
    }
    for (std::size_t i = 0; i < opt.surfaces.size(); ++i) {
      render::Scene scene;
      render::RenderSettings& s = scene.settings;
      s.width = s.height = opt.raycast_size;
      s.debug = render::DebugView::checker;
      const float iso = opt.surfaces[i].iso;
      s.tf.points = {{iso - ramp, {1, 1, 1, 0}}, {iso, {1, 1, 1, 1}}};
      s.hit_threshold = iso;
      render::frame_camera(scene, shown);  // on the surface, all round
      r.images["raycast_" + std::to_string(i) + ".png"] = ren.render(s, /*picking=*/false).color;
    }
    seconds["raycast"] = seconds_since(t0);
  }
  j["seconds"] = seconds;
  report("done", 1);
  return r;
}

std::vector<std::string> baseline_warnings(const nlohmann::ordered_json& report) {
  std::vector<std::string> out;
  if (!report.contains("surfaces")) return out;
  for (const auto& s : report["surfaces"].items()) {
    if (s.value().contains("error"))
      out.push_back(s.key() + ": " + s.value()["error"].get<std::string>() + "; no rows");
    if (s.value().contains("warning"))
      out.push_back(s.key() + ": " + s.value()["warning"].get<std::string>());
    if (s.value().contains("baselines_error"))
      out.push_back(s.key() + ": the cut surface is not a disc (" +
                    s.value()["baselines_error"].get<std::string>() + "); no baseline rows");
    for (const auto& e : s.value().items())
      if (e.key().rfind("error_", 0) == 0)
        out.push_back(s.key() + ": " + e.key().substr(6) +
                      " failed: " + e.value().get<std::string>());
  }
  return out;
}

std::string stretch_table_markdown(const nlohmann::ordered_json& report) {
  std::ostringstream md;
  const auto& st = report.at("stretch");
  md << "| method |";
  for (const auto& s : st.items())
    md << " " << s.key()
       << " L2 raw | L2 | L2 99.9 % | median | median, flips inf | Linf | flipped |";
  md << "\n|---|";
  for (std::size_t i = 0; i < st.size(); ++i) md << "---|---|---|---|---|---|---|";
  md << "\n";
  md.setf(std::ios::fixed);
  for (const std::string& key : table_methods()) {
    md << "| " << method_label(key) << " |";
    for (const auto& s : st.items()) {
      if (!s.value().contains(key)) {
        md << " - | - | - | - | - | - | - |";
        continue;
      }
      const auto& v = s.value()[key];
      md.precision(3);
      md << " " << v["l2_raw"].get<double>() << " | " << v["l2"].get<double>() << " | "
         << v["l2_trimmed"].get<double>() << " | " << v["l2_median"].get<double>() << " | ";
      if (v["l2_median_flips_infinite"].is_null())
        md << "inf";
      else
        md << v["l2_median_flips_infinite"].get<double>();
      md << " | " << v["linf"].get<double>() << " | " << v["flipped"].get<std::size_t>() << " ("
         << std::setprecision(1) << 100 * v["flipped_area_fraction"].get<double>() << " %) |";
    }
    md << "\n";
  }
  return md.str();
}

std::string stretch_table_csv(const nlohmann::ordered_json& report) {
  std::ostringstream csv;
  csv << "surface,method,l2_raw,l2,l2_trimmed,l2_median,linf,linf_raw,flipped,degenerate,"
         "triangles,l2_median_flips_infinite,flipped_area_fraction\n";
  csv.precision(9);
  for (const auto& s : report.at("stretch").items())
    for (const std::string& key : table_methods()) {
      if (!s.value().contains(key)) continue;
      const auto& v = s.value()[key];
      csv << s.key() << "," << key << "," << v["l2_raw"].get<double>() << ","
          << v["l2"].get<double>() << "," << v["l2_trimmed"].get<double>() << ","
          << v["l2_median"].get<double>() << "," << v["linf"].get<double>() << ","
          << v["linf_raw"].get<double>() << "," << v["flipped"].get<std::size_t>() << ","
          << v["degenerate"].get<std::size_t>() << "," << v["triangles"].get<std::size_t>() << ",";
      // Infinite (null in the JSON): "inf", which spreadsheets and numpy read as infinity.
      if (v["l2_median_flips_infinite"].is_null())
        csv << "inf";
      else
        csv << v["l2_median_flips_infinite"].get<double>();
      csv << "," << v["flipped_area_fraction"].get<double>() << "\n";
    }
  return csv.str();
}

}  // namespace strata::eval
