// strata eval end to end: report.json with the stretch table, the delta profile and the w
// histogram; index.md, index.html and the PNGs; the same table on a second run; bad input (one
// line, exit 2, no report).
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "strata/render/analytic_uvw.h"
#include "strata/render/image.h"
#include "strata/render/uvw.h"
#include "support/support.h"

using strata::test::line_count;
using strata::test::read_file;
using strata::test::run_cli;
using strata::test::ScratchDir;

namespace {

std::string q(const std::filesystem::path& p) { return strata::test::quoted(p); }

/// An onion phantom parametrized with its middle shell as a layer of interest.
void make_onion(const ScratchDir& dir) {
  ASSERT_EQ(run_cli("phantom onion --size 32 -o " + q(dir / "onion.nrrd")).exit_code, 0);
  const auto r = run_cli("parametrize " + q(dir / "onion.nrrd") +
                         " --outer iso:500 --layer iso:1500 -o " + q(dir / "onion.uvw.nrrd"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
}

}  // namespace

TEST(CliEval, OnionReportHasTheTableAndTheFigures) {
  ScratchDir dir;
  make_onion(dir);
  const std::string args =
      "eval " + q(dir / "onion.nrrd") + " " + q(dir / "onion.uvw.nrrd") +
      " --iso 500 --iso 1500:0 --iso iso:2500 --phantom-size 32 -o ";  // iso:V as --outer writes it
  const auto r = run_cli(args + q(dir / "report") + " --meshes");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f :
       {"report.json", "index.md", "index.html", "delta_profile.png", "w_histogram.png",
        "w_strata_z.png", "w_harmonic_z.png", "mesh_0.vtp", "mesh_1.vtp", "mesh_2.vtp"})
    EXPECT_TRUE(std::filesystem::exists(dir / "report" / f)) << f;
  EXPECT_EQ(read_file(dir / "report" / "mesh_1.vtp").rfind("<?xml", 0), 0u);
  EXPECT_NE(read_file(dir / "report" / "index.md").find("`mesh_1.vtp` (`iso:1500:0`)"),
            std::string::npos);
  const auto j = nlohmann::json::parse(read_file(dir / "report" / "report.json"));
  for (const char* s : {"iso:500", "iso:1500:0"}) {  // a sealed surface keeps its radius
    ASSERT_TRUE(j["stretch"].contains(s)) << s;
    for (const char* m : {"strata", "floater", "conformal", "barycentric", "authalic", "lscm"}) {
      ASSERT_TRUE(j["stretch"][s].contains(m)) << s << " " << m << ": " << j["surfaces"][s];
      const auto& v = j["stretch"][s][m];
      for (const char* k : {"l2", "linf", "l2_raw", "flipped"}) EXPECT_TRUE(v.contains(k)) << k;
      EXPECT_GE(v["l2"].get<double>(), 1.0 - 1e-9) << s << " " << m;
      EXPECT_GE(v["linf"].get<double>(), v["l2"].get<double>() - 1e-9) << s << " " << m;
    }
  }
  // Fig. 18 and Fig. 17: one value per bin, the histograms count every parametrized voxel.
  const auto& dp = j["delta_profile"];
  for (const char* k : {"input", "cylinder_natural", "cylinder_strata"})
    EXPECT_EQ(dp[k]["mean"].size(), 20u) << k;
  const auto& wh = j["w_histogram"];
  std::size_t a = 0, b = 0;
  for (const auto& c : wh["strata"]) a += c.get<std::size_t>();
  for (const auto& c : wh["harmonic"]) b += c.get<std::size_t>();
  EXPECT_GT(a, 1000u);
  EXPECT_EQ(a, b);
  // Fig. 13: one row per closure; every segment that stays open on the 32^3 phantom's voxels
  // (up to 0.85; 0.88 closes on them) is parametrized, its inner segment a layer of interest.
  ASSERT_EQ(j["torus_series"].size(), 5u);
  EXPECT_GT(j["torus_series"][0]["uv_coverage"].get<double>(), 0.5);
  for (std::size_t i = 0; i < 4; ++i) {
    const auto& row = j["torus_series"][i];
    ASSERT_FALSE(row.contains("error")) << row;
    EXPECT_GT(row["layer_w"].get<double>(), 0.0) << row;
    EXPECT_LT(row["layer_w"].get<double>(), 1.0) << row;
    EXPECT_GT(row["layer_uv_coverage"].get<double>(), 0.0) << row;
  }
  // Fig. 11: 5 skeleton settings on 2 phantoms, each skeleton inside its phantom; the paper's
  // settings give each phantom a tree with ends (at 10 % of the seeds the cylinder's shrinks
  // to a point: the setting the figure adds to show the share acting).
  ASSERT_EQ(j["skeleton_sweep"].size(), 10u);
  for (const auto& c : j["skeleton_sweep"]) {
    EXPECT_EQ(c["outside_voxels"].get<std::size_t>(), 0u);
    if (c["divergence_percent"].get<double>() >= 45) {
      EXPECT_GE(c["leaves"].get<std::size_t>(), 2u) << c;
    }
    EXPECT_TRUE(std::filesystem::exists(dir / "report" / c["image"].get<std::string>()));
  }
  // Fig. 15: each surface ray cast with the checkerboard, iso:2500 (the core) too, which was no
  // layer of interest of the parametrization: both of the checkerboard's colours show.
  for (const char* f : {"raycast_0.png", "raycast_1.png", "raycast_2.png"}) {
    const strata::render::Image img = strata::render::load_image(dir / "report" / f);
    int light = 0, blue = 0;
    for (std::size_t p = 0; p + 3 < img.rgba.size(); p += 4) {
      light += img.rgba[p] > 180 && img.rgba[p + 2] > 180 && img.rgba[p + 1] > 180;
      blue += img.rgba[p + 2] > img.rgba[p] + 60;
    }
    EXPECT_GT(light, 500) << f;
    EXPECT_GT(blue, 500) << f;
  }
  // How it was made, and Table 1 as CSV: one row per surface and method, the JSON's figures.
  EXPECT_FALSE(j["made_by"]["strata"].get<std::string>().empty());
  EXPECT_FALSE(j["made_by"]["cgal"].get<std::string>().empty());
  EXPECT_EQ(j["param_options"]["outer"], "iso:500");
  EXPECT_EQ(j["param_options"]["layers"][0], "iso:1500");
  std::istringstream csv(read_file(dir / "report" / "table1.csv"));
  std::string row;
  std::getline(csv, row);
  EXPECT_EQ(row.rfind("surface,method,l2_raw,l2,", 0), 0u) << row;
  std::size_t rows = 0, expected = 0;
  for (const auto& s : j["stretch"].items()) expected += s.value().size();
  while (std::getline(csv, row)) {
    ++rows;
    std::istringstream fields(row);
    std::string surface, method, l2_raw;
    std::getline(fields, surface, ',');
    std::getline(fields, method, ',');
    std::getline(fields, l2_raw, ',');
    ASSERT_TRUE(j["stretch"].contains(surface)) << row;
    const double want = j["stretch"][surface][method]["l2_raw"].get<double>();
    EXPECT_NEAR(std::stod(l2_raw), want, 1e-7 * std::max(1.0, want)) << row;
  }
  EXPECT_EQ(rows, expected);
  const std::string md = read_file(dir / "report" / "index.md");
  EXPECT_NE(md.find("Made by Strata"), std::string::npos);
  EXPECT_NE(md.find("raw L2 (Table 1's figure)"), std::string::npos);
  // The robust comparison counts flipped triangles as infinite stretch (Sander et al.).
  EXPECT_NE(md.find("median stretch, flipped triangles counted as infinite"), std::string::npos);
  EXPECT_NE(md.find("median, flips inf"), std::string::npos);
  for (const auto& s : j["stretch"].items())
    for (const auto& m : s.value().items()) {
      EXPECT_TRUE(m.value().contains("flipped_area_fraction")) << s.key() << " " << m.key();
      const auto& med = m.value()["l2_median_flips_infinite"];
      EXPECT_TRUE(med.is_null() ||
                  med.get<double>() >= m.value()["l2_median"].get<double>() - 1e-12)
          << s.key() << " " << m.key();
    }
  // The onion's skeleton is a point: the harmonic histogram's pile-up is explained.
  EXPECT_NE(md.find("a point (a ball's)"), std::string::npos);
  EXPECT_NE(md.find("| Floater (MVC) |"), std::string::npos);
  EXPECT_NE(md.find("## Fig. 11"), std::string::npos);
  EXPECT_NE(md.find("## Fig. 15"), std::string::npos);
  EXPECT_NE(read_file(dir / "report" / "index.html").find("<table>"), std::string::npos);
  // A second run into the same folder (named with a trailing slash) replaces the report; the
  // table is the same.
  const auto r2 = run_cli(args + q(dir / "report") + "/");
  ASSERT_EQ(r2.exit_code, 0) << r2.err;
  const auto j2 = nlohmann::json::parse(read_file(dir / "report" / "report.json"));
  EXPECT_EQ(j["stretch"], j2["stretch"]);
  EXPECT_EQ(r.out, r2.out);
}

TEST(CliEval, BadInputIsOneLineAndExitTwo) {
  ScratchDir dir;
  make_onion(dir);
  const std::string base = "eval " + q(dir / "onion.nrrd") + " " + q(dir / "onion.uvw.nrrd");
  auto r = run_cli(base + " --iso 5x0 -o " + q(dir / "r1"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(line_count(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("--iso 5x0"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "r1"));
  // A parametrization of another grid.
  ASSERT_EQ(run_cli("phantom onion --size 24 -o " + q(dir / "small.nrrd")).exit_code, 0);
  r = run_cli("eval " + q(dir / "small.nrrd") + " " + q(dir / "onion.uvw.nrrd") + " --iso 500 -o " +
              q(dir / "r2"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(line_count(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("onion.uvw.nrrd"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "r2"));
  // Another object's parametrization on the same grid: the onion's outer shell lies mostly
  // outside the cylinder that was parametrized, and its figures on the fragments left would
  // compare nothing.
  ASSERT_EQ(run_cli("phantom cylinder --size 32 -o " + q(dir / "cyl.nrrd")).exit_code, 0);
  r = run_cli("parametrize " + q(dir / "cyl.nrrd") + " --outer iso:500 -o " +
              q(dir / "cyl.uvw.nrrd"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  r = run_cli("eval " + q(dir / "onion.nrrd") + " " + q(dir / "cyl.uvw.nrrd") +
              " --iso 500 --phantom-size 0 -o " + q(dir / "r6"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(line_count(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("cyl.uvw.nrrd: iso:500: gives no (u, v, w) on"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("not the parametrization of the object"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "r6"));
  // Not a parametrization volume.
  r = run_cli(base.substr(0, base.rfind(' ')) + " " + q(dir / "onion.nrrd") + " --iso 500 -o " +
              q(dir / "r3"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(line_count(r.err), 1u) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "r3"));
  // A value the scan never reaches, and one surface twice: no report of empty rows.
  for (const char* isos : {" --iso 5000", " --iso 500 --iso iso:500"}) {
    r = run_cli(base + isos + " -o " + q(dir / "r4"));
    EXPECT_EQ(r.exit_code, 2) << isos;
    EXPECT_EQ(line_count(r.err), 1u) << r.err;
    EXPECT_NE(
        r.err.find(std::string(isos).find("5000") != std::string::npos ? "values run from 0 to 3000"
                                                                       : "given twice"),
        std::string::npos)
        << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "r4"));
  }
  // A report folder is made, not the folders above it (a mistyped path).
  r = run_cli(base + " --iso 500 -o " + q(dir / "no" / "such" / "r5"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("does not exist"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "no"));
  // The current folder is never a report folder.
  r = run_cli(base + " --iso 500 --no-baselines --phantom-size 0 -o .");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(line_count(r.err), 1u) << r.err;
  // An output folder that holds something else is not replaced.
  std::filesystem::create_directories(dir / "other");
  strata::test::write_file(dir / "other" / "keep.txt", "x");
  r = run_cli(base + " --iso 500 --no-baselines --phantom-size 0 -o " + q(dir / "other"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(std::filesystem::exists(dir / "other" / "keep.txt"));
}

namespace {

/// `uvw` as another tool might write it: a raw 3-component float NRRD, u v w, NaN outside (or
/// `outside` instead of NaN).
void write_three_components(const std::filesystem::path& p, const strata::render::UvwVolume& uvw,
                            float outside = std::nanf("")) {
  const auto& d = uvw.geom.dims;
  std::string text = "NRRD0004\ntype: float\ndimension: 4\nsizes: 3 " + std::to_string(d[0]) + " " +
                     std::to_string(d[1]) + " " + std::to_string(d[2]) +
                     "\nspace: 3D-right-handed\nspace directions: none (1,0,0) (0,1,0) (0,0,1)\n"
                     "space origin: (0,0,0)\nencoding: raw\nendian: little\n\n";
  for (const auto& t : uvw.data)
    for (int c = 0; c < 3; ++c) {
      const float v = t[3] > 0.5f ? t[std::size_t(c)] : outside;
      text.append(reinterpret_cast<const char*>(&v), sizeof v);
    }
  strata::test::write_file(p, text);
}

}  // namespace

TEST(CliEval, AnotherToolsThreeComponentParametrizationGivesTheSameTable) {
  // The sphere's natural <u,v,w> written by Strata (4 components) and as u v w with NaN outside:
  // the same voxels are parametrized, so the table is the same, figure for figure.
  ScratchDir dir;
  ASSERT_EQ(run_cli("phantom sphere --size 32 -o " + q(dir / "s.nrrd")).exit_code, 0);
  const auto uvw = strata::render::analytic_uvw(strata::PhantomKind::sphere, {.size = 32});
  strata::render::write_uvw(dir / "own.uvw.nrrd", uvw);
  write_three_components(dir / "other.nrrd", uvw);
  const std::string opts = " --iso 500 --no-baselines --no-harmonic --phantom-size 0 -o ";
  auto a =
      run_cli("eval " + q(dir / "s.nrrd") + " " + q(dir / "own.uvw.nrrd") + opts + q(dir / "a"));
  ASSERT_EQ(a.exit_code, 0) << a.err;
  auto b = run_cli("eval " + q(dir / "s.nrrd") + " " + q(dir / "other.nrrd") + opts + q(dir / "b"));
  ASSERT_EQ(b.exit_code, 0) << b.err;
  const auto ja = nlohmann::json::parse(read_file(dir / "a" / "report.json"));
  const auto jb = nlohmann::json::parse(read_file(dir / "b" / "report.json"));
  EXPECT_EQ(ja["stretch"], jb["stretch"]);
  EXPECT_EQ(ja["w_histogram"]["strata"], jb["w_histogram"]["strata"]);
  EXPECT_GT(ja["stretch"]["iso:500"]["strata"]["triangles"].get<std::size_t>(), 1000u);
  // Without NaN outside nothing says where the object ends; values outside [0, 1] are no uv.
  write_three_components(dir / "full.nrrd", uvw, 0.0f);
  auto c = run_cli("eval " + q(dir / "s.nrrd") + " " + q(dir / "full.nrrd") + opts + q(dir / "c"));
  EXPECT_EQ(c.exit_code, 2);
  EXPECT_EQ(line_count(c.err), 1u) << c.err;
  EXPECT_NE(c.err.find("mark the voxels outside the object with NaN"), std::string::npos) << c.err;
  auto scaled = uvw;
  for (auto& t : scaled.data) t[0] *= 360;  // degrees, not [0, 1]
  write_three_components(dir / "deg.nrrd", scaled);
  auto e = run_cli("eval " + q(dir / "s.nrrd") + " " + q(dir / "deg.nrrd") + opts + q(dir / "e"));
  EXPECT_EQ(e.exit_code, 2);
  EXPECT_NE(e.err.find("u, v and w must lie in [0, 1]"), std::string::npos) << e.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "c"));
  EXPECT_FALSE(std::filesystem::exists(dir / "e"));
}
