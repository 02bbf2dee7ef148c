// CPU parts of the renderer: the analytic uvw, the seam-aware filter (the shader's oracle), the
// transfer function table, the procedural textures and the tonal art map, uvw files, images.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numbers>
#include <random>

#include "strata/param/pipeline.h"
#include "strata/render/analytic_uvw.h"
#include "strata/render/cpu_sampler.h"
#include "strata/render/renderer.h"
#include "strata/render/textures.h"
#include "strata/render/uvw.h"
#include "strata/util/error.h"
#include "strata/volume/classify.h"
#include "support/support.h"

namespace strata::render {
namespace {

constexpr int kSize = 48;

const UvwVolume& sphere_uvw() {
  static const UvwVolume u = analytic_uvw(PhantomKind::sphere, {.size = kSize});
  return u;
}

/// Texture coordinate of continuous voxel index (i, j, k) of an N^3 grid.
Vec3f tc_of(double i, double j, double k, int n = kSize) {
  return {float((i + 0.5) / n), float((j + 0.5) / n), float((k + 0.5) / n)};
}

TEST(AnalyticUvw, SphereCoordinatesAndValidity) {
  const UvwVolume& u = sphere_uvw();
  nlohmann::json facts = make_phantom(PhantomKind::sphere, {.size = kSize}).facts;
  const double c = facts["layers"][0]["center"][0].get<double>();
  const double R = facts["layers"][0]["radius"].get<double>();
  // On the -x axis, halfway out: azimuth pi -> u = 0.5; on the equator -> v = 0.5; w = 0.5.
  const auto i = std::int64_t(std::lround(c - R / 2)), ic = std::int64_t(std::lround(c));
  const auto& a = u(i, ic, ic);
  const double cx = double(i) - c;
  EXPECT_NEAR(a[0], 0.5, 0.03);
  EXPECT_NEAR(a[1], 0.5, 0.03);
  EXPECT_NEAR(a[2], std::abs(cx) / R, 0.03);
  EXPECT_EQ(a[3], 1.0f);
  EXPECT_EQ(u(0, 0, 0)[3], 0.0f);  // corner of the grid: outside the ball
  // On +z: polar angle 0 -> v near 0.
  EXPECT_LT(u(ic, ic, std::int64_t(std::lround(c + R - 2)))[1], 0.1f);
}

TEST(AnalyticUvw, RejectsKindsWithoutOne) {
  EXPECT_THROW(analytic_uvw(PhantomKind::hand, {.size = 40}), InputError);
}

TEST(SeamAwareFilter, KeepsOneSideAtTheSeamWhereTrilinearSmears) {
  const UvwVolume& u = sphere_uvw();
  const double c = (kSize - 1) / 2.0;
  // Just above the +x half plane (y = c + 0.1), where neighbours below have u near 1 and above
  // near 0: plain trilinear mixes them to about 0.5.
  for (double y : {c - 0.25, c - 0.1, c + 0.1, c + 0.25}) {
    const Vec3f tc = tc_of(c + 10, y, c + 0.25);
    const UvwSample seam = sample_uvw(u, tc, UvwFilter::seam_aware, 0.25f);
    const UvwSample tri = sample_uvw(u, tc, UvwFilter::trilinear, 0.25f);
    ASSERT_TRUE(seam.valid && tri.valid);
    const float dist_to_edge = std::min(seam.uvw[0], 1.0f - seam.uvw[0]);
    EXPECT_LT(dist_to_edge, 0.03f) << "y=" << y << " u=" << seam.uvw[0];
    EXPECT_GT(tri.uvw[0], 0.15f);
    EXPECT_LT(tri.uvw[0], 0.85f);
  }
  // Off the seam both agree.
  const Vec3f tc = tc_of(c - 10.3, c + 3.2, c + 1.7);
  const UvwSample a = sample_uvw(u, tc, UvwFilter::seam_aware, 0.25f);
  const UvwSample b = sample_uvw(u, tc, UvwFilter::trilinear, 0.25f);
  for (int m = 0; m < 3; ++m) EXPECT_FLOAT_EQ(a.uvw[m], b.uvw[m]);
}

// In the seam's cells of a single seam (the sphere's u = 0 against u = 1 at the same v), the
// corners one period away are unwrapped: u continues the analytic azimuth linearly through the
// cell (taken modulo 1), where dropping them held it at the nearer side's value, off by up to
// half a voxel's step of u.  Off the seam the unwrap changes nothing.
TEST(SeamAwareFilter, ContinuesASingleSeamsMapThroughItsCell) {
  const UvwVolume& u = sphere_uvw();
  const double c = (kSize - 1) / 2.0;
  const auto circular = [](double a, double b) {
    const double d = std::abs(a - b);
    return std::min(d, 1.0 - d);
  };
  double worst_unwrapped = 0, worst_dropped = 0;
  for (int s = 0; s <= 20; ++s) {
    const double x = c + 10, y = c - 0.5 + s * 0.05, z = c + 0.3;
    const Vec3f tc = tc_of(x, y, z);
    const double truth = std::fmod(std::atan2(y - c, x - c) / (2 * std::numbers::pi) + 1, 1);
    const UvwSample a = sample_uvw(u, tc, UvwFilter::seam_aware, 0.25f);
    const UvwSample b = sample_uvw(u, tc, UvwFilter::seam_aware, 0.25f, /*unwrap=*/false);
    ASSERT_TRUE(a.valid && b.valid);
    EXPECT_FLOAT_EQ(a.weight_used, a.weight_valid) << "every corner used, unwrapped";
    EXPECT_GT(a.uvw[0], -0.02f);
    EXPECT_LT(a.uvw[0], 1.02f);
    worst_unwrapped = std::max(worst_unwrapped, circular(std::fmod(a.uvw[0] + 1.0, 1.0), truth));
    worst_dropped = std::max(worst_dropped, circular(b.uvw[0], truth));
  }
  RecordProperty("worst_unwrapped", std::to_string(worst_unwrapped));
  RecordProperty("worst_dropped", std::to_string(worst_dropped));
  EXPECT_LT(worst_unwrapped, 0.002);
  EXPECT_GT(worst_dropped, 3 * worst_unwrapped);
  const Vec3f off = tc_of(c - 10.3, c + 3.2, c + 1.7);
  const UvwSample a = sample_uvw(u, off, UvwFilter::seam_aware, 0.25f);
  const UvwSample b = sample_uvw(u, off, UvwFilter::seam_aware, 0.25f, false);
  for (int m = 0; m < 3; ++m) EXPECT_FLOAT_EQ(a.uvw[m], b.uvw[m]);
}

// A forked seam tree (the hand's fingers): the two sides of its walls map to different places on
// the square's boundary, not one period apart.  In a cell whose corners jump like that (and by
// no period), the unwrap leaves them dropped: the lookup is the same with and without it.
TEST(SeamAwareFilter, AForkedSeamsWallCornersStayDropped) {
  const Phantom ph = make_phantom(PhantomKind::hand, {.size = 48});
  const Mask outer = clean_mask(classify(Volume{ph.volume}, parse_spec("iso:500")),
                                {.largest = true, .fill_cavities = true});
  const PipelineResult pr = parametrize_volume(outer, {});
  ASSERT_GT(pr.cut.seam.paths.size(), 1u) << "the hand's seam tree forks";
  const UvwVolume u = to_uvw(pr.param);
  const Index3& n = u.geom.dims;
  const float tau = 0.25f;
  std::size_t walls = 0, differ = 0;
  for (std::int64_t k = 0; k + 1 < n[2]; ++k)
    for (std::int64_t j = 0; j + 1 < n[1]; ++j)
      for (std::int64_t i = 0; i + 1 < n[0]; ++i) {
        const auto& r = u(i, j, k);  // the reference: the corner nearest the lookup below
        if (r[3] < 0.5f) continue;
        bool wall = false, period = false;
        for (int c = 1; c < 8; ++c) {
          const auto& q = u(i + (c & 1), j + ((c >> 1) & 1), k + ((c >> 2) & 1));
          if (q[3] < 0.5f) continue;
          for (int m = 0; m < 2; ++m) {
            const float d = std::abs(q[m] - r[m]);
            wall = wall || (d >= tau && std::abs(d - 1.0f) >= tau);
            period = period || (d >= tau && std::abs(d - 1.0f) < tau);
          }
        }
        if (!wall || period) continue;
        ++walls;
        const Vec3f tc = tc_of(double(i) + 0.3, double(j) + 0.3, double(k) + 0.3, int(n[0]));
        const UvwSample a = sample_uvw(u, tc, UvwFilter::seam_aware, tau);
        const UvwSample b = sample_uvw(u, tc, UvwFilter::seam_aware, tau, /*unwrap=*/false);
        for (int m = 0; m < 3; ++m) differ += a.uvw[m] != b.uvw[m];
      }
  EXPECT_GT(walls, 20u);
  EXPECT_EQ(differ, 0u);
}

TEST(SeamAwareFilter, GradientOfWIsRadialOverTheRadius) {
  const UvwVolume& u = sphere_uvw();
  nlohmann::json facts = make_phantom(PhantomKind::sphere, {.size = kSize}).facts;
  const double c = facts["layers"][0]["center"][0].get<double>();
  const double R = facts["layers"][0]["radius"].get<double>();
  const Vec3 p{c + 6.3, c - 4.1, c + 3.7};
  const UvwSample s = sample_uvw(u, tc_of(p[0], p[1], p[2]), UvwFilter::seam_aware, 0.25f);
  ASSERT_TRUE(s.valid);
  const double r = std::hypot(p[0] - c, p[1] - c, p[2] - c);
  // Model units: the longest side is 1, so one voxel is 1 / kSize.
  for (int a = 0; a < 3; ++a)
    EXPECT_NEAR(s.grad[2][a], (p[a] - c) / r / R * kSize, 0.08 * kSize / R) << a;
}

TEST(SeamAwareFilter, InvalidFarOutside) {
  EXPECT_FALSE(sample_uvw(sphere_uvw(), tc_of(1, 1, 1), UvwFilter::seam_aware, 0.25f).valid);
}

TEST(TransferFunction, TableInterpolatesBetweenKeypoints) {
  TransferFunction tf;
  tf.points = {{0, {0, 0, 0, 0}}, {255, {1, 0.5f, 0, 1}}};
  const auto t = tf_table(tf);
  ASSERT_EQ(t.size(), 256u);
  EXPECT_FLOAT_EQ(t[0][3], 0);
  EXPECT_FLOAT_EQ(t[255][0], 1);
  EXPECT_NEAR(t[128][3], 128 / 255.0, 1e-5);
  EXPECT_NEAR(t[128][1], 0.5 * 128 / 255.0, 1e-5);
}

namespace {

/// The opacity of the GL linear lookup of a 256-entry table at position f (entries at integer f).
float lookup_alpha(const std::vector<Rgba>& t, float f) {
  const int i = std::min(int(f), 255);
  const float a = f - float(i);
  return (1 - a) * t[std::size_t(i)][3] + (i < 255 ? a * t[std::size_t(i + 1)][3] : 0.0f);
}

bool in_intervals(const std::array<std::array<float, 2>, 4>& iv, float f) {
  for (const auto& [lo, hi] : iv)
    if (f > lo && f < hi) return true;
  return false;
}

}  // namespace

TEST(TransferFunction, VisibleIntervalsCoverExactlyWhereTheLookupHasOpacity) {
  // The sample loop's test: a ramp from transparent to opaque (the skin's), a band in the middle
  // (two runs), and six bands that must be merged into four.
  std::vector<TransferFunction> tfs(3);
  tfs[0].points = {{-300, {1, 1, 1, 0}}, {-100, {1, 1, 1, 1}}};
  tfs[1].points = {{0, {1, 1, 1, 0}},  {40, {1, 1, 1, 0}},  {50, {1, 1, 1, 0.5f}},
                   {60, {1, 1, 1, 0}}, {200, {1, 1, 1, 0}}, {210, {1, 1, 1, 1}},
                   {255, {1, 1, 1, 1}}};
  for (int k = 0; k < 6; ++k) {
    const float c = 20.0f + 40.0f * float(k) + float(k * k);
    tfs[2].points.push_back({c - 3, {1, 1, 1, 0}});
    tfs[2].points.push_back({c, {1, 1, 1, 1}});
    tfs[2].points.push_back({c + 3, {1, 1, 1, 0}});
  }
  tfs[2].points.insert(tfs[2].points.begin(), {0, {1, 1, 1, 0}});
  tfs[2].points.push_back({255, {1, 1, 1, 0}});
  for (std::size_t n = 0; n < tfs.size(); ++n) {
    const auto table = tf_table(tfs[n]);
    const auto iv = visible_intervals(table);
    int transparent_inside = 0;
    for (int s = 0; s <= 255 * 64; ++s) {
      const float f = float(s) / 64.0f;
      const bool visible = lookup_alpha(table, f) > 0;
      if (visible) {
        EXPECT_TRUE(in_intervals(iv, f)) << "tf " << n << " f " << f;
      }
      if (!visible && in_intervals(iv, f)) ++transparent_inside;
    }
    // Only merging lets transparent positions in (tf 2: the gaps between merged bands).
    if (n < 2) {
      EXPECT_EQ(transparent_inside, 0) << "tf " << n;
    }
  }
  // Below the ramp (f = 0: entry 0, transparent) nothing is classified: air is not shaded.
  EXPECT_FALSE(in_intervals(visible_intervals(tf_table(tfs[0])), 0.0f));
  EXPECT_TRUE(in_intervals(visible_intervals(tf_table(tfs[0])), 255.0f));
}

TEST(TransferFunction, HitThresholdIsWhereOpacityStarts) {
  RenderSettings s;
  s.tf.points = {{100, {1, 1, 1, 0}}, {400, {1, 1, 1, 0}}, {600, {1, 1, 1, 1}}};
  EXPECT_FLOAT_EQ(hit_threshold(s), 400);
  s.hit_threshold = 123;
  EXPECT_FLOAT_EQ(hit_threshold(s), 123);
}

TEST(Textures, ProceduralAreDeterministicAndDistinct) {
  std::vector<Image> all;
  for (auto name : procedural_texture_names()) {
    const auto a = procedural_texture(name, 64), b = procedural_texture(name, 64);
    ASSERT_TRUE(a && b) << name;
    EXPECT_EQ(a->rgba, b->rgba) << name;
    for (const auto& other : all) EXPECT_NE(a->rgba, other.rgba) << name;
    all.push_back(*a);
  }
  EXPECT_FALSE(procedural_texture("bumpy", 64));
}

TEST(Textures, TonalArtMapTonesDarkenAndNest) {
  const auto tam = hatching_tam(64);
  for (int t = 1; t < 6; ++t) {
    EXPECT_GT(mean_darkness(tam[t]), mean_darkness(tam[t - 1]) + 0.05) << t;
    // Tone nesting: no pixel of a darker tone is lighter than in the lighter tone.
    for (std::size_t i = 0; i < tam[t].rgba.size(); i += 4)
      ASSERT_LE(tam[t].rgba[i], tam[t - 1].rgba[i]) << "tone " << t << " pixel " << i / 4;
  }
  EXPECT_GT(mean_darkness(tam[5]), 0.7);
  EXPECT_LT(mean_darkness(tam[0]), 0.2);
}

// The baked fbm (effect_solid.glsl's fbm3) is the octave sum it claims, at texels chosen by a
// hash, and it wraps: the step from the last texel to the first is no larger than the steps
// inside.  Its range and spread are those of four octaves of value noise.
TEST(Textures, BakedFbmIsTheOctaveSumAndWraps) {
  constexpr int n = fbm_texture_size;
  const std::vector<std::uint16_t> t = fbm_texels();
  ASSERT_EQ(t.size(), std::size_t(n) * n * n);
  std::vector<std::vector<double>> lattice;
  for (int k = 0; k < 4; ++k) lattice.push_back(lattice_values(16 << k, std::uint32_t(k + 1)));
  auto fbm = [&](double x, double y, double z) {
    double f = 0;
    for (int k = 0; k < 4; ++k) {
      const int m = 16 << k;
      const double q[3] = {x / 8 * (1 << k), y / 8 * (1 << k), z / 8 * (1 << k)};
      double noise = 0;
      for (int c = 0; c < 8; ++c) {
        double w = 1;
        std::size_t at = 0, stride = 1;
        for (int a = 0; a < 3; ++a) {
          const double i = std::floor(q[a]), r = q[a] - i, s = r * r * (3 - 2 * r);
          const int o = (c >> a) & 1;
          w *= o ? s : 1 - s;
          at += std::size_t((int(i) + o) % m) * stride;
          stride *= std::size_t(m);
        }
        noise += w * lattice[std::size_t(k)][at];
      }
      f += std::ldexp(noise, -(k + 1));
    }
    return f;
  };
  for (std::uint32_t k = 0; k < 500; ++k) {
    const int x = int(hash32(3 * k) % n), y = int(hash32(3 * k + 1) % n),
              z = int(hash32(3 * k + 2) % n);
    ASSERT_NEAR(t[std::size_t(x + n * (y + n * z))] / 65535.0, fbm(x, y, z), 1.0 / 65535)
        << x << " " << y << " " << z;
  }
  auto at = [&](int x, int y, int z) { return double(t[std::size_t(x + n * (y + n * z))]); };
  double inside = 0, across = 0, sum = 0, sq = 0;  // largest steps inside and across the wrap
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y) {
      for (int x = 0; x + 1 < n; ++x) {
        inside = std::max(inside, std::abs(at(x + 1, y, z) - at(x, y, z)));
        inside = std::max(inside, std::abs(at(y, x + 1, z) - at(y, x, z)));
        inside = std::max(inside, std::abs(at(y, z, x + 1) - at(y, z, x)));
      }
      across = std::max(across, std::abs(at(0, y, z) - at(n - 1, y, z)));
      across = std::max(across, std::abs(at(y, 0, z) - at(y, n - 1, z)));
      across = std::max(across, std::abs(at(y, z, 0) - at(y, z, n - 1)));
      for (int x = 0; x < n; ++x) {
        sum += at(x, y, z) / 65535.0;
        sq += at(x, y, z) * at(x, y, z) / (65535.0 * 65535.0);
      }
    }
  EXPECT_LE(across, inside);
  EXPECT_GT(inside, 0);
  const double cells = double(n) * n * n, mean = sum / cells;
  EXPECT_NEAR(mean, 0.5 * 0.9375, 0.05);  // each octave's mean is about a half of its amplitude
  EXPECT_GT(std::sqrt(sq / cells - mean * mean), 0.05);
  const std::uint16_t hi = *std::max_element(t.begin(), t.end());
  EXPECT_LT(hi, std::uint16_t(0.9375 * 65535 + 1));
}

TEST(UvwFile, RoundTripsAndRejectsOtherFiles) {
  test::ScratchDir dir;
  const UvwVolume u = analytic_uvw(PhantomKind::cylinder, {.size = 24});
  write_uvw(dir / "c.nrrd", u);
  const UvwVolume r = read_uvw(dir / "c.nrrd");
  EXPECT_EQ(r.geom.dims, u.geom.dims);
  EXPECT_EQ(r.data, u.data);
  test::write_file(dir / "bad.nrrd", "NRRD0004\ntype: short\nsizes: 4 2 2 2\n\n");
  EXPECT_THROW(read_uvw(dir / "bad.nrrd"), InputError);
  EXPECT_THROW(read_uvw(dir / "missing.nrrd"), InputError);
}

TEST(Images, BadFileIsOneLineInputError) {
  test::ScratchDir dir;
  test::write_file(dir / "x.png", "not a png at all");
  try {
    load_image(dir / "x.png");
    FAIL() << "no error";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("x.png"), std::string::npos) << what;
    EXPECT_EQ(what.find('\n'), std::string::npos) << what;
  }
}

TEST(Images, PngRoundTrip) {
  test::ScratchDir dir;
  const Image img = *procedural_texture("leaf", 32);
  write_png(dir / "leaf.png", img);
  const Image back = load_image(dir / "leaf.png");
  EXPECT_EQ(back.width, 32);
  EXPECT_EQ(back.rgba, img.rgba);
}

}  // namespace
}  // namespace strata::render

TEST(ValidWithinReach, CoversEveryCornerASampleNearTheVoxelUses) {
  // Against sampling: for samples spread over the cells around each volume voxel (one voxel
  // either way), every uvw corner with weight in the lookup (clamped to the grid) that is valid
  // must make the voxel "within reach" (the renderer would otherwise prune a sample that can be
  // displaced).  Uvw grids coarser than, equal to and finer than the volume's.
  using strata::Index3;
  using strata::render::valid_within_reach;
  std::mt19937 rng(7);
  std::bernoulli_distribution bit(0.03);
  const Index3 nv{11, 9, 7};
  for (const Index3 nu : {Index3{11, 9, 7}, Index3{6, 5, 3}, Index3{4, 3, 7}, Index3{17, 13, 7}}) {
    const std::size_t count = std::size_t(nu[0] * nu[1] * nu[2]);
    std::vector<std::uint16_t> valid(count);
    for (auto& v : valid) v = bit(rng) ? 1 : 0;
    const std::vector<std::uint16_t> near = valid_within_reach(valid, nu, nv);
    ASSERT_EQ(near.size(), std::size_t(nv[0] * nv[1] * nv[2]));
    std::size_t reached = 0;
    for (std::int64_t k = 0; k < nv[2]; ++k)
      for (std::int64_t j = 0; j < nv[1]; ++j)
        for (std::int64_t i = 0; i < nv[0]; ++i) {
          const std::int64_t at[3] = {i, j, k};
          // Per axis, the uvw corners a sample at volume index at + t, t in (-1, 1), weighs.
          std::int64_t lo[3], hi[3];
          for (int a = 0; a < 3; ++a) {
            lo[a] = nu[a];
            hi[a] = -1;
            for (int s = -99; s <= 99; ++s) {
              const double x = double(at[a]) + double(s) / 100.0;  // volume index
              const double y = (x + 0.5) * double(nu[a]) / double(nv[a]) - 0.5;
              const double f = y - std::floor(y);
              for (int o = 0; o < 2; ++o) {
                if ((o ? f : 1.0 - f) <= 0) continue;
                const std::int64_t c =
                    std::clamp<std::int64_t>(std::int64_t(std::floor(y)) + o, 0, nu[a] - 1);
                lo[a] = std::min(lo[a], c);
                hi[a] = std::max(hi[a], c);
              }
            }
          }
          bool any = false;
          for (std::int64_t z = lo[2]; z <= hi[2]; ++z)
            for (std::int64_t y = lo[1]; y <= hi[1]; ++y)
              for (std::int64_t x = lo[0]; x <= hi[0]; ++x)
                any = any || valid[std::size_t(x + nu[0] * (y + nu[1] * z))] != 0;
          const std::uint16_t got = near[std::size_t(i + nv[0] * (j + nv[1] * k))];
          if (any) {
            ASSERT_EQ(got, 1) << "voxel " << i << "," << j << "," << k << " pruned, uvw grid "
                              << nu[0] << "x" << nu[1] << "x" << nu[2];
          }
          // On equal grids it is exactly the 3 x 3 x 3 neighbourhood, no wider.
          if (nu == nv) {
            EXPECT_EQ(got, any ? 1 : 0);
          }
          reached += got;
        }
    EXPECT_LT(reached, near.size()) << "nothing pruned";
  }
}
