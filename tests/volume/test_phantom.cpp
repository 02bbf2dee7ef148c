#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <deque>
#include <numbers>
#include <string>

#include "strata/util/error.h"
#include "strata/volume/phantom.h"

using namespace strata;

namespace {

constexpr std::array<PhantomKind, 6> kAll{PhantomKind::sphere,   PhantomKind::onion,
                                          PhantomKind::cylinder, PhantomKind::torus,
                                          PhantomKind::hand,     PhantomKind::tooth};

PhantomOptions opts(int size, double closure = 0.75) {
  PhantomOptions o;
  o.size = size;
  o.torus_closure = closure;
  return o;
}

Vec3 pos(const Geometry& g, std::size_t n) {
  const Index3 ijk = g.unlinear(n);
  return {static_cast<double>(ijk[0]), static_cast<double>(ijk[1]), static_cast<double>(ijk[2])};
}

Vec3 vec(const nlohmann::json& j) {
  return {j[0].get<double>(), j[1].get<double>(), j[2].get<double>()};
}

double dist(const Vec3& a, const Vec3& b) {
  return std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]);
}

std::size_t count_at_least(const Grid<float>& v, double iso) {
  std::size_t c = 0;
  for (float x : v.data) c += x >= iso ? 1 : 0;
  return c;
}

/// Connected components of {mask == want}; 26-connected when `full`, else 6-connected.
int components(const std::vector<std::uint8_t>& mask, std::int64_t n, std::uint8_t want,
               bool full) {
  std::vector<std::uint8_t> seen(mask.size(), 0);
  int count = 0;
  for (std::size_t s = 0; s < mask.size(); ++s) {
    if (mask[s] != want || seen[s]) continue;
    ++count;
    std::deque<std::size_t> q{s};
    seen[s] = 1;
    while (!q.empty()) {
      const auto c = static_cast<std::int64_t>(q.front());
      q.pop_front();
      const std::int64_t i = c % n, j = (c / n) % n, k = c / (n * n);
      for (std::int64_t dk = -1; dk <= 1; ++dk)
        for (std::int64_t dj = -1; dj <= 1; ++dj)
          for (std::int64_t di = -1; di <= 1; ++di) {
            const std::int64_t nz = (di != 0) + (dj != 0) + (dk != 0);
            if (nz == 0 || (!full && nz > 1)) continue;
            const std::int64_t a = i + di, b = j + dj, e = k + dk;
            if (a < 0 || b < 0 || e < 0 || a >= n || b >= n || e >= n) continue;
            const auto m = static_cast<std::size_t>(a + n * (b + n * e));
            if (mask[m] == want && !seen[m]) {
              seen[m] = 1;
              q.push_back(m);
            }
          }
    }
  }
  return count;
}

/// Euler characteristic of the union of the closed unit cubes of the voxels in `mask`.
std::int64_t euler_characteristic(const std::vector<std::uint8_t>& mask, std::int64_t n) {
  const std::int64_t m = 2 * n + 1;
  std::vector<std::uint8_t> cell(static_cast<std::size_t>(m * m * m), 0);
  for (std::int64_t k = 0; k < n; ++k)
    for (std::int64_t j = 0; j < n; ++j)
      for (std::int64_t i = 0; i < n; ++i) {
        if (!mask[static_cast<std::size_t>(i + n * (j + n * k))]) continue;
        for (std::int64_t c = 0; c < 3; ++c)
          for (std::int64_t b = 0; b < 3; ++b)
            for (std::int64_t a = 0; a < 3; ++a)
              cell[static_cast<std::size_t>((2 * i + a) + m * ((2 * j + b) + m * (2 * k + c)))] = 1;
      }
  std::int64_t chi = 0;
  for (std::int64_t z = 0; z < m; ++z)
    for (std::int64_t y = 0; y < m; ++y)
      for (std::int64_t x = 0; x < m; ++x)
        if (cell[static_cast<std::size_t>(x + m * (y + m * z))])
          chi += ((x & 1) + (y & 1) + (z & 1)) % 2 == 0 ? 1 : -1;
  return chi;
}

}  // namespace

TEST(Phantom, KindNamesRoundTrip) {
  const auto names = phantom_kinds();
  ASSERT_EQ(names.size(), kAll.size());
  for (std::size_t i = 0; i < kAll.size(); ++i) {
    EXPECT_EQ(names[i], to_string(kAll[i]));
    EXPECT_EQ(parse_phantom_kind(names[i]), kAll[i]);
  }
  EXPECT_FALSE(parse_phantom_kind("donut").has_value());
  EXPECT_FALSE(parse_phantom_kind("").has_value());
}

TEST(Phantom, DimsGeometryFactsAndZeroBorder) {
  for (PhantomKind kind : kAll)
    for (int size : {32, 41}) {
      SCOPED_TRACE(std::string(to_string(kind)) + " size " + std::to_string(size));
      const Phantom p = make_phantom(kind, opts(size));
      const auto n = static_cast<std::int64_t>(size);
      EXPECT_EQ(p.volume.dims(), (Index3{n, n, n}));
      EXPECT_EQ(p.volume.geom.spacing, (Vec3{1, 1, 1}));
      EXPECT_EQ(p.volume.geom.origin, (Vec3{0, 0, 0}));
      EXPECT_EQ(p.volume.geom.direction, identity3());
      EXPECT_EQ(p.facts["kind"], to_string(kind));
      EXPECT_EQ(p.facts["dims"], nlohmann::json({n, n, n}));
      ASSERT_EQ(p.facts["layers"].size(), static_cast<std::size_t>(phantom_layer_count(kind)));
      for (std::size_t l = 0; l < p.facts["layers"].size(); ++l) {
        EXPECT_EQ(p.facts["layers"][l]["isovalue"].get<double>(), 1000.0 * double(l) + 500);
        EXPECT_EQ(p.facts["layers"][l]["value"].get<double>(), 1000.0 * double(l + 1));
      }
      // Margin: every voxel within 3 voxels of the border is exactly background.
      const auto d = phantom_distance_field(kind, opts(size));
      for (std::size_t v = 0; v < p.volume.size(); ++v) {
        const Index3 ijk = p.volume.geom.unlinear(v);
        bool near_border = false;
        for (int a = 0; a < 3; ++a) near_border |= ijk[a] < 3 || ijk[a] >= n - 3;
        if (near_border) {
          ASSERT_EQ(p.volume.data[v], 0.0f) << ijk[0] << "," << ijk[1] << "," << ijk[2];
          ASSERT_GE(d(0, pos(p.volume.geom, v)), 0.5);
        }
      }
    }
}

TEST(Phantom, IsovalueSelectsExactlyTheAnalyticLayer) {
  // The midpoint iso-surface of layer k is the zero set of its signed distance.
  for (PhantomKind kind : kAll) {
    SCOPED_TRACE(to_string(kind));
    const PhantomOptions o = opts(48);
    const Phantom p = make_phantom(kind, o);
    const auto d = phantom_distance_field(kind, o);
    for (int l = 0; l < phantom_layer_count(kind); ++l) {
      const double iso = p.facts["layers"][l]["isovalue"];
      for (std::size_t v = 0; v < p.volume.size(); ++v) {
        const double sd = d(l, pos(p.volume.geom, v));
        if (std::abs(sd) < 1e-4) continue;
        ASSERT_EQ(p.volume.data[v] >= iso, sd < 0) << "layer " << l << " voxel " << v;
      }
    }
  }
}

TEST(Phantom, LayerVolumesMatchAnalyticVolumes) {
  // The inner cylinder's disc (radius 0.125 size) needs size 96 to get its lattice error < 3%.
  struct Case {
    PhantomKind kind;
    double closure;
    int size;
  };
  for (const Case& c : {Case{PhantomKind::sphere, 0.75, 64}, Case{PhantomKind::onion, 0.75, 64},
                        Case{PhantomKind::cylinder, 0.75, 96}, Case{PhantomKind::torus, 0.75, 64},
                        Case{PhantomKind::torus, 1.0, 64}}) {
    SCOPED_TRACE(std::string(to_string(c.kind)) + " closure " + std::to_string(c.closure));
    const Phantom p = make_phantom(c.kind, opts(c.size, c.closure));
    std::size_t previous = p.volume.size();
    for (const auto& layer : p.facts["layers"]) {
      ASSERT_TRUE(layer["volume"].is_number());
      const double expected = layer["volume"];
      const auto count = static_cast<double>(count_at_least(p.volume, layer["isovalue"]));
      EXPECT_NEAR(count, expected, 0.03 * expected) << layer["name"];
      EXPECT_LT(count, static_cast<double>(previous));
      previous = static_cast<std::size_t>(count);
    }
  }
  // Sphere volume against the formula, not only against the facts.
  const Phantom s = make_phantom(PhantomKind::sphere, opts(64));
  const double r = s.facts["layers"][0]["radius"];
  EXPECT_NEAR(r, 0.4 * 64, 0.05 * 64);
  EXPECT_NEAR(static_cast<double>(count_at_least(s.volume, 500)),
              4.0 / 3.0 * std::numbers::pi * r * r * r,
              0.03 * 4.0 / 3.0 * std::numbers::pi * r * r * r);
}

TEST(Phantom, HandAndToothVolumesMatchSupersampledDistance) {
  // No closed form: compare the voxel count with 8 samples per voxel of the analytic distance.
  for (PhantomKind kind : {PhantomKind::hand, PhantomKind::tooth}) {
    SCOPED_TRACE(to_string(kind));
    const PhantomOptions o = opts(64);
    const Phantom p = make_phantom(kind, o);
    const auto d = phantom_distance_field(kind, o);
    for (int l = 0; l < phantom_layer_count(kind); ++l) {
      double fine = 0;
      for (std::size_t v = 0; v < p.volume.size(); ++v) {
        const Vec3 c = pos(p.volume.geom, v);
        if (d(l, c) > 1.0) continue;  // sub-voxel samples are within 0.44 of the centre
        for (int s = 0; s < 8; ++s) {
          const Vec3 q{c[0] + ((s & 1) ? 0.25 : -0.25), c[1] + ((s & 2) ? 0.25 : -0.25),
                       c[2] + ((s & 4) ? 0.25 : -0.25)};
          fine += d(l, q) < 0 ? 0.125 : 0.0;
        }
      }
      const auto count = static_cast<double>(count_at_least(p.volume, 1000.0 * l + 500));
      EXPECT_GT(fine, 30.0);
      EXPECT_NEAR(count, fine, 0.03 * fine) << "layer " << l;
    }
  }
}

TEST(Phantom, LayersAreNestedWithAtLeastOneVoxelBetweenThem) {
  for (PhantomKind kind : kAll) {
    SCOPED_TRACE(to_string(kind));
    const PhantomOptions o = opts(48, 1.0);
    const Phantom p = make_phantom(kind, o);
    const auto d = phantom_distance_field(kind, o);
    for (int l = 1; l < phantom_layer_count(kind); ++l) {
      const double iso = 1000.0 * l + 500, outer_iso = iso - 1000;
      for (std::size_t v = 0; v < p.volume.size(); ++v) {
        const Vec3 x = pos(p.volume.geom, v);
        if (p.volume.data[v] >= iso) {
          ASSERT_GE(p.volume.data[v], outer_iso);
        }
        // Where layer l's ramp begins, layer l-1 is on its plateau.
        if (d(l, x) <= 0.5) {
          ASSERT_LE(d(l - 1, x), -0.5) << "layer " << l << " voxel " << v;
        }
      }
    }
  }
}

TEST(Phantom, LayerTopologyMatchesDeclaredGenus) {
  // Each layer {v >= isovalue} is one 26-connected piece without cavities whose Euler
  // characteristic is 1 - genus.
  struct Case {
    PhantomKind kind;
    double closure;
  };
  for (const Case& c : {Case{PhantomKind::sphere, 0.75}, Case{PhantomKind::onion, 0.75},
                        Case{PhantomKind::cylinder, 0.75}, Case{PhantomKind::torus, 0.75},
                        Case{PhantomKind::torus, 1.0}, Case{PhantomKind::torus, 0.95},
                        Case{PhantomKind::hand, 0.75}, Case{PhantomKind::tooth, 0.75}}) {
    SCOPED_TRACE(std::string(to_string(c.kind)) + " closure " + std::to_string(c.closure));
    const Phantom p = make_phantom(c.kind, opts(64, c.closure));
    const std::int64_t n = 64;
    for (const auto& layer : p.facts["layers"]) {
      SCOPED_TRACE(layer["name"].get<std::string>());
      std::vector<std::uint8_t> mask(p.volume.size());
      const double iso = layer["isovalue"];
      for (std::size_t v = 0; v < mask.size(); ++v) mask[v] = p.volume.data[v] >= iso ? 1 : 0;
      EXPECT_EQ(components(mask, n, 1, true), 1);
      EXPECT_EQ(components(mask, n, 0, false), 1);  // no cavities
      EXPECT_EQ(euler_characteristic(mask, n), 1 - layer["genus"].get<int>());
    }
    EXPECT_EQ(p.facts["genus"], p.facts["layers"][0]["genus"]);
  }
}

TEST(Phantom, SphereCentroidAndSharpTransition) {
  const PhantomOptions o = opts(40);
  const Phantom p = make_phantom(PhantomKind::sphere, o);
  const Vec3 center = vec(p.facts["layers"][0]["center"]);
  EXPECT_EQ(vec(p.facts["expected_skeleton"]["center"]), center);
  EXPECT_EQ(p.facts["expected_skeleton"]["nodes"], 1);
  Vec3 sum{0, 0, 0};
  double count = 0;
  const PhantomDistance field = phantom_distance_field(PhantomKind::sphere, o);
  EXPECT_EQ(field(0, center), phantom_signed_distance(PhantomKind::sphere, o, 0, center));
  for (std::size_t v = 0; v < p.volume.size(); ++v) {
    const Vec3 x = pos(p.volume.geom, v);
    const double sd = field(0, x);
    EXPECT_NEAR(sd, dist(x, center) - p.facts["layers"][0]["radius"].get<double>(), 1e-9);
    if (sd < -1) {
      ASSERT_GE(p.volume.data[v], 999.0f);
    }
    if (sd > 1) {
      ASSERT_LE(p.volume.data[v], 1.0f);
    }
    if (p.volume.data[v] >= 500) {
      for (int a = 0; a < 3; ++a) sum[a] += x[a];
      ++count;
    }
  }
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(sum[a] / count, center[a], 0.5);
}

TEST(Phantom, NoiseIsDeterministicAndHasTheRequestedSigma) {
  PhantomOptions o = opts(48);
  o.noise_sigma = 50;
  o.seed = 7;
  const Phantom a = make_phantom(PhantomKind::sphere, o);
  const Phantom b = make_phantom(PhantomKind::sphere, o);
  ASSERT_EQ(a.volume.size(), b.volume.size());
  EXPECT_EQ(std::memcmp(a.volume.data.data(), b.volume.data.data(), a.volume.size() * 4), 0);
  EXPECT_EQ(a.facts["seed"], 7);
  EXPECT_EQ(a.facts["noise_sigma"], 50.0);

  o.seed = 8;
  const Phantom c = make_phantom(PhantomKind::sphere, o);
  std::size_t differ = 0;
  for (std::size_t v = 0; v < a.volume.size(); ++v) differ += a.volume.data[v] != c.volume.data[v];
  EXPECT_GT(differ, a.volume.size() * 99 / 100);

  const auto d = phantom_distance_field(PhantomKind::sphere, o);
  double s1 = 0, s2 = 0, n = 0;
  for (std::size_t v = 0; v < a.volume.size(); ++v) {
    if (d(0, pos(a.volume.geom, v)) < 3) continue;
    s1 += a.volume.data[v];
    s2 += double(a.volume.data[v]) * a.volume.data[v];
    ++n;
  }
  ASSERT_GT(n, 10000);
  const double mean = s1 / n, sigma = std::sqrt(s2 / n - mean * mean);
  EXPECT_NEAR(mean, 0.0, 1.0);
  EXPECT_NEAR(sigma, 50.0, 2.5);
}

TEST(Phantom, TorusClosure) {
  std::size_t previous = 0;
  std::vector<std::uint8_t> at75, at100;
  for (double closure : {0.25, 0.5, 0.75, 0.85, 1.0}) {
    SCOPED_TRACE(closure);
    const Phantom p = make_phantom(PhantomKind::torus, opts(48, closure));
    const std::size_t count = count_at_least(p.volume, 500);
    EXPECT_GT(count, previous);
    previous = count;
    EXPECT_EQ(p.facts["genus"], closure == 1.0 ? 1 : 0);
    EXPECT_EQ(p.facts["layers"][0]["closure"], closure);
    EXPECT_EQ(p.facts["layers"][1]["genus"], 0);  // the inner segment stays open
    EXPECT_EQ(p.facts["expected_skeleton"]["cycles"], closure == 1.0 ? 1 : 0);
    std::vector<std::uint8_t> mask(p.volume.size());
    for (std::size_t v = 0; v < mask.size(); ++v) mask[v] = p.volume.data[v] >= 500;
    if (closure == 0.75) at75 = mask;
    if (closure == 1.0) at100 = mask;
  }
  EXPECT_NE(at75, at100);
  // Round end caps that overlap close the ring before closure 1: the facts say so.
  const Phantom merged = make_phantom(PhantomKind::torus, opts(48, 0.95));
  EXPECT_LT(merged.facts["layers"][0]["end_gap"].get<double>(), 0);
  EXPECT_EQ(merged.facts["genus"], 1);
  // Closing the ring fills the gap on the -x side: the grid centre row at -x.
  const Phantom closed = make_phantom(PhantomKind::torus, opts(48, 1.0));
  const double R = closed.facts["layers"][0]["ring_radius"];
  const Vec3 c = vec(closed.facts["layers"][0]["center"]);
  const Vec3 gap{c[0] - R, c[1], c[2]};
  EXPECT_LT(phantom_signed_distance(PhantomKind::torus, opts(48, 1.0), 0, gap), 0);
  EXPECT_GT(phantom_signed_distance(PhantomKind::torus, opts(48, 0.75), 0, gap), 3);
}

TEST(Phantom, HandFingerTipsInsideAndSeparated) {
  for (int size : {64, 96}) {
    SCOPED_TRACE(size);
    const Phantom p = make_phantom(PhantomKind::hand, opts(size));
    const auto& fingers = p.facts["layers"][0]["fingers"];
    const auto& tips = p.facts["layers"][0]["finger_tips"];
    ASSERT_EQ(tips.size(), 5u);
    ASSERT_EQ(fingers.size(), 5u);
    EXPECT_EQ(p.facts["expected_skeleton"]["leaves"], 6);
    EXPECT_EQ(p.facts["expected_skeleton"]["leaf_points"].size(), 6u);
    auto value_at = [&](const Vec3& x) {
      return p.volume.at_or(std::llround(x[0]), std::llround(x[1]), std::llround(x[2]), 0.0f);
    };
    for (std::size_t f = 0; f < 5; ++f) {
      const Vec3 tip = vec(tips[f]), base = vec(fingers[f]["a"]);
      const double len = dist(tip, base);
      Vec3 inside;
      for (int a = 0; a < 3; ++a) inside[a] = tip[a] + (base[a] - tip[a]) * 1.5 / len;
      EXPECT_GE(value_at(inside), 500.0f) << fingers[f]["name"];
      // Just beyond the tip is background.
      Vec3 outside;
      for (int a = 0; a < 3; ++a) outside[a] = tip[a] - (base[a] - tip[a]) * 1.5 / len;
      EXPECT_LT(value_at(outside), 500.0f) << fingers[f]["name"];
    }
    for (std::size_t f = 0; f + 1 < 5; ++f) {
      SCOPED_TRACE(fingers[f]["name"].get<std::string>());
      const Vec3 a = vec(tips[f]), b = vec(tips[f + 1]);
      const double len = dist(a, b);
      const int steps = 200;
      double background = 0;
      for (int s = 0; s <= steps; ++s) {
        Vec3 x;
        for (int k = 0; k < 3; ++k) x[k] = a[k] + (b[k] - a[k]) * s / steps;
        if (value_at(x) < 500) background += len / steps;
      }
      EXPECT_GE(background, 3.0);
    }
  }
}

TEST(Phantom, BadOptionsThrowNamingTheOption) {
  auto message = [](const PhantomOptions& o) -> std::string {
    try {
      make_phantom(PhantomKind::sphere, o);
    } catch (const InputError& e) {
      EXPECT_EQ(e.subject(), "phantom");
      return e.what();
    }
    return "";
  };
  PhantomOptions o;
  o.size = 7;
  EXPECT_NE(message(o).find("size"), std::string::npos);
  o.size = 1025;
  EXPECT_NE(message(o).find("size"), std::string::npos);
  o = PhantomOptions{};
  o.noise_sigma = -1;
  EXPECT_NE(message(o).find("noise_sigma"), std::string::npos);
  o.noise_sigma = std::nan("");
  EXPECT_NE(message(o).find("noise_sigma"), std::string::npos);
  for (double bad : {0.0, -0.5, 1.01, std::nan("")}) {
    o = PhantomOptions{};
    o.torus_closure = bad;
    EXPECT_NE(message(o).find("torus_closure"), std::string::npos) << bad;
  }
  EXPECT_THROW(phantom_signed_distance(PhantomKind::sphere, PhantomOptions{}, 1, {0, 0, 0}),
               InputError);
  EXPECT_THROW(phantom_signed_distance(PhantomKind::onion, PhantomOptions{}, -1, {0, 0, 0}),
               InputError);
  o = PhantomOptions{};
  o.size = 8;
  EXPECT_NO_THROW(make_phantom(PhantomKind::hand, o));
}
