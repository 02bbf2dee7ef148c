// The isosurface, the uv read back from a parametrization volume, the seam cut and the CGAL
// baselines, on phantoms with a natural parametrization (render/analytic_uvw.h).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <numbers>
#include <string>
#include <vector>

#include "strata/eval/baselines.h"
#include "strata/eval/evaluate.h"
#include "strata/eval/mesh.h"
#include "strata/eval/plot.h"
#include "strata/eval/readback.h"
#include "strata/render/analytic_uvw.h"
#include "strata/volume/phantom.h"

namespace strata::eval {
namespace {

/// The sphere phantom's isosurface at 500 measured with its analytic uvw (padded as evaluate()
/// pads it).
SurfaceEval analytic_sphere(int size, const EvalOptions& opt) {
  const PhantomOptions po{.size = size};
  const Phantom ph = make_phantom(PhantomKind::sphere, po);
  const render::UvwVolume uvw = pad_uvw(render::analytic_uvw(PhantomKind::sphere, po), 2, 0.25f);
  return evaluate_surface(ph.volume, uvw, {.iso = 500}, opt);
}

TEST(Isosurface, SphereIsClosedAndOnTheLevelSet) {
  const PhantomOptions po{.size = 40};
  const Phantom ph = make_phantom(PhantomKind::sphere, po);
  const TriMesh m = isosurface(ph.volume, 500);
  ASSERT_GT(m.triangles.size(), 1000u);
  EXPECT_EQ(euler_characteristic(m), 2);  // a closed genus-0 surface
  EXPECT_TRUE(boundary_loops(m).empty());
  int comps = 0;
  triangle_components(m, &comps);
  EXPECT_EQ(comps, 1);
  // The phantom's ramp is linear across the boundary, so the vertices lie near the zero set
  // (within the clamp of the interpolation and the ramp's curvature).
  double worst = 0;
  const PhantomDistance dist = phantom_distance_field(PhantomKind::sphere, po);
  for (const auto& p : m.points) worst = std::max(worst, std::abs(dist(0, p)));
  EXPECT_LT(worst, 0.5);
  // Outward orientation: the signed volume (divergence theorem) is positive, about 4/3 pi r^3.
  double vol = 0;
  for (const auto& f : m.triangles) {
    const auto &a = m.points[f[0]], &b = m.points[f[1]], &c = m.points[f[2]];
    vol += (a[0] * (b[1] * c[2] - b[2] * c[1]) - a[1] * (b[0] * c[2] - b[2] * c[0]) +
            a[2] * (b[0] * c[1] - b[1] * c[0])) /
           6;
  }
  const double r = ph.facts["layers"][0]["radius"].get<double>();
  EXPECT_NEAR(vol, 4.0 / 3.0 * std::numbers::pi * r * r * r, 0.03 * vol);
}

TEST(Isosurface, StepCoarsensTheMesh) {
  const Phantom ph = make_phantom(PhantomKind::sphere, {.size = 40});
  const TriMesh fine = isosurface(ph.volume, 500, 1), coarse = isosurface(ph.volume, 500, 2);
  EXPECT_LT(coarse.triangles.size() * 3, fine.triangles.size());
  EXPECT_EQ(euler_characteristic(coarse), 2);
}

TEST(Readback, NaturalSphereHasTheLatLongStretch) {
  // u = azimuth / 2pi, v = polar / pi on a sphere of radius R: S_u = 2 pi R sin(theta),
  // S_v = pi R, so L2^2 = pi^2 R^2 (4 <sin^2> + 1) / 2 with <sin^2> = 2/3 over the sphere, and
  // normalised by sqrt(1 / (4 pi R^2)): L2 = sqrt(pi) / 2 * sqrt(11 / 6) = 1.2000.
  EvalOptions opt;
  opt.baselines = false;
  const SurfaceEval s = analytic_sphere(48, opt);
  const Stretch& st = s.stretch.at("strata");
  const double expected = std::sqrt(std::numbers::pi) / 2 * std::sqrt(11.0 / 6.0);
  EXPECT_NEAR(st.l2, expected, 0.05 * expected);
  RecordProperty("l2", std::to_string(st.l2));
  EXPECT_LT(double(st.flipped), 0.01 * double(st.triangles)) << st.flipped;
  // The seam (azimuth 0) is cut: its triangles are a thin band.
  EXPECT_GT(s.info["seam_triangles"].get<std::size_t>(), 0u);
  EXPECT_LT(s.info["seam_area_fraction"].get<double>(), 0.05);
  EXPECT_TRUE(s.info["is_disc"].get<bool>());
}

}  // namespace
}  // namespace strata::eval

namespace strata::eval {
namespace {

SurfaceEval sphere_with_baselines(int size) { return analytic_sphere(size, EvalOptions{}); }

TEST(Baselines, NoFlipsOnADiscLikePhantomSurface) {
  // The lower half of the sphere phantom: its isosurface is a hemisphere, open where the grid
  // ends, a disc with a round boundary.
  const Phantom ph = make_phantom(PhantomKind::sphere, {.size = 32});
  Grid<float> half;
  half.geom = ph.volume.geom;
  half.geom.dims[2] = 16;
  half.data.assign(ph.volume.data.begin(), ph.volume.data.begin() + 32 * 32 * 16);
  const DiscResult disc = largest_disc(isosurface(half, 500));
  ASSERT_TRUE(disc.is_disc);
  EXPECT_EQ(disc.holes_filled, 0u);
  const auto results = cgal_parametrizations(disc.mesh);
  ASSERT_EQ(results.size(), baseline_methods().size());
  for (const BaselineUv& b : results) {
    ASSERT_TRUE(b.ok) << b.method << ": " << b.error;
    const Stretch st = sander_stretch(disc.mesh.points, b.uv, disc.mesh.triangles);
    RecordProperty(b.method + "_l2", std::to_string(st.l2));
    EXPECT_EQ(st.flipped, 0u) << b.method;
    EXPECT_EQ(st.triangles + st.degenerate, disc.mesh.triangles.size()) << b.method;
    EXPECT_GE(st.l2, 1.0 - 1e-9) << b.method;  // the lower bound of the normalised stretch
    // A hemisphere flattens with modest stretch (a map to the disc of its own area: about 1.1).
    EXPECT_LT(st.l2, 2.0) << b.method;
  }
  // Fig. 16's render: both colours of the checkerboard show, and hidden triangles are grey.
  std::vector<bool> draw(disc.mesh.triangles.size(), true);
  const auto img =
      checker_render(disc.mesh.points, results[0].uv, disc.mesh.triangles, draw, 30, -60, 128, 8);
  std::size_t light = 0, dark = 0;
  for (std::size_t p = 0; p < img.rgba.size(); p += 4) {
    if (img.rgba[p + 2] > img.rgba[p] + 40) ++dark;                        // the blue squares
    if (img.rgba[p] > 100 && img.rgba[p] > img.rgba[p + 2] + 10) ++light;  // the cream squares
  }
  EXPECT_GT(dark, 500u);
  EXPECT_GT(light, 500u);
  auto red_pixels = [](const render::Image& im) {
    std::size_t n = 0;
    for (std::size_t p = 0; p < im.rgba.size(); p += 4)
      if (im.rgba[p] > 90 && im.rgba[p + 1] < im.rgba[p] / 4 && im.rgba[p + 2] < im.rgba[p] / 4)
        ++n;
    return n;
  };
  EXPECT_EQ(red_pixels(img), 0u);  // no flipped triangle
  // A fold: the uv beyond u = 0.6 reflected back over it flips the triangles there, drawn red.
  std::vector<Vec2> folded = results[0].uv;
  double lo = 1e300, hi = -1e300;
  for (const auto& x : folded) lo = std::min(lo, x[0]), hi = std::max(hi, x[0]);
  const double c = lo + 0.6 * (hi - lo);
  for (auto& x : folded)
    if (x[0] > c) x[0] = 2 * c - x[0];
  const auto fold =
      checker_render(disc.mesh.points, folded, disc.mesh.triangles, draw, 30, -60, 128, 8);
  EXPECT_GT(red_pixels(fold), 200u);
  draw.assign(draw.size(), false);
  const auto grey =
      checker_render(disc.mesh.points, results[0].uv, disc.mesh.triangles, draw, 30, -60, 128, 8);
  for (std::size_t p = 0; p < grey.rgba.size(); p += 4)
    ASSERT_TRUE(grey.rgba[p] == grey.rgba[p + 1] && grey.rgba[p + 1] == grey.rgba[p + 2]);
}

TEST(Evaluate, TheRelativeDeltaProfileIsEachCurveOverItsSurfaceValue) {
  const PhantomOptions po{.size = 32};
  const Grid<float> scan = make_phantom(PhantomKind::sphere, po).volume;
  const render::UvwVolume uvw = render::analytic_uvw(PhantomKind::sphere, po);
  EvalOptions opt;
  opt.baselines = opt.harmonic = false;
  opt.phantom_size = 24;
  opt.torus_closures.clear();
  opt.sweep_settings.clear();
  opt.checker_size = opt.raycast_size = 0;
  EXPECT_FALSE(evaluate(scan, uvw, opt).json["delta_profile"].contains("plotted"));
  opt.delta_relative = true;
  const auto dp = evaluate(scan, uvw, opt).json["delta_profile"];
  EXPECT_TRUE(dp["relative_to_outer_bin"].get<bool>());
  for (const char* key : {"input", "cylinder_natural", "cylinder_strata"}) {
    const auto mean = dp[key]["mean"].get<std::vector<double>>();
    const auto shown = dp["plotted"][key].get<std::vector<double>>();
    ASSERT_EQ(shown.size(), mean.size()) << key;
    std::size_t outer = mean.size() - 1;
    while (outer > 0 && !(mean[outer] > 0)) --outer;
    EXPECT_DOUBLE_EQ(shown[outer], 1.0) << key;
    for (std::size_t i = 0; i < mean.size(); ++i)
      EXPECT_NEAR(shown[i] * mean[outer], mean[i], 1e-12 * std::max(1.0, mean[i])) << key << i;
  }
  // The natural cylinder's distortion falls as 1 / w: well above the surface's at w = 0.25.
  const auto natural = dp["plotted"]["cylinder_natural"].get<std::vector<double>>();
  EXPECT_GT(natural[natural.size() / 4], 2.0);
}

TEST(Baselines, TableIsIdenticalAcrossRuns) {
  const SurfaceEval a = sphere_with_baselines(24), b = sphere_with_baselines(24);
  ASSERT_EQ(a.stretch.size(), b.stretch.size());
  for (const auto& [m, st] : a.stretch) {
    const Stretch& o = b.stretch.at(m);
    EXPECT_EQ(st.l2, o.l2) << m;
    EXPECT_EQ(st.l2_raw, o.l2_raw) << m;
    EXPECT_EQ(st.linf, o.linf) << m;
    EXPECT_EQ(st.flipped, o.flipped) << m;
  }
}

/// The appended arrays of a binary .vtp as mesh_vtp writes it, read as a reader of the format
/// would: each DataArray's offset into the block after "_", a UInt64 byte count, the bytes.
struct VtpFile {
  std::size_t points = 0, polys = 0;
  std::map<std::string, std::string> arrays;  // name -> bytes ("points" for the Points array)
  std::string tcoords;
};

std::size_t attribute(const std::string& text, std::size_t from, const std::string& key) {
  const std::size_t at = text.find(key + "=\"", from);
  EXPECT_NE(at, std::string::npos) << key;
  return at == std::string::npos ? 0 : std::stoul(text.substr(at + key.size() + 2));
}

VtpFile parse_vtp(const std::string& file) {
  VtpFile v;
  const std::size_t block = file.find("<AppendedData encoding=\"raw\">");
  EXPECT_NE(block, std::string::npos);
  const std::size_t data = file.find('_', block) + 1;
  const std::string head = file.substr(0, block);
  v.points = attribute(head, 0, "NumberOfPoints");
  v.polys = attribute(head, 0, "NumberOfPolys");
  if (const std::size_t t = head.find("TCoords=\""); t != std::string::npos)
    v.tcoords = head.substr(t + 9, head.find('"', t + 9) - t - 9);
  for (std::size_t at = head.find("<DataArray"); at != std::string::npos;
       at = head.find("<DataArray", at + 1)) {
    const std::string tag = head.substr(at, head.find("/>", at) - at);
    std::string name = "points";
    if (const std::size_t n = tag.find("Name=\""); n != std::string::npos)
      name = tag.substr(n + 6, tag.find('"', n + 6) - n - 6);
    const std::size_t offset = attribute(tag, 0, "offset");
    std::uint64_t bytes = 0;
    std::memcpy(&bytes, file.data() + data + offset, sizeof bytes);
    EXPECT_LE(data + offset + 8 + bytes, file.size()) << name;
    v.arrays[name] = file.substr(data + offset + 8, bytes);
  }
  return v;
}

template <class T>
std::vector<T> values(const VtpFile& v, const std::string& name) {
  EXPECT_TRUE(v.arrays.count(name)) << name;
  if (!v.arrays.count(name)) return {};
  const std::string& b = v.arrays.at(name);
  std::vector<T> out(b.size() / sizeof(T));
  std::memcpy(out.data(), b.data(), out.size() * sizeof(T));
  return out;
}

// --meshes' file: read back as a reader of the format would, its points, triangles and each
// method's uv give that method's stretch again, its per-triangle L2 adds up to the table's, and
// its flipped triangles are the table's.
TEST(Evaluate, TheMeshFileHoldsEachMethodsUvAndStretch) {
  EvalOptions opt;
  opt.meshes = true;
  opt.checker_size = 0;
  const SurfaceEval s = analytic_sphere(24, opt);
  ASSERT_FALSE(s.vtp.empty());
  ASSERT_EQ(s.stretch.size(), 6u);
  opt.meshes = false;
  EXPECT_TRUE(analytic_sphere(24, opt).vtp.empty());
  const VtpFile v = parse_vtp(s.vtp);
  EXPECT_EQ(v.tcoords, "uv_strata");
  const auto xyz = values<double>(v, "points");
  const auto conn = values<std::int32_t>(v, "connectivity");
  const auto offsets = values<std::int32_t>(v, "offsets");
  const auto filler = values<float>(v, "filler");
  ASSERT_EQ(xyz.size(), 3 * v.points);
  ASSERT_EQ(conn.size(), 3 * v.polys);
  ASSERT_EQ(offsets.size(), v.polys);
  ASSERT_EQ(filler.size(), v.polys);
  for (std::size_t t = 0; t < v.polys; ++t) ASSERT_EQ(offsets[t], std::int32_t(3 * (t + 1)));
  std::vector<Vec3> p(v.points);
  for (std::size_t i = 0; i < v.points; ++i) p[i] = {xyz[3 * i], xyz[3 * i + 1], xyz[3 * i + 2]};
  std::vector<std::array<std::int32_t, 3>> tris(v.polys);
  std::vector<bool> use(v.polys);
  for (std::size_t t = 0; t < v.polys; ++t) {
    tris[t] = {conn[3 * t], conn[3 * t + 1], conn[3 * t + 2]};
    for (const std::int32_t c : tris[t]) ASSERT_LT(std::size_t(c), v.points);
    use[t] = filler[t] == 0;
  }
  EXPECT_EQ(std::size_t(std::count(use.begin(), use.end(), true)),
            s.info["disc_triangles"].get<std::size_t>());
  const TriMesh mesh{p, tris};
  for (const auto& [method, st] : s.stretch) {
    const auto uvf = values<float>(v, "uv_" + method);
    const auto l2 = values<float>(v, "l2_" + method);
    const auto flipped = values<float>(v, "flipped_" + method);
    ASSERT_EQ(uvf.size(), 2 * v.points) << method;
    ASSERT_EQ(l2.size(), v.polys) << method;
    std::vector<Vec2> uv(v.points);
    for (std::size_t i = 0; i < v.points; ++i) uv[i] = {uvf[2 * i], uvf[2 * i + 1]};
    const Stretch again = sander_stretch(p, uv, tris, &use);
    EXPECT_NEAR(again.l2, st.l2, 1e-4 * st.l2) << method;  // uv as Float32
    EXPECT_EQ(std::size_t(std::count(flipped.begin(), flipped.end(), 1.0f)), st.flipped) << method;
    double sum = 0, area = 0;
    for (std::size_t t = 0; t < v.polys; ++t) {
      if (!use[t] || flipped[t] == 1.0f) {
        EXPECT_TRUE(std::isnan(l2[t])) << method << " " << t;
        continue;
      }
      ASSERT_TRUE(std::isfinite(l2[t])) << method << " " << t;
      const double a3 = triangle_area(mesh, t);
      sum += a3 * double(l2[t]) * double(l2[t]);
      area += a3;
    }
    EXPECT_NEAR(std::sqrt(sum / area), st.l2, 1e-4 * st.l2) << method;
  }
}

}  // namespace
}  // namespace strata::eval

namespace strata::eval {
namespace {

// The table's empty rows explained on stderr: a surface that is no disc after the cut, and a
// method that failed, each get their line naming the surface; a surface with every baseline
// gets none.
TEST(BaselineWarnings, OneLinePerSurfaceWithoutItsRows) {
  nlohmann::ordered_json r;
  r["surfaces"]["iso:500"] = {{"is_disc", true}};
  EXPECT_TRUE(baseline_warnings(r).empty());
  r["surfaces"]["iso:226:3"] = {{"is_disc", false},
                                {"baselines_error", "Euler characteristic -223, a disc has 1"}};
  r["surfaces"]["iso:750"] = {{"is_disc", true}, {"error_lscm", "the solver failed"}};
  const std::vector<std::string> w = baseline_warnings(r);
  ASSERT_EQ(w.size(), 2u);
  EXPECT_EQ(w[0],
            "iso:226:3: the cut surface is not a disc (Euler characteristic -223, a disc has 1); "
            "no baseline rows");
  EXPECT_EQ(w[1], "iso:750: lscm failed: the solver failed");
}

}  // namespace
}  // namespace strata::eval

namespace strata::eval {
namespace {

/// Pixels of `img` in the box [x0, x1) x [y0, y1) darker than 128 in every channel (text ink).
int dark_pixels(const render::Image& img, int x0, int y0, int x1, int y1) {
  int n = 0;
  for (int y = std::max(0, y0); y < std::min(img.height, y1); ++y)
    for (int x = std::max(0, x0); x < std::min(img.width, x1); ++x) {
      const std::uint8_t* p = img.at(x, y);
      n += p[0] < 128 && p[1] < 128 && p[2] < 128;
    }
  return n;
}

// A plot reads on its own: the line runs where its values map in the plot area, in its colour; the
// tick values, the axes' names and the title put ink in the margins, which stay white without them;
// the legend shows the series' colour in the top right corner.
TEST(LinePlot, AxesTicksTitleAndLegendWhereTheyBelong) {
  // y = 2x on [0, 1], plotted up to y = 8: the line stays in the lower quarter.
  const Series s{{0, 0.5, 1}, {0, 1, 2}, {}, Rgb{200, 30, 30}, "measured"};
  const PlotText text{"A title", "w", "fraction"};
  const render::Image img = line_plot({s}, 0, 1, 0, 8, text);
  const PlotArea a = plot_area(text, img.width, img.height);
  const auto is_red = [&](double fx, double fy) {
    const int x = int(std::lround(a.left + fx * (a.right - a.left)));
    const int y = int(std::lround(a.bottom - fy * (a.bottom - a.top)));
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const std::uint8_t* p = img.at(x + dx, y + dy);
        if (p[0] > 150 && p[1] < 80 && p[2] < 80) return true;
      }
    return false;
  };
  EXPECT_TRUE(is_red(0.25, 0.0625));
  EXPECT_TRUE(is_red(0.5, 0.125));
  EXPECT_TRUE(is_red(0.75, 0.1875));
  EXPECT_FALSE(is_red(0.25, 0.5));
  // Margins: ticks left of and below the area, the x name under them, the title above.
  EXPECT_GT(dark_pixels(img, 0, a.top, a.left - 2, a.bottom), 100);
  EXPECT_GT(dark_pixels(img, a.left, a.bottom + 2, a.right, img.height), 60);
  EXPECT_GT(dark_pixels(img, a.left, 0, a.right, a.top - 2), 30);
  const render::Image bare = line_plot({s}, 0, 1, 0, 8);
  const PlotArea b = plot_area({}, bare.width, bare.height);
  EXPECT_GT(b.top, 0);
  EXPECT_EQ(dark_pixels(bare, b.left, 0, b.right, b.top - 2), 0);  // no title, no ink above
  // The legend: red and ink in the top right corner of the area, not in the top left.
  int red = 0, left_red = 0;
  for (int y = a.top + 2; y < a.top + 30; ++y)
    for (int x = a.left + 2; x < a.right - 2; ++x) {
      const std::uint8_t* p = img.at(x, y);
      const bool r = p[0] > 150 && p[1] < 80 && p[2] < 80;
      (x > (a.left + a.right) / 2 ? red : left_red) += r;
    }
  EXPECT_GT(red, 10);
  EXPECT_EQ(left_red, 0);
}

}  // namespace
}  // namespace strata::eval
