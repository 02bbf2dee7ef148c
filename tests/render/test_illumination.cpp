// Volumetric illumination ([UBAT] Fig. 9): the light volume's propagation (shadows on the far
// side of what faces the light, chromatic forward scattering, independent of the thread count),
// its effect in the ray caster (an occluded cavity is darker than an open surface of the same
// material, which Phong shading cannot tell apart), its cache (a camera move recomputes nothing)
// and the scene key `illumination`.
#include <gtest/gtest.h>

#include <cmath>

#include "strata/render/illumination.h"
#include "strata/render/renderer.h"
#include "strata/render/scene.h"
#include "strata/util/error.h"
#include "support/support.h"

namespace strata::render {
namespace {

Extinction empty_extinction(const Index3& dims) {
  Extinction e;
  e.dims = dims;
  const auto m = float(std::max({dims[0], dims[1], dims[2]}));
  for (int a = 0; a < 3; ++a) e.voxel[a] = 1.0f / m;
  e.opacity_length = 1.0f / m;
  const std::size_t n = std::size_t(dims[0] * dims[1] * dims[2]);
  e.alpha.assign(n, 0.0f);
  e.colour.assign(n, Vec3f{1, 1, 1});
  return e;
}

std::size_t at(const Index3& d, std::int64_t i, std::int64_t j, std::int64_t k) {
  return std::size_t(i + d[0] * (j + d[1] * k));
}

/// The voxel index with `axis` at `pos` and the other two at the centre.
std::size_t centre_at(const Index3& d, int axis, std::int64_t pos) {
  Index3 p{d[0] / 2, d[1] / 2, d[2] / 2};
  p[std::size_t(axis)] = pos;
  return at(d, p[0], p[1], p[2]);
}

TEST(LightVolume, OpaqueSlabShadowsTheFarSideOnly) {
  const Index3 d{16, 16, 16};
  for (int axis = 0; axis < 3; ++axis)
    for (float sign : {1.0f, -1.0f}) {
      Extinction e = empty_extinction(d);
      for (std::size_t n = 0; n < e.alpha.size(); ++n) {
        const std::int64_t p[3] = {std::int64_t(n) % 16, std::int64_t(n) / 16 % 16,
                                   std::int64_t(n) / 256};
        if (p[axis] == 7 || p[axis] == 8) e.alpha[n] = 1;
      }
      Illumination il;
      il.direction = {0, 0, 0};
      il.direction[std::size_t(axis)] = sign;
      const LightVolume lv = propagate_light(e, il, 1);
      const std::int64_t near = sign > 0 ? 12 : 3, far = sign > 0 ? 5 : 10;
      const auto& lit = lv.rgba[centre_at(d, axis, near)];
      const auto& dark = lv.rgba[centre_at(d, axis, far)];
      SCOPED_TRACE("axis " + std::to_string(axis) + " sign " + std::to_string(sign));
      EXPECT_FLOAT_EQ(lit[3], 1.0f);  // nothing between it and the light
      EXPECT_FLOAT_EQ(lit[0], 1.0f);
      EXPECT_LT(dark[3], 0.05f);
    }
}

TEST(LightVolume, ForwardScatteringPassesTheTissuesColour) {
  const Index3 d{16, 16, 16};
  Extinction e = empty_extinction(d);
  for (std::int64_t k = 8; k < 12; ++k)
    for (std::int64_t j = 0; j < 16; ++j)
      for (std::int64_t i = 0; i < 16; ++i) {
        e.alpha[at(d, i, j, k)] = 0.3f;
        e.colour[at(d, i, j, k)] = {1.0f, 0.2f, 0.2f};
      }
  Illumination il;
  il.direction = {0, 0, 1};
  il.chroma = 0.8f;
  const auto below = propagate_light(e, il, 1).rgba[at(d, 8, 8, 4)];
  EXPECT_GT(below[0], below[1] + 0.2f);  // red passes the red tissue
  EXPECT_LT(below[3], below[0]);         // the direct light is attenuated by the full alpha
  il.chroma = 0;
  const auto grey = propagate_light(e, il, 1).rgba[at(d, 8, 8, 4)];
  EXPECT_NEAR(grey[0], grey[1], 1e-6);
}

TEST(LightVolume, SameResultWithAnyThreadCount) {
  const Index3 d{80, 72, 12};
  Extinction e = empty_extinction(d);
  e.voxel = {1.0f / 80, 1.0f / 80, 2.0f / 80};  // anisotropic
  for (std::size_t n = 0; n < e.alpha.size(); ++n) {
    const std::uint32_t h = std::uint32_t(n) * 2654435761u;
    e.alpha[n] = (h >> 28) < 3 ? float(h >> 24 & 15) / 15.0f : 0.0f;
    e.colour[n] = {1.0f, float(h >> 8 & 255) / 255.0f, 0.5f};
  }
  Illumination il;
  il.direction = {0.3f, -0.5f, 0.8f};
  const LightVolume one = propagate_light(e, il, 1);
  const LightVolume three = propagate_light(e, il, 3);
  ASSERT_EQ(one.rgba.size(), three.rgba.size());
  EXPECT_TRUE(one.rgba == three.rgba);
  // Not trivially all lit.
  float lowest = 1;
  for (const auto& v : one.rgba) lowest = std::min(lowest, v[3]);
  EXPECT_LT(lowest, 0.5f);
}

TEST(LightVolume, ClassificationAveragesEachLightVoxelsBlock) {
  const Index3 d{4, 4, 4};
  std::vector<std::uint16_t> q(64);
  for (std::size_t n = 0; n < q.size(); ++n) q[n] = std::uint16_t((n % 4) * 65535 / 3);
  TransferFunction tf;
  tf.points = {{0, {0.2f, 0.4f, 0.6f, 0}}, {1, {0.2f, 0.4f, 0.6f, 1}}};
  const Extinction e = classify_for_light({q, d, {1, 1, 1}, 0, 1}, tf, 0.5f);
  ASSERT_EQ(e.dims, (Index3{2, 2, 2}));
  // x = 0, 1 average alpha 0 and 1/3; x = 2, 3 average 2/3 and 1 (within the table's steps).
  EXPECT_NEAR(e.alpha[0], 1.0 / 6, 0.01);
  EXPECT_NEAR(e.alpha[1], 5.0 / 6, 0.01);
  EXPECT_NEAR(e.colour[1][1], 0.4f, 1e-4);
  EXPECT_FLOAT_EQ(e.voxel[0], 0.5f);
}

/// A block with a deep narrow hole from its top: the hole's floor and the top face have the
/// same material and the same normal (+z); only what lies around them differs.
Grid<float> block_with_hole() {
  Geometry g;
  g.dims = {40, 40, 48};
  Grid<float> v(g, 0.0f);
  for (std::int64_t k = 4; k < 40; ++k)
    for (std::int64_t j = 4; j < 36; ++j)
      for (std::int64_t i = 4; i < 36; ++i) {
        const double x = double(i) - 19.5, y = double(j) - 19.5;
        if (k >= 12 && x * x + y * y < 25) continue;  // radius 5, 28 voxels deep
        v(i, j, k) = 1000;
      }
  return v;
}

RenderSettings looking_down() {
  RenderSettings s;
  s.width = s.height = 96;
  s.camera.elevation_deg = 89;
  s.camera.ortho = true;
  s.camera.ortho_height = 1.0f;
  s.tf.points = {{400, {0.8f, 0.8f, 0.8f, 0}}, {600, {0.8f, 0.8f, 0.8f, 1}}};
  s.light.direction = {0, 0, 1};  // towards the viewer: straight down the hole, as below
  s.light.specular = 0;
  s.illumination.direction = {0, 0, 1};
  return s;
}

struct Regions {
  double floor = 0, top = 0;  ///< mean luminance of the hole's floor and of the open top face
  int floor_px = 0, top_px = 0;
};

/// Pixels told apart by where their ray first hit (the first-hit attachment holds the hit's tc
/// without a uvw volume): the floor deep down near the hole's axis, the top face away from it.
Regions measure(const Frame& f) {
  Regions r;
  for (int y = 0; y < f.color.height; ++y)
    for (int x = 0; x < f.color.width; ++x) {
      const float* h = &f.first_hit.rgba[std::size_t(y * f.color.width + x) * 4];
      if (h[0] == 0 && h[1] == 0 && h[2] == 0) continue;
      const double rx = (h[0] - 0.5) * 40, ry = (h[1] - 0.5) * 40, rad = std::hypot(rx, ry);
      const std::uint8_t* c = f.color.at(x, y);
      const double lum = 0.2126 * c[0] + 0.7152 * c[1] + 0.0722 * c[2];
      if (h[2] < 0.4f && rad < 3) {
        r.floor += lum;
        ++r.floor_px;
      } else if (h[2] > 0.75f && rad > 9 && rad < 13) {
        r.top += lum;
        ++r.top_px;
      }
    }
  if (r.floor_px) r.floor /= r.floor_px;
  if (r.top_px) r.top /= r.top_px;
  return r;
}

TEST(VolumetricIllumination, OccludedCavityIsDarkerThanOpenSurface) {
  Renderer r;
  r.set_volume(block_with_hole());
  RenderSettings s = looking_down();
  const Regions phong = measure(r.render(s));
  ASSERT_GT(phong.floor_px, 20);
  ASSERT_GT(phong.top_px, 100);
  // Phong sees the same material and normal on both: the same brightness.
  EXPECT_NEAR(phong.floor, phong.top, 0.05 * phong.top);
  s.illumination.mode = IlluminationMode::volumetric;
  const Regions vol = measure(r.render(s));
  ASSERT_GT(vol.floor_px, 20);
  EXPECT_LT(vol.floor, 0.6 * vol.top) << "floor " << vol.floor << " top " << vol.top;
  EXPECT_GT(vol.top, 0.8 * phong.top);  // the open face stays lit
}

TEST(VolumetricIllumination, LightVolumeIsNotRecomputedWhenOnlyTheCameraMoves) {
  Renderer r;
  r.set_volume(block_with_hole());
  RenderSettings s = looking_down();
  s.width = s.height = 48;
  s.illumination.mode = IlluminationMode::volumetric;
  const int n0 = r.light_volume_updates();
  const Frame first = r.render(s);
  EXPECT_EQ(r.light_volume_updates(), n0 + 1);
  EXPECT_GT(first.light_ms, 0);
  // Camera moves, a Phong frame in between, and the shading weights: nothing to recompute.
  RenderSettings moved = s;
  moved.camera.azimuth_deg += 40;
  moved.camera.elevation_deg = 30;
  moved.camera.distance = 2.6f;
  moved.camera.ortho = false;
  const Frame second = r.render(moved);
  EXPECT_EQ(second.light_ms, 0);
  EXPECT_NE(second.color.rgba, first.color.rgba);
  RenderSettings phong = moved;
  phong.illumination.mode = IlluminationMode::phong;
  r.render(phong);
  moved.illumination.scattering = 0.9f;
  moved.illumination.occlusion = 0.5f;
  r.render(moved);
  EXPECT_EQ(r.light_volume_updates(), n0 + 1);
  // The light direction and the transfer function shape the light volume.
  moved.illumination.direction = {1, 0, 1};
  r.render(moved);
  EXPECT_EQ(r.light_volume_updates(), n0 + 2);
  moved.tf.points[1].rgba[3] = 0.5f;
  r.render(moved);
  EXPECT_EQ(r.light_volume_updates(), n0 + 3);
  r.render(moved);
  EXPECT_EQ(r.light_volume_updates(), n0 + 3);
  r.set_volume(block_with_hole());
  r.render(moved);
  EXPECT_EQ(r.light_volume_updates(), n0 + 4);
}

nlohmann::json scene_with(const nlohmann::json& illumination) {
  nlohmann::json j = nlohmann::json::parse(R"({
    "volume": {"phantom": "sphere", "size": 32},
    "size": [32, 32],
    "transfer_function": [{"value": 400, "rgba": [1, 1, 1, 0]}, {"value": 600, "rgba": [1, 1, 1, 1]}]
  })");
  j["illumination"] = illumination;
  return j;
}

TEST(IlluminationScene, ParsesAndNamesTheBadKey) {
  const Scene s = parse_scene(
      scene_with({{"mode", "volumetric"}, {"direction", {1, 0, 0}}, {"cone_angle", 30}}),
      "scene.json", ".");
  EXPECT_EQ(s.settings.illumination.mode, IlluminationMode::volumetric);
  EXPECT_EQ(s.settings.illumination.direction, (Vec3f{1, 0, 0}));
  EXPECT_EQ(s.settings.illumination.cone_angle_deg, 30.0f);
  const std::pair<nlohmann::json, std::string> cases[] = {
      {{{"mode", "raytraced"}}, "scene.json: illumination.mode: expected \"phong\""},
      {{{"cone_angle", 90}}, "scene.json: illumination.cone_angle: 90 is outside [0, 80]"},
      {{{"direction", {0, 0, 0}}}, "scene.json: illumination.direction: must not be"},
      {{{"resolution", 2}}, "scene.json: illumination.resolution: 2 is outside"},
      {{{"strength", 1}}, "scene.json: illumination.strength: unknown key"},
      {"volumetric", "scene.json: illumination: expected an object"},
  };
  for (const auto& [il, expected] : cases) {
    std::string e;
    try {
      parse_scene(scene_with(il), "scene.json", ".");
    } catch (const InputError& x) {
      e = x.what();
    }
    EXPECT_EQ(e.rfind(expected, 0), 0u) << "got: " << e << "\nexpected: " << expected;
  }
}

TEST(IlluminationScene, CliExitsTwoOnABadValueAndWritesNothing) {
  test::ScratchDir dir;
  test::write_file(dir / "s.json", scene_with({{"scattering", -1}}).dump());
  const auto r = test::run_cli("render " + test::quoted(dir / "s.json") + " -o " +
                               test::quoted(dir / "out.png"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(test::line_count(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("illumination.scattering"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "out.png"));
}

TEST(IlluminationScene, CliRendersAVolumetricScene) {
  test::ScratchDir dir;
  test::write_file(dir / "s.json", scene_with({{"mode", "volumetric"}}).dump());
  const auto r = test::run_cli("render " + test::quoted(dir / "s.json") + " -o " +
                               test::quoted(dir / "out.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "out.png"));
}

}  // namespace
}  // namespace strata::render
