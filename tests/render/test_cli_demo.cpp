// strata demo end to end, on small phantoms: the gallery's index.md and index.html reference
// every PNG, each PNG exists and shows something (not constant, not only background), the report
// has the quality figures; bad arguments exit 2 with one line naming the file and leave no index.
// Here rather than in tests/cli: it renders, and under ASan the renderer (llvmpipe's JIT) needs
// the render module's fast unwinder (tests/CMakeLists.txt).
#include <gtest/gtest.h>

#include <filesystem>
#include <regex>
#include <set>
#include <string>

#include "strata/render/image.h"
#include "support/support.h"

using strata::test::read_file;
using strata::test::run_cli;
using strata::test::ScratchDir;

namespace {

std::string q(const std::filesystem::path& p) { return strata::test::quoted(p); }

/// The image files `text` references through `pattern`'s first group.
std::set<std::string> references(const std::string& text, const std::regex& pattern) {
  std::set<std::string> out;
  for (auto it = std::sregex_iterator(text.begin(), text.end(), pattern);
       it != std::sregex_iterator(); ++it)
    out.insert((*it)[1].str());
  return out;
}

}  // namespace

TEST(CliDemo, GalleryReferencesNonBlankImages) {
  ScratchDir dir;
  const auto out = dir / "gallery";
  const auto r = run_cli("demo --size 48 --image 64 -o " + q(out));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string md = read_file(out / "index.md");
  const std::string html = read_file(out / "index.html");
  const auto md_refs = references(md, std::regex(R"(\]\(([^)]+\.png)\))"));
  const auto html_refs = references(html, std::regex(R"re(<img src="([^"]+\.png)")re"));
  EXPECT_EQ(md_refs, html_refs);
  // Figs. 12 (hand, onion), 7 (two filters), 2 b-g (six effects and the baked displacement), 1.
  EXPECT_GE(md_refs.size(), 12u);
  for (const char* fig : {"Fig. 12", "Fig. 7a", "Fig. 7b", "Fig. 2b", "Fig. 2d, baked", "Fig. 2g",
                          "Fig. 1", "Fig. 9c"})
    EXPECT_NE(md.find(fig), std::string::npos) << fig;
  for (const char* k : {"flipped fraction", "relative residual", "w = "})
    EXPECT_NE(md.find(k), std::string::npos) << k;
  for (const auto& f : md_refs) {
    const auto img = strata::render::load_image(out / f);
    ASSERT_EQ(img.width, 64) << f;
    ASSERT_EQ(img.height, 64) << f;
    // The background is white; an image shows the object when enough pixels differ from it, and
    // it is not one flat colour.
    std::size_t differ = 0;
    std::set<std::uint32_t> colours;
    for (int y = 0; y < img.height; ++y)
      for (int x = 0; x < img.width; ++x) {
        const auto* p = img.at(x, y);
        if (p[0] < 240 || p[1] < 240 || p[2] < 240) ++differ;
        colours.insert(std::uint32_t(p[0]) << 16 | std::uint32_t(p[1]) << 8 | p[2]);
      }
    EXPECT_GT(differ, std::size_t(img.width * img.height / 20)) << f;
    EXPECT_GT(colours.size(), 8u) << f;
  }
  // Fig. 7's two panels are the same view with two filters: they must not be the same picture.
  const auto a = strata::render::load_image(out / "cylinder-seam-aware.png");
  const auto b = strata::render::load_image(out / "cylinder-trilinear.png");
  ASSERT_EQ(a.rgba.size(), b.rgba.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < a.rgba.size(); ++i) differ += a.rgba[i] != b.rgba[i];
  EXPECT_GT(differ, 0u);
}

TEST(CliDemo, MissingScanExits2AndLeavesNoIndex) {
  ScratchDir dir;
  const auto missing = dir / "no-such-scan.nhdr";
  const auto r = run_cli("demo --size 48 --image 64 -o " + q(dir / "g") + " --scan " + q(missing) +
                         " --outer iso:100");
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(strata::test::line_count(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find(missing.string()), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "g" / "index.md"));
  EXPECT_FALSE(std::filesystem::exists(dir / "g" / "index.html"));
}

TEST(CliDemo, ScanNeedsOuter) {
  ScratchDir dir;
  const auto r = run_cli("demo -o " + q(dir / "g") + " --scan " + q(dir / "x.nrrd"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_EQ(strata::test::line_count(r.err), 1u) << r.err;
  EXPECT_NE(r.err.find("--outer"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "g" / "index.md"));
  const auto r2 = run_cli("demo -o " + q(dir / "g") + " --downsample 2");
  EXPECT_EQ(r2.exit_code, 2);
  EXPECT_EQ(strata::test::line_count(r2.err), 1u) << r2.err;
  EXPECT_NE(r2.err.find("--downsample"), std::string::npos) << r2.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "g" / "index.md"));
}

TEST(CliDemo, ACraniumParametrizedCoarserIsRenderedAtFullResolution) {
  // The README's --scan run with --downsample 2, end to end on the real scan: the head
  // parametrized on 128 x 128 x 54, the panels rendered from the 256 x 256 x 108 masks with that
  // uvw.  Fig. 12's uvw-as-rgb panel shows a parametrization over the head (many colours); that
  // the lookup reads the right voxels is test_renderer.cpp's (against the CPU oracle).
  STRATA_REQUIRE_SHARED_DATA();
  ScratchDir dir;
  const auto out = dir / "g";
  const auto r = run_cli(
      "demo --size 40 --image 64 -o " + q(out) + " --scan " +
      q(strata::test::shared_data() / "cranium-ct/cranium.nhdr") +
      " --outer iso:-142 --largest --fill-cavities --close 6 --skeleton-open 3 --layer iso:226 "
      "--layer-close 3 --downsample 2");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const std::string md = read_file(out / "index.md");
  EXPECT_NE(md.find("cranium.nhdr"), std::string::npos);
  const auto img = strata::render::load_image(out / "scan-uvw.png");
  std::set<std::uint32_t> colours;
  std::size_t object = 0;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const auto* p = img.at(x, y);
      if (p[0] > 240 && p[1] > 240 && p[2] > 240) continue;
      ++object;
      colours.insert(std::uint32_t(p[0] / 8) << 10 | std::uint32_t(p[1] / 8) << 5 | p[2] / 8u);
    }
  EXPECT_GT(object, std::size_t(img.width * img.height / 8));
  EXPECT_GT(colours.size(), 150u) << "uvw as rgb shows too few colours";
}
