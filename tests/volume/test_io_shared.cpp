// Every file in ../shared/data is read with the right dims, spacing, type, endianness and range.
#include <gtest/gtest.h>

#include <cmath>

#include "strata/volume/io.h"
#include "strata/volume/stats.h"
#include "support/support.h"

using namespace strata;
using strata::test::shared_data;

namespace {

void expect_spacing(const Geometry& g, Vec3 s, double tol = 1e-5) {
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(g.spacing[a], s[a], tol) << "axis " << a;
}

}  // namespace

TEST(SharedData, CraniumCtDetachedRawInt16) {
  STRATA_REQUIRE_SHARED_DATA();
  const Volume v = read_volume(shared_data() / "cranium-ct/cranium.nhdr");
  EXPECT_EQ(v.type(), VoxelType::i16);
  EXPECT_EQ(v.geom().dims, (Index3{256, 256, 108}));
  expect_spacing(v.geom(), {0.9570312, 0.9570312, 1.5});
  const VolumeStats s = compute_stats(v);
  EXPECT_EQ(s.min, -1024);
  EXPECT_EQ(s.max, 2986);
  // Air dominates a head CT: the median is far below soft tissue, the 99th percentile is bone.
  EXPECT_LT(s.quantiles[3], -500);
  EXPECT_GT(s.quantiles[6], 200);
}

TEST(SharedData, ToothCtBigEndianUint16) {
  STRATA_REQUIRE_SHARED_DATA();
  const Volume v = read_volume(shared_data() / "tooth-ct/tooth.nhdr");
  EXPECT_EQ(v.type(), VoxelType::u16);
  EXPECT_EQ(v.geom().dims, (Index3{103, 94, 161}));
  expect_spacing(v.geom(), {1, 1, 1});
  const VolumeStats s = compute_stats(v);
  EXPECT_EQ(s.min, 0);
  // Read with the wrong byte order the maximum would be far above 1300 (e.g. 0x1405 -> 0x0514).
  EXPECT_EQ(s.max, 1300);
}

TEST(SharedData, HeadsqFromSlicePattern) {
  STRATA_REQUIRE_SHARED_DATA();
  strata::test::ScratchDir dir;
  const auto hdr = dir / "headsq.nhdr";
  strata::test::write_file(hdr,
                           "NRRD0004\ntype: short\ndimension: 3\nsizes: 64 64 93\n"
                           "spacings: 3.2 3.2 1.5\nendian: little\nencoding: raw\n"
                           "data file: " +
                               (shared_data() / "headsq-ct/quarter.%d").string() + " 1 93 1\n");
  const Volume v = read_volume(hdr);
  EXPECT_EQ(v.type(), VoxelType::i16);
  EXPECT_EQ(v.geom().dims, (Index3{64, 64, 93}));
  expect_spacing(v.geom(), {3.2, 3.2, 1.5});
  const VolumeStats s = compute_stats(v);
  EXPECT_GE(s.min, 0);
  EXPECT_GT(s.max, 1150);  // bone near 1150
  EXPECT_LT(s.max, 5000);  // big-endian misreading would give values in the tens of thousands
  // Slice 1 comes from quarter.1: the first slice's voxels equal that file's little-endian shorts.
  const std::string q1 = strata::test::read_file(shared_data() / "headsq-ct/quarter.1");
  ASSERT_EQ(q1.size(), 64u * 64u * 2u);
  const auto& g = std::get<Grid<std::int16_t>>(v.grid);
  const auto b = [&](std::size_t i) { return static_cast<unsigned char>(q1[i]); };
  EXPECT_EQ(g.data[100], static_cast<std::int16_t>(b(200) | (b(201) << 8)));
  const std::string q93 = strata::test::read_file(shared_data() / "headsq-ct/quarter.93");
  const auto c = [&](std::size_t i) { return static_cast<unsigned char>(q93[i]); };
  EXPECT_EQ(g(5, 7, 92),
            static_cast<std::int16_t>(c(2 * (5 + 64 * 7)) | (c(2 * (5 + 64 * 7) + 1) << 8)));
}

TEST(SharedData, HeadsqExampleHeaderReadsTheSlices) {
  STRATA_REQUIRE_SHARED_DATA();
  // examples/headsq-ct.nhdr names the slices relative to itself (checkout and shared/ are
  // siblings, as ../shared/data/MANIFEST.md requires).
  const Volume v =
      read_volume(std::filesystem::path(STRATA_SOURCE_DIR) / "examples/headsq-ct.nhdr");
  EXPECT_EQ(v.geom().dims, (Index3{64, 64, 93}));
  const std::string q50 = strata::test::read_file(shared_data() / "headsq-ct/quarter.50");
  const auto& g = std::get<Grid<std::int16_t>>(v.grid);
  const auto b = [&](std::size_t i) { return static_cast<unsigned char>(q50[i]); };
  EXPECT_EQ(g(31, 17, 49),
            static_cast<std::int16_t>(b(2 * (31 + 64 * 17)) | (b(2 * (31 + 64 * 17) + 1) << 8)));
}

TEST(SharedData, HeadsqOwnHeaderReadsLikeTheExample) {
  STRATA_REQUIRE_SHARED_DATA();
  // The shared header names a space ("3D-left-handed") but no space directions, beside its
  // spacings: the spacings place the grid (it once failed as "space direction ... zero").
  const Volume own = read_volume(shared_data() / "headsq-ct/quarter.nhdr");
  const Volume example =
      read_volume(std::filesystem::path(STRATA_SOURCE_DIR) / "examples/headsq-ct.nhdr");
  EXPECT_EQ(own.geom().dims, (Index3{64, 64, 93}));
  expect_spacing(own.geom(), {3.2, 3.2, 1.5});
  EXPECT_FALSE(own.geom().anatomical);
  EXPECT_EQ(std::get<Grid<std::int16_t>>(own.grid).data,
            std::get<Grid<std::int16_t>>(example.grid).data);
}

TEST(SharedData, BrainSkullLabelsGzipWithSpaceDirections) {
  STRATA_REQUIRE_SHARED_DATA();
  for (const char* name : {"Brain.nrrd", "Skull.nrrd", "BrainSkull.nrrd"}) {
    SCOPED_TRACE(name);
    const Volume v = read_volume(shared_data() / "brain-skull-labels" / name);
    EXPECT_EQ(v.type(), VoxelType::u8);
    EXPECT_EQ(v.geom().dims, (Index3{160, 232, 160}));
    expect_spacing(v.geom(), {1.0, 0.898437, 0.898437});
    EXPECT_NEAR(v.geom().origin[0], 229.26, 1e-9);
    EXPECT_NEAR(v.geom().origin[1], -126.419, 1e-9);
    const double z0 = std::string(name) == "BrainSkull.nrrd" ? 403.624 : 405.421;
    EXPECT_NEAR(v.geom().origin[2], z0, 1e-9);
    for (int a = 0; a < 9; ++a) EXPECT_EQ(v.geom().direction[a], identity3()[a]);
    const VolumeStats s = compute_stats(v);
    EXPECT_EQ(s.min, 0);
    EXPECT_EQ(s.max, 1);
    EXPECT_GT(s.nonzero, 10000u);
  }
  // BrainSkull's origin is 2 voxels lower in z than the others.
  const Volume a = read_volume(shared_data() / "brain-skull-labels/Brain.nrrd");
  const Volume b = read_volume(shared_data() / "brain-skull-labels/BrainSkull.nrrd");
  EXPECT_NEAR((a.geom().origin[2] - b.geom().origin[2]) / a.geom().spacing[2], 2.0, 1e-3);
}

TEST(SharedData, BrainIsInsideBrainSkull) {
  STRATA_REQUIRE_SHARED_DATA();
  // Nested boundaries (layers of interest): every brain voxel is a brain+skull voxel once the
  // two-voxel z shift of BrainSkull's origin is taken into account through world coordinates.
  const Volume brain = read_volume(shared_data() / "brain-skull-labels/Brain.nrrd");
  const Volume both = read_volume(shared_data() / "brain-skull-labels/BrainSkull.nrrd");
  const auto& gb = std::get<Grid<std::uint8_t>>(brain.grid);
  const auto& gs = std::get<Grid<std::uint8_t>>(both.grid);
  std::size_t inside = 0, total = 0;
  for (std::int64_t k = 0; k < gb.dims()[2]; ++k)
    for (std::int64_t j = 0; j < gb.dims()[1]; ++j)
      for (std::int64_t i = 0; i < gb.dims()[0]; ++i) {
        if (!gb(i, j, k)) continue;
        const Vec3 w = gb.geom.index_to_world({double(i), double(j), double(k)});
        const Vec3 ijk = gs.geom.world_to_index(w);
        ++total;
        inside +=
            gs.at_or(std::llround(ijk[0]), std::llround(ijk[1]), std::llround(ijk[2]), 0) != 0;
      }
  ASSERT_GT(total, 0u);
  EXPECT_GT(static_cast<double>(inside) / static_cast<double>(total), 0.99);
}
