// The DICOM series assembly on its own (dicom_series.h): header values in, a plan or a one-line
// refusal out, without GDCM or files.
// GCC 12 warns -Wrestrict on plain std::string assignments inlined here (GCC bug 105651, a
// false positive in libstdc++'s _M_replace); nothing in this file copies overlapping memory.
#if defined(__GNUC__) && !defined(__clang__)
#pragma GCC diagnostic ignored "-Wrestrict"
#endif
#include <gtest/gtest.h>

#include <cmath>
#include <functional>

#include "strata/util/error.h"
#include "strata/volume/dicom_series.h"

using namespace strata;
using namespace strata::dicom;

namespace {

/// A folder of `n` axial slices 2 mm apart (given out of order), 8 x 6 pixels of 0.6 x 0.8 mm.
Headers axial(int n) {
  Headers h;
  for (int k = n - 1; k >= 0; --k) {
    auto& v = h.files[std::string("dir/IM").append(std::to_string(k))];
    v[kSeriesUid] = "1.2.3";
    v[kRows] = "6";
    v[kColumns] = "8";
    // Appended, not `"..." + std::to_string(...)`: GCC 12's -Wrestrict misfires on that here.
    v[kPosition] = std::string("-12.5\\30\\").append(std::to_string(7 + 2 * k));
    v[kOrientation] = "1\\0\\0\\0\\1\\0";
    v[kPixelSpacing] = "0.6\\0.8";
    v[kBitsAllocated] = "16";
    v[kBitsStored] = "12";
    v[kHighBit] = "11";
    v[kPixelRepresentation] = "0";
    v[kIntercept] = "-1024";
  }
  return h;
}

std::string refusal(const Headers& h) {
  try {
    plan_series("dir", true, "", h.files.size(), h);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

}  // namespace

TEST(DicomSeries, SlicesInPositionOrderOnTheirGrid) {
  const SeriesPlan p = plan_series("dir", true, "", 5, axial(5));
  ASSERT_EQ(p.slices.size(), 5u);
  for (int k = 0; k < 5; ++k)
    EXPECT_EQ(p.slices[static_cast<std::size_t>(k)],
              std::string("dir/IM").append(std::to_string(k)));
  EXPECT_EQ(p.geom.dims, (Index3{8, 6, 5}));
  EXPECT_DOUBLE_EQ(p.geom.spacing[0], 0.8);  // PixelSpacing's second number: between columns
  EXPECT_DOUBLE_EQ(p.geom.spacing[1], 0.6);
  EXPECT_NEAR(p.geom.spacing[2], 2.0, 1e-12);
  EXPECT_DOUBLE_EQ(p.geom.origin[2], 7.0);
  EXPECT_EQ(p.type, VoxelType::i16);  // 12 unsigned bits - 1024
  EXPECT_EQ(p.intercepts, std::vector<double>(5, -1024.0));
}

TEST(DicomSeries, ARefusalForEachWayOfNotBeingOneGrid) {
  struct Case {
    std::function<void(Headers&)> edit;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {[](Headers& h) { h.files["dir/IM2"][kPosition] = "-12.3\\30\\11"; },
       "slice positions do not lie on one line (dir/IM2 is off it"},
      {[](Headers& h) { h.files["dir/IM2"][kPixelSpacing] = "0.6\\0.9"; },
       "dir/IM2: PixelSpacing differs from the series' first slice"},
      {[](Headers& h) {
         for (auto& [f, v] : h.files) v[kPixelSpacing] = "0,6\\0,8";  // decimal commas
       },
       "PixelSpacing \"0,6\\0,8\" is not two positive numbers"},
      {[](Headers& h) { h.files["dir/IM3"][kSlope] = "1.0\\2.0"; },
       "dir/IM3: RescaleSlope \"1.0\\2.0\" is not a number"},
      {[](Headers& h) {
         for (auto& [f, v] : h.files) v[kHighBit] = "15";
       },
       "HighBit 15 with BitsStored 12 is not supported"},
      {[](Headers& h) { h.files["dir/IM4"][kPosition] = "-12.5\\30\\15.5"; },
       "irregular slice spacing"},
      {[](Headers& h) {
         for (auto& [f, v] : h.files) v[kPixelSpacing] = "1e-200\\1e-200";
       },
       "mm is not usable"},
      {[](Headers& h) { h.files["dir/IM1"][kOrientation] = "0\\1\\0\\0\\0\\1"; },
       "slices of different orientations"},
      {[](Headers& h) { h.files["dir/IM1"][kRows] = "7"; }, "dir/IM1: is 8 x 7 pixels"},
      {[](Headers& h) { h.files["dir/IM1"][kSeriesUid] = "9.9"; }, "holds 2 DICOM series"},
  };
  for (const Case& c : cases) {
    Headers h = axial(5);
    c.edit(h);
    const std::string e = refusal(h);
    EXPECT_NE(e.find(c.expected), std::string::npos)
        << "got: " << e << "\nexpected: " << c.expected;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  }
}

// A multi-frame file's frames may run against the normal (feet to head stored head first): the
// third axis then points along -normal with a positive spacing, so nothing is mirrored.
TEST(DicomSeries, AStackRunningAgainstTheNormalKeepsItsOrientation) {
  const std::vector<Vec3> down = {{0, 0, 9}, {0, 0, 6.5}, {0, 0, 4}, {0, 0, 1.5}};
  const Stack s = regular_stack(down, {0, 0, 1}, {"f1", "f2", "f3", "f4"}, "file");
  EXPECT_NEAR(s.spacing, 2.5, 1e-12);
  EXPECT_NEAR(s.direction[2], -1.0, 1e-12);
  const std::vector<Vec3> zigzag = {{0, 0, 0}, {0, 0, 2}, {0, 0, 1}};
  EXPECT_THROW(regular_stack(zigzag, {0, 0, 1}, {"a", "b", "c"}, "file"), InputError);
}

// The padding's header values: an SS value written as US is read as signed for signed pixels
// only; a limit below the value still gives the range between them; a value that is not one
// integer, or no value, is no padding (a limit alone is none either).
TEST(DicomSeries, PaddingValuesAsScannersWriteThem) {
  Padding p = padding_of("-2000", nullptr, true);
  EXPECT_TRUE(p.on);
  EXPECT_TRUE(p.contains(-2000));
  EXPECT_FALSE(p.contains(-1999));
  EXPECT_FALSE(p.contains(-2001));
  EXPECT_TRUE(padding_of("63536", nullptr, true).contains(-2000));
  EXPECT_TRUE(padding_of("63536", nullptr, false).contains(63536));
  EXPECT_FALSE(padding_of("63536", nullptr, false).contains(-2000));
  EXPECT_TRUE(padding_of("200", nullptr, true).contains(200));  // the tags are 16 bits wide
  p = padding_of("10", "0", false);
  EXPECT_TRUE(p.contains(0) && p.contains(5) && p.contains(10));
  EXPECT_FALSE(p.contains(11));
  p = padding_of("-3024", "x", true);
  EXPECT_TRUE(p.contains(-3024));
  EXPECT_FALSE(p.contains(-3023));
  EXPECT_FALSE(padding_of("1.5", nullptr, true).on);
  EXPECT_FALSE(padding_of("1\\2", nullptr, true).on);
  EXPECT_FALSE(padding_of("", nullptr, true).on);
  EXPECT_FALSE(padding_of(nullptr, "5", true).on);
  EXPECT_FALSE(padding_of(nullptr, nullptr, true).contains(0));
}
