// The strata tool end to end: info, phantom, classify, --help, exit codes, one-line errors, and
// no output left behind on failure.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>
#include <regex>
#include <sstream>

#include "strata/util/progress.h"
#include "strata/volume/io.h"
#include "support/support.h"

using namespace strata;
using strata::test::run_cli;
using strata::test::ScratchDir;

namespace {

void expect_one_line_error(const strata::test::CliResult& r, const std::string& needle) {
  EXPECT_EQ(r.exit_code, 2) << r.err;
  ASSERT_FALSE(r.err.empty());
  EXPECT_EQ(r.err.find('\n'), r.err.size() - 1) << "more than one line: " << r.err;
  EXPECT_NE(r.err.find(needle), std::string::npos) << "expected \"" << needle << "\" in " << r.err;
}

std::string q(const std::filesystem::path& p) { return strata::test::quoted(p); }

}  // namespace

TEST(Cli, InfoJsonOnSharedScans) {
  STRATA_REQUIRE_SHARED_DATA();
  const auto d = strata::test::shared_data();
  {
    const auto r = run_cli("info --json " + q(d / "cranium-ct/cranium.nhdr"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["dims"], nlohmann::json({256, 256, 108}));
    EXPECT_EQ(j["type"], "int16");
    EXPECT_EQ(j["min"], -1024);
    EXPECT_EQ(j["max"], 2986);
    EXPECT_NEAR(j["spacing"][2].get<double>(), 1.5, 1e-9);
    EXPECT_LE(j["quantiles"]["p1"].get<double>(), j["quantiles"]["p50"].get<double>());
    EXPECT_LE(j["quantiles"]["p50"].get<double>(), j["quantiles"]["p99"].get<double>());
    std::size_t total = 0;
    for (auto c : j["histogram"]["counts"]) total += c.get<std::size_t>();
    EXPECT_EQ(total, 256u * 256u * 108u);
  }
  {
    const auto r = run_cli("info --json " + q(d / "tooth-ct/tooth.nhdr"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["dims"], nlohmann::json({103, 94, 161}));
    EXPECT_EQ(j["type"], "uint16");
    EXPECT_EQ(j["max"], 1300);
  }
  {
    const auto r = run_cli("info --json " + q(d / "brain-skull-labels/BrainSkull.nrrd"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const auto j = nlohmann::json::parse(r.out);
    EXPECT_EQ(j["type"], "uint8");
    EXPECT_NEAR(j["origin"][2].get<double>(), 403.624, 1e-9);
    EXPECT_EQ(j["orientation"], "LPS");  // its header's space is left-posterior-superior
  }
  {
    // The text: where the patient is (the cranium's raw header says nothing) and the
    // histogram's bins, 16 of (2986 + 1024) / 16 = 250.625 from -1024.
    const auto r = run_cli("info " + q(d / "cranium-ct/cranium.nhdr"));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    EXPECT_NE(r.out.find("patient   not in the file"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("histogram 16 bins of 250.625 from -1024: "), std::string::npos) << r.out;
    EXPECT_TRUE(run_cli("info --json " + q(d / "cranium-ct/cranium.nhdr"))
                    .out.find("\"orientation\": null") != std::string::npos);
  }
}

TEST(Cli, HelpForEverySubcommand) {
  for (const char* sub : {"info", "phantom", "classify", "skeleton", "cut"}) {
    SCOPED_TRACE(sub);
    const auto r = run_cli(std::string(sub) + " --help");
    EXPECT_EQ(r.exit_code, 0);
    EXPECT_NE(r.out.find(sub), std::string::npos);
  }
  EXPECT_NE(run_cli("classify --help").out.find("--fill-cavities"), std::string::npos);
  EXPECT_EQ(run_cli("").exit_code, 2);
  EXPECT_EQ(run_cli("frobnicate").exit_code, 2);
  EXPECT_EQ(run_cli("phantom sphere -o x.nrrd --size 3").exit_code, 2);
}

TEST(Cli, ATypoIsNamedWithTheNameMeant) {
  // CLI11 reports what the typo caused (a required option missing, no subcommand); the message
  // names the typo instead, and the name meant.
  expect_one_line_error(run_cli("paramterize x.nrrd"),
                        "unknown command paramterize; did you mean parametrize?");
  expect_one_line_error(run_cli("classify x.nrrd --outter iso:1 -o y.nrrd"),
                        "unknown option --outter; did you mean --outer?");
  // A message that names the typo keeps CLI11's words and gets the hint.
  const auto r = run_cli("classify x.nrrd --outer iso:1 --largets -o y.nrrd");
  expect_one_line_error(r, "--largets");
  expect_one_line_error(r, "; did you mean --largest?");
  // Another error than the typo's effect keeps its words, and the typo is named beside it.
  const auto both = run_cli("phantom sphere -o x.nrrd --size 3 --nosie 1");
  expect_one_line_error(both, "--size");
  expect_one_line_error(both, "unknown option --nosie; did you mean --noise?");
  // Nothing close: the typo named, no guess.
  const auto far = run_cli("classify x.nrrd --zzzzzzzz -o y.nrrd");
  expect_one_line_error(far, "unknown option --zzzzzzzz");
  EXPECT_EQ(far.err.find("did you mean"), std::string::npos) << far.err;
}

TEST(Cli, BadInputIsOneLineExit2AndLeavesNoOutput) {
  ScratchDir dir;
  strata::test::write_file(dir / "trunc.nrrd",
                           "NRRD0004\ntype: short\ndimension: 3\n"
                           "sizes: 8 8 8\nendian: little\nencoding: raw\n\nxx");
  strata::test::write_file(dir / "empty.nii", "");
  const auto out = dir / "mask.nrrd";
  expect_one_line_error(run_cli("info " + q(dir / "trunc.nrrd")), "trunc.nrrd");
  expect_one_line_error(
      run_cli("classify " + q(dir / "trunc.nrrd") + " --outer iso:1 -o " + q(out)), "truncated");
  expect_one_line_error(run_cli("info " + q(dir / "empty.nii")), "empty");
  expect_one_line_error(run_cli("info " + q(dir.path())), "directory");
  expect_one_line_error(run_cli("phantom pyramid -o " + q(out)), "unknown kind");
  EXPECT_FALSE(std::filesystem::exists(out));
  // Only the inputs are left: no temporaries, no partial output.
  std::size_t files = 0;
  for ([[maybe_unused]] const auto& e : std::filesystem::directory_iterator(dir.path())) ++files;
  EXPECT_EQ(files, 2u);
}

TEST(Cli, PhantomClassifyInfoChain) {
  ScratchDir dir;
  const auto vol = dir / "sphere.nrrd", mask = dir / "mask.nrrd";
  auto r = run_cli("phantom sphere --size 40 -o " + q(vol));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << "no progress bar when stderr is not a terminal: " << r.err;
  const auto facts = nlohmann::json::parse(strata::test::read_file(dir / "sphere.facts.json"));
  const double radius = facts["layers"][0]["radius"].get<double>();
  r = run_cli("classify " + q(vol) + " --outer iso:500 --json -o " + q(mask));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j["components"], 1);
  EXPECT_EQ(j["handles"], 0);
  const double analytic = 4.0 / 3.0 * M_PI * radius * radius * radius;
  EXPECT_NEAR(j["voxels"].get<double>(), analytic, 0.03 * analytic);
  const Volume m = read_volume(mask);
  EXPECT_EQ(m.type(), VoxelType::u8);
  EXPECT_EQ(m.geom().dims, (Index3{40, 40, 40}));
  r = run_cli("info --json " + q(mask));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(nlohmann::json::parse(r.out)["nonzero"], j["voxels"]);
}

TEST(Cli, PhantomIsDeterministic) {
  ScratchDir dir;
  for (const char* name : {"a.nrrd", "b.nrrd"})
    ASSERT_EQ(run_cli("phantom hand --size 32 --noise 30 --seed 9 -o " + q(dir / name)).exit_code,
              0);
  ASSERT_EQ(
      run_cli("phantom hand --size 32 --noise 30 --seed 10 -o " + q(dir / "c.nrrd")).exit_code, 0);
  const Volume a = read_volume(dir / "a.nrrd"), b = read_volume(dir / "b.nrrd"),
               c = read_volume(dir / "c.nrrd");
  EXPECT_EQ(std::get<Grid<float>>(a.grid).data, std::get<Grid<float>>(b.grid).data);
  EXPECT_NE(std::get<Grid<float>>(a.grid).data, std::get<Grid<float>>(c.grid).data);
}

TEST(Cli, ClassifyRejectsTorusAndSuggestsAFix) {
  ScratchDir dir;
  const auto vol = dir / "torus.nrrd";
  ASSERT_EQ(run_cli("phantom torus --closure 1 --size 48 -o " + q(vol)).exit_code, 0);
  const auto r = run_cli("classify " + q(vol) + " --outer iso:500 -o " + q(dir / "m.nrrd"));
  expect_one_line_error(r, "genus 1");
  EXPECT_NE(r.err.find("--close"), std::string::npos);
  // classify can write the object as it is, to look at it: its error says how.
  EXPECT_NE(r.err.find("--any-topology"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "m.nrrd"));
  // parametrize has no such option, and its error does not offer it.
  const auto p = run_cli("parametrize " + q(vol) + " --outer iso:500 -o " + q(dir / "t.uvw.nrrd"));
  expect_one_line_error(p, "genus 1");
  EXPECT_EQ(p.err.find("--any-topology"), std::string::npos) << p.err;
  // The --close it names is the smallest that seals the hole: one less does not.
  const std::regex named(
      R"(--close (\d+) seals it \(the smallest closing that does, tried from 0)");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.err, m, named)) << r.err;
  const int close = std::stoi(m[1].str());
  EXPECT_GT(close, 2);
  const auto sealed = run_cli("classify " + q(vol) + " --outer iso:500 --close " +
                              std::to_string(close) + " -o " + q(dir / "m.nrrd"));
  EXPECT_EQ(sealed.exit_code, 0) << sealed.err;
  EXPECT_NE(sealed.out.find("genus 0"), std::string::npos) << sealed.out;
  const auto less = run_cli("classify " + q(vol) + " --outer iso:500 --close " +
                            std::to_string(close - 1) + " -o " + q(dir / "l.nrrd"));
  expect_one_line_error(less, "genus 1");
  EXPECT_NE(less.err.find("--close " + std::to_string(close) + " seals it"), std::string::npos)
      << less.err;
  // An open torus segment is genus 0 and passes.
  ASSERT_EQ(run_cli("phantom torus --closure 0.75 --size 48 -o " + q(vol)).exit_code, 0);
  EXPECT_EQ(run_cli("classify " + q(vol) + " --outer iso:500 -o " + q(dir / "m.nrrd")).exit_code,
            0);
}

TEST(Cli, ClassifyReportsComponentsAndLargestKeepsOne) {
  ScratchDir dir;
  Geometry g;
  g.dims = {30, 20, 20};
  Grid<std::int16_t> two(g, 0);
  for (int k = 0; k < 20; ++k)
    for (int j = 0; j < 20; ++j)
      for (int i = 0; i < 30; ++i) {
        const double a = std::hypot(i - 7.0, j - 10.0, k - 10.0),
                     b = std::hypot(i - 21.0, j - 10.0, k - 10.0);
        if (a < 5 || b < 4) two(i, j, k) = 100;
      }
  write_volume(dir / "two.mha", two);
  const auto r =
      run_cli("classify " + q(dir / "two.mha") + " --outer label:100 -o " + q(dir / "m.nrrd"));
  expect_one_line_error(r, "2 components");
  EXPECT_NE(r.err.find("--largest"), std::string::npos);
  const auto ok = run_cli("classify " + q(dir / "two.mha") +
                          " --outer label:100 --largest --json -o " + q(dir / "m.nrrd"));
  ASSERT_EQ(ok.exit_code, 0) << ok.err;
  EXPECT_EQ(nlohmann::json::parse(ok.out)["components"], 1);
  // mask:FILE uses another file's nonzero voxels on the same grid.
  const auto viamask =
      run_cli("classify " + q(dir / "two.mha") + " --outer mask:" + q(dir / "m.nrrd") +
              " --json -o " + q(dir / "m2.nrrd"));
  ASSERT_EQ(viamask.exit_code, 0) << viamask.err;
  EXPECT_EQ(nlohmann::json::parse(viamask.out)["voxels"], nlohmann::json::parse(ok.out)["voxels"]);
}

TEST(Cli, SkeletonWritesPolydataAndJson) {
  ScratchDir dir;
  const auto vol = dir / "hand.nrrd", vtp = dir / "hand.vtp";
  ASSERT_EQ(run_cli("phantom hand --size 48 -o " + q(vol)).exit_code, 0);
  const auto r = run_cli("skeleton " + q(vol) + " --outer iso:500 --json -o " + q(vtp));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key : {"nodes", "leaves", "forks", "segments", "is_tree", "seconds"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_TRUE(j["is_tree"].get<bool>());
  EXPECT_EQ(j["nodes"].get<int>(), j["segments"].get<int>() + 1);
  EXPECT_EQ(j["leaves"], 6);
  const std::string text = strata::test::read_file(vtp);
  EXPECT_NE(text.find("<VTKFile type=\"PolyData\""), std::string::npos);
  EXPECT_NE(text.find("NumberOfLines=\"" + std::to_string(j["segments"].get<int>()) + "\""),
            std::string::npos);
  // Too little memory for the field, and an order out of range: exit 2, nothing written.
  const auto out = dir / "none.vtp";
  expect_one_line_error(
      run_cli("skeleton " + q(vol) + " --outer iso:500 --max-memory 0.5 -o " + q(out)), "memory");
  EXPECT_EQ(run_cli("skeleton " + q(vol) + " --outer iso:500 --order 11 -o " + q(out)).exit_code,
            2);
  EXPECT_FALSE(std::filesystem::exists(out));
  // Polydata is named .vtp, which is what ParaView goes by.
  const auto txt = dir / "s.txt";
  expect_one_line_error(run_cli("skeleton " + q(vol) + " --outer iso:500 -o " + q(txt)),
                        "name the output NAME.vtp");
  EXPECT_FALSE(std::filesystem::exists(txt));
}

TEST(Cli, CutWritesSeamTreeCutGeometryAndSummary) {
  ScratchDir dir;
  const auto vol = dir / "hand.nrrd", out = dir / "cut";
  ASSERT_EQ(run_cli("phantom hand --size 48 -o " + q(vol)).exit_code, 0);
  const auto r = run_cli("cut " + q(vol) + " --outer iso:500 --json -o " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  for (const char* key :
       {"seam_nodes", "seam_length", "triangles", "springs_total", "springs_cut", "isomorphic"})
    EXPECT_TRUE(j.contains(key)) << key;
  EXPECT_TRUE(j["isomorphic"].get<bool>());
  EXPECT_EQ(j["seam_nodes"], j["skeleton"]["nodes"]);
  EXPECT_GT(j["springs_cut"].get<int>(), 0);
  EXPECT_EQ(nlohmann::json::parse(strata::test::read_file(out / "cut.json")), j);
  const std::string ply = strata::test::read_file(out / "cut_geometry.ply");
  EXPECT_EQ(ply.rfind("ply\n", 0), 0u);
  EXPECT_NE(ply.find("element face " + std::to_string(j["triangles"].get<int>())),
            std::string::npos);
  EXPECT_NE(strata::test::read_file(out / "seam_tree.vtp").find("PolyData"), std::string::npos);
  // An output path that is a file is refused.
  strata::test::write_file(dir / "file", "x");
  expect_one_line_error(run_cli("cut " + q(vol) + " --outer iso:500 -o " + q(dir / "file")),
                        "not a directory");
}

/// The mean point of a VTK polydata file's <Points> (ascii), world coordinates.
std::array<double, 3> mean_point(const std::string& vtp) {
  const auto at = vtp.find("<Points>");
  const auto start = vtp.find('>', vtp.find("<DataArray", at)) + 1;
  std::istringstream in(vtp.substr(start, vtp.find("</DataArray>", start) - start));
  std::array<double, 3> m{0, 0, 0};
  std::size_t n = 0;
  for (double x, y, z; in >> x >> y >> z; ++n) m = {m[0] + x, m[1] + y, m[2] + z};
  for (auto& c : m) c /= double(std::max<std::size_t>(n, 1));
  return m;
}

// --seam-side takes the patient's letters; the phantom has no patient axes, so its stored axes
// stand for LPS: L puts the sphere's seam at +x, R at -x, P at +y.  A bad letter is refused.
TEST(Cli, SeamSideMovesTheSeamToThatSide) {
  ScratchDir dir;
  const auto vol = dir / "sphere.nrrd";
  ASSERT_EQ(run_cli("phantom sphere --size 40 -o " + q(vol)).exit_code, 0);
  std::map<std::string, std::array<double, 3>> mean;
  for (const char* side : {"L", "R", "p"}) {
    const auto out = dir / (std::string("cut_") + side);
    const auto r =
        run_cli("cut " + q(vol) + " --outer iso:500 --seam-side " + side + " -o " + q(out));
    ASSERT_EQ(r.exit_code, 0) << r.err;
    mean[side] = mean_point(strata::test::read_file(out / "seam_tree.vtp"));
  }
  const double centre = 20;  // the sphere's centre, world = index here
  EXPECT_GT(mean["L"][0], centre + 4);
  EXPECT_LT(mean["R"][0], centre - 4);
  EXPECT_GT(mean["p"][1], centre + 4);
  const auto bad =
      run_cli("cut " + q(vol) + " --outer iso:500 --seam-side Q -o " + q(dir / "cut_q"));
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("--seam-side"), std::string::npos) << bad.err;
}

TEST(Progress, FormatShowsStagePercentAndEta) {
  const std::string s = format_progress("relax", 0.25, 10.0, 20);
  EXPECT_NE(s.find("relax"), std::string::npos);
  EXPECT_NE(s.find(" 25%"), std::string::npos);
  EXPECT_NE(s.find("ETA 0:30"), std::string::npos);  // 10 s for a quarter: 30 s left
  EXPECT_NE(s.find("[#####               ]"), std::string::npos);
  EXPECT_NE(format_progress("x", 1.0, 5.0).find("100%"), std::string::npos);
  EXPECT_EQ(format_progress("x", 1.0, 5.0).find("ETA"), std::string::npos);
}
