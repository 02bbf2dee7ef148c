// Fig. 11's skeleton parameter sweep.
#include <gtest/gtest.h>

#include "strata/eval/sweep.h"
#include "strata/skeleton/curve_skeleton.h"
#include "strata/util/error.h"
#include "strata/volume/classify.h"
#include "strata/volume/phantom.h"

namespace strata::eval {
namespace {

Mask hand_mask(int size) {
  const Phantom ph = make_phantom(PhantomKind::hand, {.size = size});
  return clean_mask(classify(Volume{ph.volume}, parse_spec("iso:500")),
                    {.largest = true, .fill_cavities = true});
}

int count(const render::Image& img, int r, int g, int b) {
  int n = 0;
  for (std::size_t p = 0; p + 3 < img.rgba.size(); p += 4)
    n += img.rgba[p] == r && img.rgba[p + 1] == g && img.rgba[p + 2] == b;
  return n;
}

TEST(SkeletonSweep, EachCellIsTheSkeletonOfItsParametersWithItsPicture) {
  const Mask hand = hand_mask(40);
  const std::vector<SweepCell> cells =
      skeleton_sweep(hand, {{4, 30}, {4, 60}, {8, 30}, {8, 60}}, 2);
  ASSERT_EQ(cells.size(), 4u);
  for (const SweepCell& c : cells) {
    SCOPED_TRACE(testing::Message() << "m " << c.order << ", " << c.divergence_percent << " %");
    // The same tree as the skeleton step run directly with these parameters.
    SkeletonOptions so;
    so.order = c.order;
    so.divergence_percent = c.divergence_percent;
    const SkeletonResult direct = curve_skeleton(hand, so);
    EXPECT_EQ(c.leaves, direct.tree.leaves());
    EXPECT_EQ(c.branches, direct.tree.branches.size());
    EXPECT_GE(c.leaves, 2u);  // the hand's fingers and wrist give several ends
    EXPECT_EQ(c.outside_voxels, 0u);
    EXPECT_TRUE(c.error.empty()) << c.error;
    EXPECT_GT(c.cut_triangles, 0u);
    // The picture: the silhouette, the sheet over it and the red skeleton, each present.
    EXPECT_EQ(c.image.width, 2 * 40);
    const int red = count(c.image, 220, 30, 30), grey = count(c.image, 190, 190, 190);
    EXPECT_GT(red, 4 * 10);
    EXPECT_GT(grey, red);
    int tinted = 0;  // blended towards blue: blue channel above red
    for (std::size_t p = 0; p + 3 < c.image.rgba.size(); p += 4)
      tinted += c.image.rgba[p + 2] > c.image.rgba[p] + 10;
    EXPECT_GT(tinted, 20);
  }
  // In the order given.
  EXPECT_EQ(cells[0].order, 4);
  EXPECT_EQ(cells[1].order, 4);
  EXPECT_EQ(cells[1].divergence_percent, 60);
  EXPECT_EQ(cells[2].order, 8);
  EXPECT_THROW(skeleton_sweep(hand, {{4, 30}}, 0), InputError);
}

}  // namespace
}  // namespace strata::eval
