// strata view under Xvfb (GLFW 3.3 has no headless platform): the viewer starts, renders frames,
// takes a scripted cutaway stroke and label, saves, writes a screenshot that is not blank, and
// exits cleanly; the saved scene renders with the paint, and its strokes can be undone after
// reopening it.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>

#include "strata/render/image.h"
#include "strata/render/scene.h"
#include "support/support.h"

namespace strata::render {
namespace {

bool have_xvfb() { return std::system("command -v xvfb-run > /dev/null 2>&1") == 0; }

/// Skips without Xvfb, except under CI=true, where scripts/setup has installed it.
#define REQUIRE_XVFB()                                                        \
  do {                                                                        \
    if (!have_xvfb()) {                                                       \
      if (std::getenv("CI") && std::string(std::getenv("CI")) == "true")      \
        FAIL() << "xvfb-run missing (scripts/setup installs xvfb and xauth)"; \
      GTEST_SKIP() << "xvfb-run missing";                                     \
    }                                                                         \
  } while (0)

/// A 64x64 scene of the onion phantom (32^3, analytic uvw), its outer shell textured.
std::string onion_scene(const std::string& texture) {
  return R"({
    "volume": {"phantom": "onion", "size": 32}, "uvw": {"analytic": "onion"}, "size": [64, 64],
    "transfer_function": [{"value": 400, "rgba": [1, 0.9, 0.8, 0]}, {"value": 600, "rgba": [1, 0.9, 0.8, 1]}],
    "texture_layers": [{"range": [400, 1e9], "texture": ")" +
         texture + R"(", "scale": [4, 2]}]})";
}

/// Runs `strata view ARGS` in `dir` under Xvfb, stdout to LOG.txt and stderr to LOG.err; the
/// exit status.
int run_view(const test::ScratchDir& dir, const std::string& args, const std::string& log) {
  const std::string cmd = "cd " + test::quoted(dir.path()) +
                          " && xvfb-run -a -s '-screen 0 1280x1024x24 -noreset' " STRATA_CLI
                          " view " +
                          args + " > " + log + ".txt 2> " + log + ".err";
  return std::system(cmd.c_str());
}

/// `strata view SCENE --script SCRIPT --window-size 320x240 --save-as SAVE_AS` (run_view).
int view_session(const test::ScratchDir& dir, const std::string& scene, const std::string& script,
                 const std::string& save_as, const std::string& log) {
  return run_view(
      dir, scene + " --script " + script + " --window-size 320x240 --save-as " + save_as, log);
}

TEST(Viewer, ScriptedSessionUnderXvfb) {
  REQUIRE_XVFB();
  test::ScratchDir dir;
  test::write_file(dir / "scene.json", onion_scene("brick"));
  // Window 320x240 at render scale 0.5: the rendered image is 160x120, the sphere in its middle.
  test::write_file(dir / "script.txt",
                   "frames 2\n"
                   "pick 80 60\npick 2 2\npick 500 60\n"
                   "tool cutaway\nradius 8\nstroke 60 60 100 62\nframes 1\n"
                   "tool label\ncolor 0 0 1 1\nlabel 80 40 Hi\nframes 1\n"
                   "orbit 15 0\nframes 2\n"
                   "save\nscreenshot " +
                       (dir / "shot.png").string() + "\nframes 1\nquit\n");
  ASSERT_EQ(view_session(dir, "scene.json", "script.txt", "saved.json", "out"), 0)
      << test::read_file(dir / "out.err");
  // pick: the sphere's middle is its outer surface (w about 1, texture layer 0), the corner is
  // background.
  const std::string out = test::read_file(dir / "out.txt");
  const auto at = out.find("view: pick 80 60: u ");
  ASSERT_NE(at, std::string::npos) << out;
  const auto wpos = out.find(", w ", at);
  ASSERT_NE(wpos, std::string::npos) << out;
  EXPECT_GT(std::stod(out.substr(wpos + 4)), 0.9) << out;
  EXPECT_NE(out.find("texture layer 0", at), std::string::npos) << out;
  EXPECT_NE(out.find("view: pick 2 2: no parametrized surface"), std::string::npos) << out;
  // A point off the image is said to be off the image.
  EXPECT_NE(test::read_file(dir / "out.err")
                .find("script.txt: line 4: 500 60 lies outside the rendered image (160x120)"),
            std::string::npos)
      << test::read_file(dir / "out.err");
  // The script's coordinates are said to be the rendered image's pixels, with its size.
  EXPECT_NE(out.find("view: script.txt: coordinates are pixels of the rendered image, 160x120\n"),
            std::string::npos)
      << out;
  // Not blank: the panel, the background and the rendered sphere give many distinct colours.
  const Image shot = load_image(dir / "shot.png");
  EXPECT_EQ(shot.width, 320);
  std::set<std::uint32_t> colours;
  for (std::size_t i = 0; i < shot.rgba.size(); i += 4)
    colours.insert(std::uint32_t(shot.rgba[i]) << 16 | std::uint32_t(shot.rgba[i + 1]) << 8 |
                   shot.rgba[i + 2]);
  EXPECT_GT(colours.size(), 200u);
  // Saved: the two operations with the view each was painted in (the window's 160x120), the
  // scene's size kept; strata render bakes them into the overlay the viewer showed.
  const Scene saved = load_scene(dir / "saved.json");
  ASSERT_EQ(saved.paint.size(), 2u);
  EXPECT_TRUE(saved.paint_images.empty());
  for (const PaintOp& op : saved.paint) {
    ASSERT_TRUE(op.view.has_value());
    EXPECT_EQ(op.view->width, 160);
    EXPECT_EQ(op.view->height, 120);
  }
  EXPECT_EQ(saved.settings.width, 64);
  const std::string bake = "cd " + test::quoted(dir.path()) +
                           " && " STRATA_CLI
                           " render saved.json -o saved.png --save-scene baked.json > bake.txt"
                           " 2>&1";
  ASSERT_EQ(std::system(bake.c_str()), 0) << test::read_file(dir / "bake.txt");
  const SceneData d = load_scene_data(load_scene(dir / "baked.json"));
  ASSERT_FALSE(d.paint.layers.at(0).empty());
  int cut = 0, labelled = 0;
  for (const Image& img : d.paint.layers[0].opacity)
    for (std::size_t i = 0; i < img.rgba.size(); i += 4) cut += img.rgba[i] == 0 ? 1 : 0;
  for (const Image& img : d.paint.layers[0].color)
    for (std::size_t i = 0; i < img.rgba.size(); i += 4) labelled += img.rgba[i + 3] > 0 ? 1 : 0;
  EXPECT_GT(cut, 50);
  EXPECT_GT(labelled, 10);
}

// In a window wide enough, the image is drawn beside the panel, not under it, and shows the
// whole object the scene's camera frames (the panel covered 330 of 800 pixels of a sphere drawn
// behind it; the narrower view first cropped the sphere's sides).
TEST(Viewer, TheImageSitsBesideThePanelAndShowsTheWholeObject) {
  REQUIRE_XVFB();
  test::ScratchDir dir;
  test::write_file(dir / "scene.json", R"({
    "volume": {"phantom": "sphere", "size": 32}, "size": [64, 64], "background": [0, 0, 0, 1],
    "transfer_function": [{"value": 400, "rgba": [1, 0.6, 0, 0]}, {"value": 600, "rgba": [1, 0.6, 0, 1]}]})");
  test::write_file(dir / "script.txt",
                   "frames 3\nscreenshot " + (dir / "shot.png").string() + "\nframes 1\nquit\n");
  const std::string cmd = "cd " + test::quoted(dir.path()) +
                          " && xvfb-run -a -s '-screen 0 1280x1024x24 -noreset' " STRATA_CLI
                          " view scene.json --script script.txt --window-size 800x600"
                          " --autosave 0 > out.txt 2> err.txt";
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const Image shot = load_image(dir / "shot.png");
  ASSERT_EQ(shot.width, 800);
  // The sphere's pixels: orange (the panel's are grey, dark or blue).
  int x0 = shot.width, x1 = -1, y0 = shot.height, y1 = -1;
  for (int y = 0; y < shot.height; ++y)
    for (int x = 0; x < shot.width; ++x) {
      const auto* p = shot.at(x, y);
      if (int(p[0]) < 2 * int(p[2]) + 40) continue;
      x0 = std::min(x0, x);
      x1 = std::max(x1, x);
      y0 = std::min(y0, y);
      y1 = std::max(y1, y);
    }
  ASSERT_GE(x1, 0) << "no sphere in the screenshot";
  EXPECT_GE(x0, 300) << "the sphere reaches under the panel";
  EXPECT_LT(x1, shot.width - 1) << "cropped at the right";
  EXPECT_GT(y0, 0) << "cropped at the top";
  EXPECT_LT(y1, shot.height - 1) << "cropped at the bottom";
  // Centred in the view right of the panel (300 to 800), and framed: most of its height.
  EXPECT_NEAR(0.5 * (x0 + x1), 550, 25);
  EXPECT_GT(y1 - y0, shot.height / 2);
}

TEST(Viewer, AnAutosaveLeavesTheOpenedSceneAsItWas) {
  // Looking at a hand-written scene and quitting must not rewrite it (its keys, its numbers):
  // the unsaved orbit goes to SCENE.autosave.json, with the numbers as typed (no float noise).
  REQUIRE_XVFB();
  test::ScratchDir dir;
  const std::string text = R"({"volume": {"phantom": "sphere", "size": 24},
    "light": {"ambient": 0.3},
    "transfer_function": [{"value": 400, "rgba": [1, 1, 1, 1]}]})";
  test::write_file(dir / "scene.json", text);
  test::write_file(dir / "script.txt", "frames 1\norbit 10 0\nframes 2\nquit\n");
  ASSERT_EQ(run_view(dir, "scene.json --script script.txt --window-size 128x128", "out"), 0)
      << test::read_file(dir / "out.err");
  EXPECT_EQ(test::read_file(dir / "scene.json"), text);
  const std::string autosaved = test::read_file(dir / "scene.autosave.json");
  EXPECT_NE(autosaved.find("\"ambient\": 0.3,"), std::string::npos) << autosaved;
  EXPECT_FLOAT_EQ(std::abs(load_scene(dir / "scene.autosave.json").settings.camera.azimuth_deg -
                           Camera{}.azimuth_deg),
                  10);
  EXPECT_NE(test::read_file(dir / "out.txt").find("scene.autosave.json"), std::string::npos);
  // Reopened, the viewer says that the autosave holds newer changes and how to go on from them.
  test::write_file(dir / "quit.txt", "frames 1\nquit\n");
  ASSERT_EQ(run_view(dir, "scene.json --script quit.txt --window-size 128x128", "again"), 0)
      << test::read_file(dir / "again.err");
  EXPECT_NE(test::read_file(dir / "again.txt")
                .find("view: scene.autosave.json holds changes autosaved after scene.json was "
                      "last saved; strata view scene.autosave.json --save-as scene.json goes on "
                      "from them (its quit or Ctrl+S writes scene.json)"),
            std::string::npos)
      << test::read_file(dir / "again.txt");
  // Going on from the autosave (another orbit): its autosave is itself, not a chain of names.
  ASSERT_EQ(run_view(dir, "scene.autosave.json --script script.txt --window-size 128x128", "from"),
            0)
      << test::read_file(dir / "from.err");
  EXPECT_FALSE(std::filesystem::exists(dir / "scene.autosave.autosave.json"));
  EXPECT_FLOAT_EQ(std::abs(load_scene(dir / "scene.autosave.json").settings.camera.azimuth_deg -
                           Camera{}.azimuth_deg),
                  20);
  EXPECT_EQ(test::read_file(dir / "scene.json"), text);
  // Following the advice and quitting at once writes the recovered changes to the scene.
  ASSERT_EQ(run_view(dir,
                     "scene.autosave.json --save-as scene.json --script quit.txt "
                     "--window-size 128x128",
                     "recover"),
            0)
      << test::read_file(dir / "recover.err");
  EXPECT_FLOAT_EQ(
      std::abs(load_scene(dir / "scene.json").settings.camera.azimuth_deg - Camera{}.azimuth_deg),
      20);
}

/// The overlay colour and opacity texels of layer 0 of `scene` baked by strata render.
std::vector<std::uint8_t> baked_paint(const test::ScratchDir& dir, const std::string& scene) {
  const std::string cmd = "cd " + test::quoted(dir.path()) + " && " STRATA_CLI " render " + scene +
                          " -o out.png --save-scene baked.json > bake.txt 2>&1";
  if (std::system(cmd.c_str()) != 0) return {};
  const SceneData d = load_scene_data(load_scene(dir / "baked.json"));
  std::vector<std::uint8_t> texels;
  if (d.paint.layers.empty() || d.paint.layers[0].empty()) return texels;
  for (const auto* list : {&d.paint.layers[0].color, &d.paint.layers[0].opacity})
    for (const Image& img : *list) texels.insert(texels.end(), img.rgba.begin(), img.rgba.end());
  return texels;
}

// Strokes painted from two cameras (an orbit between them) are saved as operations, each with
// its own view, and strata render replays them where they were painted, not through the
// scene's camera; reopened, the scene's last stroke can be undone (before, the viewer baked
// its paint into images and reopening could undo nothing).
TEST(Viewer, StrokesFromTwoViewsAreSavedEditable) {
  REQUIRE_XVFB();
  test::ScratchDir dir;
  test::write_file(dir / "scene.json", onion_scene("checker"));
  test::write_file(dir / "script.txt",
                   "frames 2\ntool brush\ncolor 0 0 1 1\nradius 5\nstroke 60 60 100 60\n"
                   "frames 1\norbit 40 0\nframes 2\ncolor 1 0 0 1\nstroke 80 40 80 80\n"
                   "stroke 2 2 10 2\ntool label\nlabel 2 2 Off\n"
                   "frames 1\nsave\nquit\n");
  ASSERT_EQ(view_session(dir, "scene.json", "script.txt", "saved.json", "out"), 0)
      << test::read_file(dir / "out.err");
  // The stroke and the label off the object (the corner is background) are said and not
  // kept; the session goes on to save.
  const std::string err = test::read_file(dir / "out.err");
  EXPECT_NE(err.find("nothing painted"), std::string::npos) << err;
  EXPECT_NE(err.find("script.txt: line 13: label \"Off\""), std::string::npos) << err;
  const Scene saved = load_scene(dir / "saved.json");
  ASSERT_EQ(saved.paint.size(), 2u);
  ASSERT_TRUE(saved.paint[0].view && saved.paint[1].view);
  // The object turns with the mouse: a drag of 40 degrees right lowers the azimuth by 40.
  EXPECT_NEAR(saved.paint[0].view->camera.azimuth_deg - saved.paint[1].view->camera.azimuth_deg, 40,
              1e-3);
  const std::vector<std::uint8_t> with_views = baked_paint(dir, "saved.json");
  ASSERT_FALSE(with_views.empty()) << test::read_file(dir / "bake.txt");
  // The first stroke replayed through the second one's camera (the same frame size) lands
  // elsewhere: the replay follows each operation's own camera.
  nlohmann::json j = nlohmann::json::parse(test::read_file(dir / "saved.json"));
  j["paint"][0]["view"]["camera"] = j["paint"][1]["view"]["camera"];
  test::write_file(dir / "other_camera.json", j.dump());
  const std::vector<std::uint8_t> moved = baked_paint(dir, "other_camera.json");
  ASSERT_EQ(moved.size(), with_views.size());
  std::size_t differ = 0;
  for (std::size_t i = 0; i < moved.size(); ++i) differ += moved[i] != with_views[i];
  EXPECT_GT(differ, 100u);
  // Reopened: undo takes the last stroke back, the first stays.
  test::write_file(dir / "undo.txt", "frames 1\nundo\nsave\nquit\n");
  ASSERT_EQ(view_session(dir, "saved.json", "undo.txt", "undone.json", "out2"), 0)
      << test::read_file(dir / "out2.err");
  const Scene undone = load_scene(dir / "undone.json");
  ASSERT_EQ(undone.paint.size(), 1u);
  EXPECT_EQ(undone.paint[0].color, saved.paint[0].color);
}

TEST(Viewer, BadScriptCommandExits2) {
  if (!have_xvfb()) GTEST_SKIP() << "xvfb-run missing";
  test::ScratchDir dir;
  test::write_file(dir / "scene.json", R"({"volume": {"phantom": "sphere", "size": 24},
    "transfer_function": [{"value": 400, "rgba": [1, 1, 1, 1]}]})");
  const std::string cmd = "cd " + test::quoted(dir.path()) +
                          " && xvfb-run -a -s '-screen 0 1280x1024x24 -noreset' " STRATA_CLI
                          " view scene.json --script script.txt --window-size 128x128"
                          " --autosave 0 2> err.txt";
  // An unknown command, and values out of their range (a colour in 0-255 drew nothing visible,
  // a zoom of 0 lost the object and was saved so).
  const std::pair<const char*, const char*> cases[] = {
      {"jump 3", "script.txt: line 2: unknown command \"jump\""},
      {"color 255 0 0 255", "line 2: \"color\" needs R G B A from 0 to 1 (not 0-255), got 255"},
      {"zoom 0", "line 2: \"zoom\" needs a factor from 0.01 to 100"},
      {"layer 7", "line 2: no such texture layer: the scene has 0, or auto"}};
  for (const auto& [line, said] : cases) {
    test::write_file(dir / "script.txt", std::string("frames 1\n") + line + "\n");
    const int rc = std::system(cmd.c_str());
    EXPECT_TRUE(WIFEXITED(rc) && WEXITSTATUS(rc) == 2) << line << ": " << rc;
    const std::string text = test::read_file(dir / "err.txt");
    EXPECT_NE(text.find(said), std::string::npos) << line << ": " << text;
  }
  // Quitting with --autosave 0 and an unsaved change says it is not saved.
  test::write_file(dir / "script.txt", "frames 1\norbit 10 0\nframes 1\nquit\n");
  EXPECT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_NE(test::read_file(dir / "err.txt").find("quit with unsaved changes, not saved"),
            std::string::npos)
      << test::read_file(dir / "err.txt");
}

}  // namespace
}  // namespace strata::render
