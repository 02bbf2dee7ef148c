// Outer-mask classification and cleaning: the object the paper's pipeline parametrizes (its mask
// feeds the skeleton and the seam tree, and must end up genus 0).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "strata/util/error.h"
#include "strata/volume/classify.h"
#include "strata/volume/topology.h"
#include "volume/shapes.h"

using namespace strata;
using namespace strata::test;

namespace {

// A 6x1x1 u16 volume with values 0, 10, 20, 30, 40, 50 and a non-trivial placement.
Volume ramp() {
  Geometry g;
  g.dims = {6, 1, 1};
  g.spacing = {0.5, 2, 3};
  g.origin = {1, 2, 3};
  Volume v = make_volume(VoxelType::u16, g);
  auto& grid = std::get<Grid<std::uint16_t>>(v.grid);
  for (std::size_t n = 0; n < grid.size(); ++n) grid.data[n] = static_cast<std::uint16_t>(10 * n);
  return v;
}

std::vector<std::uint8_t> bits(std::initializer_list<int> b) {
  std::vector<std::uint8_t> out;
  for (int x : b) out.push_back(static_cast<std::uint8_t>(x));
  return out;
}

std::string error_of(std::string_view text) {
  try {
    parse_spec(text);
  } catch (const InputError& e) {
    EXPECT_EQ(e.subject(), std::string(text));
    return e.reason();
  }
  return "accepted";
}

}  // namespace

TEST(Classify, ParsesEachKind) {
  OuterSpec s = parse_spec("iso:400.5");
  EXPECT_EQ(s.kind, OuterSpec::Kind::iso);
  EXPECT_EQ(s.a, 400.5);
  EXPECT_EQ(s.text, "iso:400.5");
  s = parse_spec("range:-5:1e3");
  EXPECT_EQ(s.kind, OuterSpec::Kind::range);
  EXPECT_EQ(s.a, -5);
  EXPECT_EQ(s.b, 1000);
  s = parse_spec("label:-3");
  EXPECT_EQ(s.kind, OuterSpec::Kind::label);
  EXPECT_EQ(s.a, -3);
  s = parse_spec("label:2:C:/seg:v2.nrrd");
  EXPECT_EQ(s.kind, OuterSpec::Kind::label);
  EXPECT_EQ(s.a, 2);
  EXPECT_EQ(s.file, "C:/seg:v2.nrrd");
  EXPECT_TRUE(parse_spec("label:2").file.empty());
  s = parse_spec("mask:C:/seg:v2.nrrd");
  EXPECT_EQ(s.kind, OuterSpec::Kind::mask);
  EXPECT_EQ(s.file, "C:/seg:v2.nrrd");
}

TEST(Classify, ParseErrorsSayWhatIsWrong) {
  for (const char* bad : {"iso:", "iso:abc", "range:5", "foo:1", "label:1.5", "iso:5x", "iso:nan",
                          "range:1:", "mask:", "label:2:", "label:x:f.nrrd", "iso", ""}) {
    const std::string reason = error_of(bad);
    EXPECT_NE(reason, "accepted") << bad;
    EXPECT_NE(reason.find("expected iso:V, range:A:B, label:N, label:N:FILE or mask:FILE"),
              std::string::npos)
        << bad << " -> " << reason;
  }
  EXPECT_NE(error_of("iso:abc").find("'abc' is not a finite number"), std::string::npos);
  EXPECT_NE(error_of("label:1.5").find("integer"), std::string::npos);
  EXPECT_NE(error_of("foo:1").find("unknown kind 'foo'"), std::string::npos);
  EXPECT_NE(error_of("range:5").find("two numbers"), std::string::npos);
  EXPECT_NE(error_of("range:9:1").find("A <= B"), std::string::npos);
}

TEST(Classify, IsoRangeLabelIncludeTheirBoundaries) {
  const Volume v = ramp();
  EXPECT_EQ(classify(v, parse_spec("iso:20")).data, bits({0, 0, 1, 1, 1, 1}));  // 20 >= 20
  EXPECT_EQ(classify(v, parse_spec("iso:20.5")).data, bits({0, 0, 0, 1, 1, 1}));
  EXPECT_EQ(classify(v, parse_spec("range:10:30")).data, bits({0, 1, 1, 1, 0, 0}));
  EXPECT_EQ(classify(v, parse_spec("range:30:30")).data, bits({0, 0, 0, 1, 0, 0}));
  EXPECT_EQ(classify(v, parse_spec("label:40")).data, bits({0, 0, 0, 0, 1, 0}));
  const Mask m = classify(v, parse_spec("iso:0"));
  EXPECT_EQ(m.data, bits({1, 1, 1, 1, 1, 1}));
  EXPECT_TRUE(m.geom.same_grid(v.geom()));
  EXPECT_EQ(m.geom.spacing, v.geom().spacing);
  EXPECT_EQ(m.geom.origin, v.geom().origin);
}

TEST(Classify, FloatVolumeWithNanAndMaskKind) {
  Geometry g;
  g.dims = {5, 1, 1};
  Volume v = make_volume(VoxelType::f32, g);
  std::get<Grid<float>>(v.grid).data = {-1.5f, std::numeric_limits<float>::quiet_NaN(), 0.0f, 2.0f,
                                        0.25f};
  EXPECT_EQ(classify(v, parse_spec("iso:0.25")).data, bits({0, 0, 0, 1, 1}));
  EXPECT_EQ(classify(v, parse_spec("range:-2:0")).data, bits({1, 0, 1, 0, 0}));
  EXPECT_EQ(classify(v, parse_spec("mask:seg.nrrd")).data, bits({1, 0, 0, 1, 1}));
}

TEST(Classify, EmptyResultNamesTheValueRange) {
  try {
    classify(ramp(), parse_spec("iso:500"));
    FAIL() << "empty mask accepted";
  } catch (const InputError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("mask is empty"), std::string::npos) << what;
    EXPECT_NE(what.find("iso:500"), std::string::npos) << what;
    EXPECT_NE(what.find("from 0 to 50"), std::string::npos) << what;
  }
  EXPECT_THROW(classify(ramp(), parse_spec("label:15")), InputError);
}

TEST(Classify, CleanMaskMakesANoisySphereGenus0) {
  // A sphere with an enclosed cavity, a floating island and a thin tunnel through its wall.
  const Mask noisy = shape(32, [](double x, double y, double z) {
    const bool body = in_ball(x, y, z, 10) && !in_ball(x, y, z, 4);
    const bool island = in_ball(x - 13, y - 13, z - 13, 1.5);
    const bool pinhole = std::abs(x) < 1 && std::abs(y - 7) < 1;  // 2x2 shaft along z
    return (body && !pinhole) || island;
  });
  const Topology before = analyze_topology(noisy);
  EXPECT_EQ(before.components, 2);
  EXPECT_EQ(before.cavities, 1);
  EXPECT_EQ(before.handles, 1);
  EXPECT_THROW(require_genus0(before, "noisy"), InputError);

  MaskOptions o;
  o.close_radius = 2;
  o.fill_cavities = true;
  o.largest = true;
  const Mask clean = clean_mask(noisy, o);
  const Topology after = analyze_topology(clean);
  EXPECT_NO_THROW(require_genus0(after, "clean"))
      << after.components << " " << after.cavities << " " << after.handles;
  EXPECT_TRUE(clean.geom.same_grid(noisy.geom));
  // No options: unchanged.
  EXPECT_EQ(clean_mask(noisy, MaskOptions{}).data, noisy.data);
  MaskOptions bad;
  bad.open_radius = -1;
  EXPECT_THROW(clean_mask(noisy, bad), InputError);
}
