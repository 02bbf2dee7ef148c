// strata parametrize end to end: the files it writes (NAME.uvw.nrrd readable back, NAME.uvw.json
// with the layers, the quality report and the seconds, --keep-stages), the same bytes whatever
// the thread count, and bad input (one line naming the file or option, exit 2, no output).
#include <gtest/gtest.h>

#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>

#include "strata/param/param_io.h"
#include "strata/volume/classify.h"
#include "strata/volume/io.h"
#include "strata/volume/resample.h"
#include "support/support.h"

using strata::test::read_file;
using strata::test::run_cli;
using strata::test::ScratchDir;

namespace {

std::string q(const std::filesystem::path& p) { return strata::test::quoted(p); }

}  // namespace

TEST(CliParametrize, OnionWritesVolumeReportAndStages) {
  ScratchDir dir;
  ASSERT_EQ(run_cli("phantom onion --size 40 -o " + q(dir / "onion.nrrd")).exit_code, 0);
  const auto r =
      run_cli("parametrize " + q(dir / "onion.nrrd") +
              " --outer iso:500 --layer iso:1500 --layer iso:2500@0.25 -o " +
              q(dir / "onion.uvw.nrrd") + " --keep-stages " + q(dir / "stages") + " --json");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j, nlohmann::json::parse(read_file(dir / "onion.uvw.json")));
  ASSERT_EQ(j["layers"].size(), 3u);
  EXPECT_EQ(j["layers"][0]["name"], "outer");
  EXPECT_DOUBLE_EQ(j["layers"][2]["w"].get<double>(), 0.25);
  EXPECT_EQ(j["layers"][2]["w_source"], "user");
  const double w1 = j["layers"][1]["w"].get<double>();
  EXPECT_GT(w1, 0.25);
  EXPECT_LT(w1, 1.0);
  EXPECT_LT(j["quality"]["relative_residual"].get<double>(), 1e-8);
  EXPECT_LE(j["quality"]["flipped_fraction"].get<double>(), 0.005);
  for (const char* k : {"skeleton", "cut", "boundary_uv", "relax", "total"})
    EXPECT_GE(j["seconds"][k].get<double>(), 0.0) << k;
  for (const char* f :
       {"skeleton_tree.vtp", "seam_tree.vtp", "cut_geometry.ply", "surface_uv.vtp", "flipped.nrrd"})
    EXPECT_TRUE(std::filesystem::exists(dir / "stages" / f)) << f;
  // The volume reads back: valid exactly on the outer mask, uvw in [0, 1].
  const strata::ParamVolume p = strata::read_param(dir / "onion.uvw.nrrd");
  // flipped.nrrd: the flipped fraction's voxels, on the object, on the parametrization's grid.
  const strata::Volume fv = strata::read_volume(dir / "stages" / "flipped.nrrd");
  ASSERT_EQ(fv.geom().dims, p.geom.dims);
  std::size_t measured = 0, flipped = 0;
  for (std::size_t n = 0; n < fv.size(); ++n) {
    const double c = fv.value(n);
    ASSERT_TRUE(c == 0 || c == 1 || c == 2) << c;
    if (c == 0) continue;
    ASSERT_EQ(p.valid[n], 1) << "measured off the object at " << n;
    ++measured;
    flipped += c == 2 ? 1 : 0;
  }
  EXPECT_EQ(measured, j["quality"]["jacobian_voxels"].get<std::size_t>());
  EXPECT_GT(measured, p.valid.size() / 20);
  EXPECT_DOUBLE_EQ(double(flipped) / double(measured),
                   j["quality"]["flipped_fraction"].get<double>());
  // Near the surfaces: a part of the measured voxels (the shells' neighbourhoods), as good.
  const auto near = j["quality"]["near_surface_voxels"].get<std::size_t>();
  EXPECT_GT(near, measured / 10);
  EXPECT_LT(near, measured);
  EXPECT_LE(j["quality"]["flipped_near_surfaces"].get<double>(), 0.01);
  const strata::Mask outer =
      strata::classify(strata::read_volume(dir / "onion.nrrd"), strata::parse_spec("iso:500"));
  ASSERT_EQ(p.geom.dims, outer.geom.dims);
  EXPECT_EQ(p.valid, outer.data);
  for (std::size_t n = 0; n < p.valid.size(); ++n)
    if (p.valid[n]) {
      ASSERT_GE(p.w[n], 0.f);
      ASSERT_LE(p.w[n], 1.f);
    }
}

TEST(CliParametrize, SameBytesWithOneAndTwoThreads) {
  ScratchDir dir;
  ASSERT_EQ(run_cli("phantom hand --size 48 -o " + q(dir / "hand.nrrd")).exit_code, 0);
  for (int t : {1, 2}) {
    const auto r =
        run_cli("parametrize " + q(dir / "hand.nrrd") + " --outer iso:500 --threads " +
                std::to_string(t) + " -o " + q(dir / ("hand" + std::to_string(t) + ".uvw.nrrd")));
    ASSERT_EQ(r.exit_code, 0) << r.err;
  }
  const std::string a = read_file(dir / "hand1.uvw.nrrd"), b = read_file(dir / "hand2.uvw.nrrd");
  EXPECT_GT(a.size(), 1000u);
  EXPECT_EQ(a, b);
}

TEST(CliParametrize, BadInputIsOneLineExit2AndLeavesNoOutput) {
  ScratchDir dir;
  ASSERT_EQ(run_cli("phantom sphere --size 32 -o " + q(dir / "s.nrrd")).exit_code, 0);
  ASSERT_EQ(run_cli("phantom torus --closure 1 --size 32 -o " + q(dir / "t.nrrd")).exit_code, 0);
  const std::string out = " -o " + q(dir / "x.uvw.nrrd");
  struct Case {
    std::string args, names;
  } cases[] = {
      {"parametrize " + q(dir / "missing.nrrd") + " --outer iso:500" + out, "missing.nrrd"},
      {"parametrize " + q(dir / "s.nrrd") + " --outer iso:500 --layer iso:abc" + out, "iso:abc"},
      {"parametrize " + q(dir / "s.nrrd") + " --outer iso:500 --layer iso:700@1.5" + out,
       "iso:700@1.5"},
      {"parametrize " + q(dir / "s.nrrd") + " --outer iso:500 --layer iso:99999" + out,
       "iso:99999"},
      {"parametrize " + q(dir / "t.nrrd") + " --outer iso:500" + out, "t.nrrd"},
      // A layer below the outer isovalue holds the whole object: its surface is the outer one,
      // with or without a w of its own.
      {"parametrize " + q(dir / "s.nrrd") + " --outer iso:500 --layer iso:300@0.5" + out,
       "iso:300: the layer's surface is (almost all) the outer surface"},
      {"parametrize " + q(dir / "s.nrrd") + " --outer iso:500 --layer iso:300" + out,
       "iso:300: the layer's surface is (almost all) the outer surface"},
      // Spec syntax and options parametrize does not have: said before the scan is read.
      {"parametrize " + q(dir / "s.nrrd") + " --outer iso: " + out, "--outer: iso:"},
      {"parametrize " + q(dir / "s.nrrd") + " --outer iso:500 --any-topology" + out,
       "--any-topology"},
      {"parametrize " + q(dir / "s.nrrd") + " --outer iso:500 --downsampel 2" + out,
       "did you mean --downsample?"},
      {"parametrize " + q(dir / "s.nrrd") + " --outer iso:500 --skeleton-from-layer" + out,
       "--skeleton-from-layer"},
      // Outputs that cannot be written: refused before the work, so --keep-stages under a
      // file no longer leaves the uvw and its report behind.
      {"parametrize " + q(dir / "s.nrrd") + " --outer iso:500 -o " + q(dir / "no/x.uvw.nrrd"),
       "no/x.uvw.nrrd: its folder"},
      // The uvw is a NRRD whatever the name says: a .png name would hold NRRD bytes.
      {"parametrize " + q(dir / "s.nrrd") + " --outer iso:500 -o " + q(dir / "x.png"),
       "x.png: name the parametrization NAME.uvw.nrrd"},
      // A threshold at or below the scan's minimum: the whole box is not an object.
      {"parametrize " + q(dir / "s.nrrd") + " --outer iso:-5 " + out,
       "--outer iso:-5: every voxel of"},
      {"parametrize " + q(dir / "s.nrrd") + " --outer iso:500 --keep-stages " +
           q(dir / "s.nrrd" / "stages") + out,
       "s.nrrd is not a folder"},
  };
  for (const auto& c : cases) {
    const auto r = run_cli(c.args);
    EXPECT_EQ(r.exit_code, 2) << c.args << "\n" << r.err;
    EXPECT_EQ(strata::test::line_count(r.err), 1u) << r.err;
    EXPECT_NE(r.err.find(c.names), std::string::npos) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "x.uvw.nrrd")) << c.args;
    EXPECT_FALSE(std::filesystem::exists(dir / "x.uvw.json")) << c.args;
    EXPECT_FALSE(std::filesystem::exists(dir / "x.png")) << c.args;
  }
  // x.nrrd's report would be x.json, which may be the user's scene: the name is refused and
  // the scene left as it was.
  strata::test::write_file(dir / "x.json", "{\"volume\": \"s.nrrd\"}\n");
  const auto r =
      run_cli("parametrize " + q(dir / "s.nrrd") + " --outer iso:500 -o " + q(dir / "x.nrrd"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("x.nrrd: name the parametrization NAME.uvw.nrrd"), std::string::npos)
      << r.err;
  EXPECT_EQ(strata::test::read_file(dir / "x.json"), "{\"volume\": \"s.nrrd\"}\n");
  EXPECT_FALSE(std::filesystem::exists(dir / "x.nrrd"));
}

// The sidecar records every option that shapes the result: the outer mask's cleaning too, so
// that the run can be rebuilt from its outputs and eval's --iso V:R can take the sealing
// radius.  The cleaned-up and the plain run differ in the sidecar, not only in the voxels.
TEST(CliParametrize, TheSidecarRecordsTheMaskCleaning) {
  ScratchDir dir;
  ASSERT_EQ(run_cli("phantom onion --size 24 -o " + q(dir / "onion.nrrd")).exit_code, 0);
  const auto r = run_cli("parametrize " + q(dir / "onion.nrrd") +
                         " --outer iso:500 --largest --fill-cavities --close 2 --open 1 "
                         "--layer iso:1500 --layer-close 1 --json -o " +
                         q(dir / "a.uvw.nrrd"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["options"]["largest"], true);
  EXPECT_EQ(j["options"]["fill_cavities"], true);
  EXPECT_EQ(j["options"]["close"], 2);
  EXPECT_EQ(j["options"]["open"], 1);
  EXPECT_EQ(j["options"]["layer_close"], 1);
  const auto plain = run_cli("parametrize " + q(dir / "onion.nrrd") +
                             " --outer iso:500 --json -o " + q(dir / "b.uvw.nrrd"));
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  const auto k = nlohmann::json::parse(plain.out);
  EXPECT_EQ(k["options"]["largest"], false);
  EXPECT_EQ(k["options"]["close"], 0);
}

TEST(CliParametrize, DownsampleParametrizesACoarseGridThatTexturesTheScan) {
  // --downsample 2: the object classified on the scan's grid, parametrized on the grid half as
  // fine over the same box; `strata render` textures the full-resolution scan with it.
  ScratchDir dir;
  ASSERT_EQ(run_cli("phantom onion --size 48 -o " + q(dir / "onion.nrrd")).exit_code, 0);
  const auto r = run_cli("parametrize " + q(dir / "onion.nrrd") +
                         " --outer iso:500 --layer iso:1500 --downsample 2 --json -o " +
                         q(dir / "o2.uvw.nrrd"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["options"]["downsample"], 2);
  EXPECT_LE(j["quality"]["flipped_fraction"].get<double>(), 0.01);
  const strata::Volume scan = strata::read_volume(dir / "onion.nrrd");
  const strata::ParamVolume p = strata::read_param(dir / "o2.uvw.nrrd");
  ASSERT_EQ(p.geom.dims, (strata::Index3{24, 24, 24}));
  EXPECT_TRUE(strata::same_box(p.geom, scan.geom()));
  // Valid exactly on the outer mask's majority vote.
  const strata::Mask outer = strata::classify(scan, strata::parse_spec("iso:500"));
  EXPECT_EQ(p.valid, strata::downsample_mask(outer, p.geom).data);

  // strata info reads it as what it is, with what its sidecar says.
  const auto ri = run_cli("info " + q(dir / "o2.uvw.nrrd") + " --json");
  ASSERT_EQ(ri.exit_code, 0) << ri.err;
  const auto info = nlohmann::json::parse(ri.out);
  EXPECT_EQ(info["format"], "parametrization");
  EXPECT_EQ(info["dims"], nlohmann::json::parse("[24, 24, 24]"));
  std::size_t valid = 0;
  for (auto x : p.valid) valid += x;
  EXPECT_EQ(info["parametrized"].get<std::size_t>(), valid);
  EXPECT_EQ(info["options"]["downsample"], 2);
  ASSERT_EQ(info["layers"].size(), 2u);
  EXPECT_DOUBLE_EQ(info["ranges"]["w"][1].get<double>(), 1.0);
  EXPECT_NE(run_cli("info " + q(dir / "o2.uvw.nrrd")).out.find("downsample 2"), std::string::npos);
  // Its report is not what info reads; the error names the file it wants.  Another JSON file
  // is said to be JSON, and a missing one keeps the reader's reason.
  const auto rj = run_cli("info " + q(dir / "o2.uvw.json"));
  EXPECT_EQ(rj.exit_code, 2);
  EXPECT_EQ(strata::test::line_count(rj.err), 1u) << rj.err;
  EXPECT_NE(rj.err.find("give that file"), std::string::npos) << rj.err;
  EXPECT_NE(rj.err.find((dir / "o2.uvw.nrrd").string()), std::string::npos) << rj.err;
  strata::test::write_file(dir / "scene.json", "{}");
  const auto rs = run_cli("info " + q(dir / "scene.json"));
  EXPECT_EQ(rs.exit_code, 2);
  EXPECT_NE(rs.err.find("is JSON"), std::string::npos) << rs.err;
  const auto rm = run_cli("info " + q(dir / "missing.json"));
  EXPECT_EQ(rm.exit_code, 2);
  EXPECT_EQ(rm.err.find("is JSON"), std::string::npos) << rm.err;
  EXPECT_NE(rm.err.find("missing.json"), std::string::npos) << rm.err;

  const std::string layers =
      R"("texture_layers": [{"range": [400, 100000], "texture": "checker", "effect": "color"}])";
  auto scene = [&](const std::string& uvw) {
    return R"({"volume": "onion.nrrd", "uvw": ")" + uvw +
           R"(", "size": [64, 64], "transfer_function": [{"value": 400, "rgba": [1, 1, 1, 0]},
              {"value": 600, "rgba": [1, 1, 1, 1]}], )" +
           layers + "}";
  };
  strata::test::write_file(dir / "s.json", scene("o2.uvw.nrrd"));
  const auto rr = run_cli("render " + q(dir / "s.json") + " -o " + q(dir / "s.png"));
  EXPECT_EQ(rr.exit_code, 0) << rr.err;
  ASSERT_TRUE(std::filesystem::exists(dir / "s.png"));
  // Without the texture layer the picture is another one: the coarse uvw was applied.
  std::string plain_scene = scene("o2.uvw.nrrd");
  plain_scene.replace(plain_scene.find(layers), layers.size(), R"("texture_layers": [])");
  strata::test::write_file(dir / "p.json", plain_scene);
  ASSERT_EQ(run_cli("render " + q(dir / "p.json") + " -o " + q(dir / "p.png")).exit_code, 0);
  EXPECT_NE(read_file(dir / "s.png"), read_file(dir / "p.png"));

  // A parametrization of another scan (another box) is refused, naming the uvw.
  ASSERT_EQ(run_cli("phantom onion --size 40 -o " + q(dir / "small.nrrd")).exit_code, 0);
  ASSERT_EQ(run_cli("parametrize " + q(dir / "small.nrrd") + " --outer iso:500 --downsample 2 -o " +
                    q(dir / "small.uvw.nrrd"))
                .exit_code,
            0);
  strata::test::write_file(dir / "bad.json", scene("small.uvw.nrrd"));
  const auto rb = run_cli("render " + q(dir / "bad.json") + " -o " + q(dir / "bad.png"));
  EXPECT_EQ(rb.exit_code, 2) << rb.err;
  EXPECT_EQ(strata::test::line_count(rb.err), 1u) << rb.err;
  EXPECT_NE(rb.err.find("uvw"), std::string::npos) << rb.err;
  EXPECT_NE(rb.err.find("another box"), std::string::npos) << rb.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "bad.png"));

  // strata eval measures it on its own grid, the scan resampled onto it.
  const auto re =
      run_cli("eval " + q(dir / "onion.nrrd") + " " + q(dir / "o2.uvw.nrrd") +
              " --iso 500 --no-baselines --no-harmonic --phantom-size 0 -o " + q(dir / "report"));
  ASSERT_EQ(re.exit_code, 0) << re.err;
  const auto rep = nlohmann::json::parse(read_file(dir / "report" / "report.json"));
  EXPECT_EQ(rep["scan_resampled_to"], "24x24x24");
  ASSERT_TRUE(rep.contains("stretch")) << rep.dump().substr(0, 400);
}

TEST(CliParametrize, AMemoryLimitSaysHowDownsamplingHelps) {
  // The onion at 48^3: the potential field needs about 31 MiB on the scan's grid and just under 12
  // MiB on the grid half as fine.  With 20 MiB allowed the first is refused with the hint, the
  // second runs.
  ScratchDir dir;
  ASSERT_EQ(run_cli("phantom onion --size 48 -o " + q(dir / "onion.nrrd")).exit_code, 0);
  const std::string base =
      "parametrize " + q(dir / "onion.nrrd") + " --outer iso:500 --max-memory 20";
  const auto r = run_cli(base + " -o " + q(dir / "x.uvw.nrrd"));
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_EQ(strata::test::line_count(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("potential field: needs"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("--downsample 2"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "x.uvw.nrrd"));
  const auto r2 = run_cli(base + " --downsample 2 -o " + q(dir / "x.uvw.nrrd"));
  EXPECT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "x.uvw.nrrd"));
}

TEST(CliParametrize, DownsampleAutoPicksTheSmallestFactorThatFits) {
  // The same onion: 31 MiB for the field on the scan's grid, just under 12 at half resolution, 10
  // at a third (8 of them FFTW's pages).  auto takes the finest grid that fits --max-memory, says
  // so, and writes the factor to the report; nothing fits in 1 MiB.
  ScratchDir dir;
  ASSERT_EQ(run_cli("phantom onion --size 48 -o " + q(dir / "onion.nrrd")).exit_code, 0);
  const std::string base =
      "parametrize " + q(dir / "onion.nrrd") + " --outer iso:500 --downsample auto";
  struct Case {
    int mib;
    int factor;
    strata::Index3 dims;
  };
  for (const Case c :
       {Case{64, 1, {48, 48, 48}}, Case{20, 2, {24, 24, 24}}, Case{10, 3, {16, 16, 16}}}) {
    const auto r = run_cli(base + " --max-memory " + std::to_string(c.mib) + " --json -o " +
                           q(dir / "a.uvw.nrrd"));
    ASSERT_EQ(r.exit_code, 0) << c.mib << ": " << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["options"]["downsample"], c.factor) << c.mib;
    EXPECT_EQ(j["options"]["downsample_auto"], true);
    EXPECT_EQ(strata::read_param(dir / "a.uvw.nrrd").geom.dims, c.dims) << c.mib;
    EXPECT_NE(r.err.find("--downsample auto: " + std::to_string(c.factor)), std::string::npos)
        << r.err;
  }
  // The factor auto took gives the same file when given by hand.
  const auto rb = run_cli(base + " --max-memory 20 -o " + q(dir / "b.uvw.nrrd"));
  ASSERT_EQ(rb.exit_code, 0) << rb.err;
  const auto rh = run_cli("parametrize " + q(dir / "onion.nrrd") +
                          " --outer iso:500 --downsample 2 -o " + q(dir / "h.uvw.nrrd"));
  ASSERT_EQ(rh.exit_code, 0) << rh.err;
  EXPECT_EQ(read_file(dir / "b.uvw.nrrd"), read_file(dir / "h.uvw.nrrd"));

  const auto rq = run_cli("--quiet " + base + " --max-memory 20 -o " + q(dir / "q.uvw.nrrd"));
  EXPECT_EQ(rq.exit_code, 0);
  EXPECT_EQ(rq.err, "");

  const auto rn = run_cli(base + " --max-memory 1 -o " + q(dir / "n.uvw.nrrd"));
  EXPECT_EQ(rn.exit_code, 2);
  EXPECT_EQ(strata::test::line_count(rn.err), 1u) << rn.err;
  EXPECT_NE(rn.err.find("onion.nrrd"), std::string::npos) << rn.err;
  EXPECT_NE(rn.err.find("factor of 16"), std::string::npos) << rn.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "n.uvw.nrrd"));

  for (const char* bad : {"0", "2x"}) {
    const auto rx =
        run_cli("parametrize " + q(dir / "onion.nrrd") + " --outer iso:500 --downsample " + bad +
                " -o " + q(dir / "x.uvw.nrrd"));
    EXPECT_EQ(rx.exit_code, 2) << bad;
    EXPECT_NE(rx.err.find("--downsample"), std::string::npos) << rx.err;
    EXPECT_NE(rx.err.find("neither a factor"), std::string::npos) << rx.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "x.uvw.nrrd"));
  }
}

TEST(CliParametrize, AMaskSavedOnItsOwnGridIsPlacedByPosition) {
  // A layer of interest from a segmentation tool, saved cropped to its extent (its own origin
  // and dims): placed on the scan's grid by world position, it parametrizes exactly as the mask
  // on the scan's grid does.  One that lies elsewhere is refused, naming it.
  ScratchDir dir;
  ASSERT_EQ(run_cli("phantom onion --size 40 -o " + q(dir / "onion.nrrd")).exit_code, 0);
  const strata::Volume scan = strata::read_volume(dir / "onion.nrrd");
  const strata::Mask layer = strata::classify(scan, strata::parse_spec("iso:1500"));
  strata::write_volume(dir / "full.nrrd", layer);
  strata::Index3 lo{40, 40, 40}, hi{-1, -1, -1};
  for (std::int64_t k = 0; k < 40; ++k)
    for (std::int64_t j = 0; j < 40; ++j)
      for (std::int64_t i = 0; i < 40; ++i)
        if (layer(i, j, k))
          for (int a = 0; a < 3; ++a) {
            const std::int64_t p = a == 0 ? i : a == 1 ? j : k;
            lo[a] = std::min(lo[a], p - 1);
            hi[a] = std::max(hi[a], p + 1);
          }
  strata::Geometry g = scan.geom();
  g.dims = {hi[0] - lo[0] + 1, hi[1] - lo[1] + 1, hi[2] - lo[2] + 1};
  g.origin = scan.geom().index_to_world({double(lo[0]), double(lo[1]), double(lo[2])});
  ASSERT_LT(g.dims[0], 40);
  strata::Mask crop(g, 0);
  for (std::int64_t k = 0; k < g.dims[2]; ++k)
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i)
        crop(i, j, k) = layer(i + lo[0], j + lo[1], k + lo[2]);
  strata::write_volume(dir / "crop.nrrd", crop);

  const std::string base = "parametrize " + q(dir / "onion.nrrd") + " --outer iso:500";
  for (const char* name : {"full", "crop"}) {
    const auto r = run_cli(base + " --layer mask:" + q(dir / (std::string(name) + ".nrrd")) +
                           " -o " + q(dir / (std::string(name) + ".uvw.nrrd")));
    ASSERT_EQ(r.exit_code, 0) << name << ": " << r.err;
  }
  EXPECT_EQ(read_file(dir / "crop.uvw.nrrd"), read_file(dir / "full.uvw.nrrd"));

  // Partly off the scan's grid: the part inside is kept and the rest is named in a warning.
  strata::Mask half = crop;
  half.geom.origin = scan.geom().index_to_world({double(lo[0]) + 20, double(lo[1]), double(lo[2])});
  strata::write_volume(dir / "half.nrrd", half);
  const auto rh =
      run_cli("classify " + q(dir / "onion.nrrd") + " --outer mask:" + q(dir / "half.nrrd") +
              " --any-topology -o " + q(dir / "h.nrrd"));
  ASSERT_EQ(rh.exit_code, 0) << rh.err;
  EXPECT_NE(rh.err.find("warning: "), std::string::npos) << rh.err;
  EXPECT_NE(rh.err.find("lie outside the grid"), std::string::npos) << rh.err;
  std::size_t inside_crop = 0, kept = 0, in_reach = 0;
  for (auto x : crop.data) inside_crop += x;
  const strata::Volume hv = strata::read_volume(dir / "h.nrrd");
  const strata::Mask hm = strata::classify(hv, strata::parse_spec("label:1"));
  for (auto x : hm.data) kept += x;
  for (std::int64_t k = 0; k < g.dims[2]; ++k)
    for (std::int64_t j = 0; j < g.dims[1]; ++j)
      for (std::int64_t i = 0; i < g.dims[0]; ++i)
        if (crop(i, j, k) && i + lo[0] + 20 < 40) ++in_reach;
  EXPECT_EQ(kept, in_reach);
  EXPECT_LT(kept, inside_crop);
  EXPECT_NE(rh.err.find(std::to_string(inside_crop - kept) + " of its object voxels"),
            std::string::npos)
      << rh.err;

  // A file of the scan's dims that says nothing of its place (a raw export: origin 0, identity)
  // is taken voxel for voxel, as before, on a scan placed elsewhere.
  strata::Volume placed = scan;
  placed.geom().origin = {12.5, -40, 7};
  strata::write_volume(dir / "placed.nrrd", placed);
  strata::Mask raw = layer;
  raw.geom = strata::Geometry();
  raw.geom.dims = layer.geom.dims;
  strata::write_volume(dir / "raw.nrrd", raw);
  const auto rr =
      run_cli("classify " + q(dir / "placed.nrrd") + " --outer mask:" + q(dir / "raw.nrrd") +
              " --any-topology -o " + q(dir / "r.nrrd"));
  ASSERT_EQ(rr.exit_code, 0) << rr.err;
  EXPECT_EQ(rr.err, "");
  const strata::Mask rm2 =
      strata::classify(strata::read_volume(dir / "r.nrrd"), strata::parse_spec("label:1"));
  EXPECT_EQ(rm2.data, layer.data);

  strata::Mask far = crop;
  far.geom.origin[0] += 1000;
  strata::write_volume(dir / "far.nrrd", far);
  const auto rf =
      run_cli(base + " --layer mask:" + q(dir / "far.nrrd") + " -o " + q(dir / "far.uvw.nrrd"));
  EXPECT_EQ(rf.exit_code, 2);
  EXPECT_EQ(strata::test::line_count(rf.err), 1u) << rf.err;
  EXPECT_NE(rf.err.find("far.nrrd"), std::string::npos) << rf.err;
  EXPECT_NE(rf.err.find("elsewhere in space"), std::string::npos) << rf.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "far.uvw.nrrd"));
}

TEST(CliParametrize, ALabelOfALabelMapIsALayerAndAMaskOfOneSaysItMergesThem) {
  // A segmentation tool's label map beside the scan (onion: 1 the outer shell, 2 what lies
  // inside it): label:2:FILE is the same layer as the isovalue that made label 2, and mask:FILE
  // takes both labels, with a warning that names them and the spec that takes one.
  ScratchDir dir;
  ASSERT_EQ(run_cli("phantom onion --size 40 -o " + q(dir / "onion.nrrd")).exit_code, 0);
  const strata::Volume scan = strata::read_volume(dir / "onion.nrrd");
  strata::Grid<std::uint8_t> labels(scan.geom(), 0);
  for (std::size_t n = 0; n < labels.data.size(); ++n)
    labels.data[n] = scan.value(n) >= 1500 ? 2 : scan.value(n) >= 500 ? 1 : 0;
  strata::write_volume(dir / "labels.nrrd", labels);
  const std::string base = "parametrize " + q(dir / "onion.nrrd") + " --outer iso:500";
  const auto ri = run_cli(base + " --layer iso:1500 -o " + q(dir / "iso.uvw.nrrd"));
  ASSERT_EQ(ri.exit_code, 0) << ri.err;
  const auto rl =
      run_cli(base + " --layer label:2:" + q(dir / "labels.nrrd") + " -o " + q(dir / "l.uvw.nrrd"));
  ASSERT_EQ(rl.exit_code, 0) << rl.err;
  EXPECT_EQ(rl.err.find("warning"), std::string::npos) << rl.err;
  const strata::ParamVolume a = strata::read_param(dir / "iso.uvw.nrrd"),
                            b = strata::read_param(dir / "l.uvw.nrrd");
  EXPECT_EQ(a.u, b.u);
  EXPECT_EQ(a.w, b.w);
  // The merged labels are the whole object: refused as the outer surface, after the warning.
  const auto rm =
      run_cli(base + " --layer mask:" + q(dir / "labels.nrrd") + " -o " + q(dir / "m.uvw.nrrd"));
  EXPECT_NE(rm.err.find("warning: " + (dir / "labels.nrrd").string() + ": mask:"),
            std::string::npos)
      << rm.err;
  EXPECT_NE(rm.err.find("holds 2 values (1, 2): label:N:"), std::string::npos) << rm.err;
  // A label that the file does not hold is an empty mask, naming the spec and the values.
  const auto r9 =
      run_cli(base + " --layer label:9:" + q(dir / "labels.nrrd") + " -o " + q(dir / "9.uvw.nrrd"));
  EXPECT_EQ(r9.exit_code, 2);
  EXPECT_NE(r9.err.find("label:9:"), std::string::npos) << r9.err;
  EXPECT_NE(r9.err.find("from 0 to 2"), std::string::npos) << r9.err;
}

TEST(CliParametrize, SkeletonOpenAutoOpensUntilTheOuterSurfaceDoesNotFold) {
  // The brain-skull masks on the grid half as fine: the skeleton of the masks as they are forks
  // at the neck, where the scan cut the head flat, and the outer surface's map folds there; the
  // default (auto) opens the mask for the skeleton until it does not.
  STRATA_REQUIRE_SHARED_DATA();
  ScratchDir dir;
  const auto d = strata::test::shared_data() / "brain-skull-labels";
  const std::string base =
      "parametrize " + q(d / "BrainSkull.nrrd") +
      " --outer label:1 --close 20 --downsample 2 --layer mask:" + q(d / "Brain.nrrd") + " --json";
  const auto ra = run_cli(base + " -o " + q(dir / "a.uvw.nrrd"));
  ASSERT_EQ(ra.exit_code, 0) << ra.err;
  const auto a = nlohmann::json::parse(ra.out);
  const auto& tries = a["skeleton"]["open_tries"];
  ASSERT_GE(tries.size(), 2u) << tries;
  EXPECT_EQ(tries[0]["radius"], 0);
  const int chosen = a["skeleton"]["open_radius"].get<int>();
  EXPECT_EQ(tries.back()["radius"], chosen);
  EXPECT_EQ(a["options"]["skeleton_open"], chosen);
  EXPECT_TRUE(a["options"]["skeleton_open_auto"].get<bool>());
  // Every try before the chosen one failed or folded over the limit; the chosen one did not.
  for (std::size_t i = 0; i + 1 < tries.size(); ++i)
    EXPECT_TRUE(tries[i].contains("failure") ||
                tries[i]["outer_surface_folded"].get<double>() > 0.05)
        << tries[i];
  EXPECT_LE(tries.back()["outer_surface_folded"].get<double>(), 0.05);
  EXPECT_DOUBLE_EQ(a["quality"]["outer_surface_folded"].get<double>(),
                   tries.back()["outer_surface_folded"].get<double>());
  // What the search saves the picture from: the mask's own skeleton (radius 0) folds the frames
  // near the surfaces at least twice as often.
  const auto r0 = run_cli(base + " --skeleton-open 0 -o " + q(dir / "z.uvw.nrrd"));
  ASSERT_EQ(r0.exit_code, 0) << r0.err;
  const auto z = nlohmann::json::parse(r0.out);
  EXPECT_TRUE(z["skeleton"]["open_tries"].empty());
  EXPECT_FALSE(z["options"]["skeleton_open_auto"].get<bool>());
  if (!tries[0].contains("failure")) {
    EXPECT_DOUBLE_EQ(z["quality"]["outer_surface_folded"].get<double>(),
                     tries[0]["outer_surface_folded"].get<double>());
  }
  EXPECT_GT(z["quality"]["flipped_near_surfaces"].get<double>(),
            2 * a["quality"]["flipped_near_surfaces"].get<double>());
  EXPECT_LT(a["quality"]["flipped_near_surfaces"].get<double>(), 0.05);
  // The radius it chose, asked for: the same bytes.
  const auto rc =
      run_cli(base + " --skeleton-open " + std::to_string(chosen) + " -o " + q(dir / "c.uvw.nrrd"));
  ASSERT_EQ(rc.exit_code, 0) << rc.err;
  EXPECT_EQ(read_file(dir / "c.uvw.nrrd"), read_file(dir / "a.uvw.nrrd"));
  // Neither a radius nor auto: one line, exit 2, nothing written.
  for (const char* bad : {"wide", "0x10", "65", "-1", "2.5", "AUTO"}) {
    const auto rb = run_cli(base + " --skeleton-open " + bad + " -o " + q(dir / "b.uvw.nrrd"));
    EXPECT_EQ(rb.exit_code, 2) << bad;
    EXPECT_NE(rb.err.find("is neither a radius from 0 to 64 (voxels) nor auto"), std::string::npos)
        << rb.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "b.uvw.nrrd"));
  }
}
