// Steps 1-5 on a real scan: the tooth CT (../shared/data/tooth-ct) with the dentin as a layer of
// interest, as in the paper.  Bounds are the measured figures with a margin (see docs/param.md):
// the tooth's curve skeleton is one short branch, its two roots are far from it.
#include <gtest/gtest.h>

#include "strata/param/pipeline.h"
#include "strata/volume/classify.h"
#include "strata/volume/io.h"
#include "support/support.h"

using namespace strata;

namespace {

/// The README's tooth: the object iso:500 (largest component, cavities filled) and the dentin
/// iso:750 sealed by 3 voxels as its layer of interest.
struct Tooth {
  Mask outer;
  LayerOfInterest dentin;
};

Tooth tooth() {
  const Volume v = read_volume(test::shared_data() / "tooth-ct/tooth.nhdr");
  return {clean_mask(classify(v, parse_spec("iso:500")), {.largest = true, .fill_cavities = true}),
          {"iso:750",
           clean_mask(classify(v, parse_spec("iso:750")),
                      {.largest = true, .fill_cavities = true, .close_radius = 3}),
           {}}};
}

}  // namespace

TEST(ParametrizeReal, ToothWithDentinLayer) {
  STRATA_REQUIRE_SHARED_DATA();
  const Tooth t = tooth();
  const PipelineResult r = parametrize_volume(t.outer, {t.dentin});
  const ParamQuality& q = r.param.quality;
  ASSERT_EQ(r.param.layers.size(), 1u);
  const double w = r.param.layers[0].w;
  std::printf(
      "tooth: dentin w %.3f, residual %.2e, flipped %.4f of %zu, w monotone %.3f, uv "
      "coverage outer %.2f dentin %.2f, %.1f s\n",
      w, q.relative_residual, q.flipped_fraction, q.jacobian_voxels, q.w_monotone_fraction,
      q.outer_uv_coverage, r.param.layers[0].uv_coverage,
      r.seconds_skeleton + r.seconds_cut + r.seconds_param);
  EXPECT_GT(w, 0.5);
  EXPECT_LT(w, 1.0);
  EXPECT_LT(q.relative_residual, 1e-8);
  EXPECT_EQ(q.islands, 0u);
  EXPECT_GT(q.jacobian_voxels, 100000u);
  EXPECT_LT(q.flipped_fraction, 0.02);     // measured 0.0105
  EXPECT_GT(q.w_monotone_fraction, 0.93);  // measured 0.960
  EXPECT_GT(q.outer_uv_coverage, 0.9);
  EXPECT_GT(r.param.layers[0].uv_coverage, 0.9);
  EXPECT_TRUE(r.warnings.empty());
}

// The skeleton of the dentin (--skeleton-from-layer) has 4 forks and 9 branches, two forks two
// voxels apart in a pit between the roots: there the paths' angles misorder the seam tree's
// turns, and the Euler tour put a whole branch's visits at mirrored places on the square (34 % of
// the voxels' frames flipped, 44 % near the surfaces).  The tour's spread chooses those turns.
TEST(ParametrizeReal, ToothSkeletonFromTheDentinDoesNotFoldTheSurface) {
  STRATA_REQUIRE_SHARED_DATA();
  const Tooth t = tooth();
  const PipelineResult r = parametrize_volume(t.outer, {t.dentin}, {.skeleton_from_layer = true});
  const ParamQuality& q = r.param.quality;
  std::printf(
      "tooth, skeleton from the dentin: %zu forks, %zu turns chosen by the spread, "
      "flipped %.4f (near the surfaces %.4f)\n",
      r.skeleton.tree.forks(), q.seam_nodes_reordered, q.flipped_fraction, q.flipped_near_surfaces);
  ASSERT_GE(r.skeleton.tree.forks(), 2u);
  EXPECT_GE(q.seam_nodes_reordered, 1u);
  EXPECT_LT(q.flipped_fraction, 0.05);       // measured 0.025 (0.340 by the angles alone)
  EXPECT_LT(q.flipped_near_surfaces, 0.05);  // measured 0.012 (0.437)
  EXPECT_GT(r.param.layers[0].uv_coverage, 0.9);
}
