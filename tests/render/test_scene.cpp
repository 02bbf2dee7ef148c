// Scene files and `strata render`: good scenes render, bad ones exit 2 with one line naming the
// key and the reason.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "strata/render/cpu_sampler.h"
#include "strata/render/image.h"
#include "strata/render/paint.h"
#include "strata/render/renderer.h"
#include "strata/render/scene.h"
#include "strata/render/starter_scene.h"
#include "strata/render/uvw.h"
#include "strata/util/error.h"
#include "strata/volume/io.h"
#include "strata/volume/orientation.h"
#include "support/support.h"

namespace strata::render {
namespace {

using nlohmann::json;

json minimal() {
  return json::parse(R"({
    "volume": {"phantom": "sphere", "size": 32},
    "uvw": {"analytic": "sphere"},
    "size": [48, 40],
    "transfer_function": [{"value": 400, "rgba": [1, 1, 1, 0]}, {"value": 600, "rgba": [1, 1, 1, 1]}],
    "texture_layers": [{"range": [400, 5000], "texture": "brick", "effect": ["color", "bump"]},
                       {"range": [0, 1], "texture": "grass", "effect": "tam"}]
  })");
}

/// `p` in single quotes, for run_cli's shell command line.
std::string quoted(const std::filesystem::path& p) {
  std::string s = "'";
  s += p.string();
  s += '\'';
  return s;
}

/// The InputError message of parsing `j`, or "" if it parses.
std::string error_of(const json& j) {
  try {
    parse_scene(j, "scene.json", ".");
  } catch (const InputError& e) {
    return e.what();
  }
  return "";
}

TEST(Scene, ParsesLayersAndTextures) {
  const Scene s = parse_scene(minimal(), "scene.json", ".");
  ASSERT_EQ(s.settings.layers.size(), 2u);
  EXPECT_EQ(s.settings.width, 48);
  EXPECT_EQ(s.settings.height, 40);
  EXPECT_EQ(s.settings.layers[0].effects, effect_bit(Effect::color) | effect_bit(Effect::bump));
  EXPECT_EQ(s.settings.layers[1].effects, effect_bit(Effect::tam));
  ASSERT_EQ(s.textures.size(), 2u);
  EXPECT_EQ(s.textures[1].procedural, "grass");
  EXPECT_EQ(s.settings.layers[1].texture, 1);
  EXPECT_EQ(s.settings.displacement_mode, DisplacementMode::per_sample);
  json j = minimal();
  j["displacement_mode"] = "baked";
  EXPECT_EQ(parse_scene(j, "scene.json", ".").settings.displacement_mode, DisplacementMode::baked);
}

TEST(Scene, ATextureListIsOneTexturePerDepthSlab) {
  // "texture": [...] puts a run of array layers along w (brick again, though the first layer
  // has it: the run must be consecutive); a single texture with w_layers (the paint's depth
  // slabs) stays one texture.  Saved and loaded again, the list is the same.
  json j = minimal();
  j["texture_layers"][1]["texture"] = json::array({"grass", "brick", "wood"});
  j["texture_layers"][0]["w_layers"] = 4;
  const Scene s = parse_scene(j, "scene.json", ".");
  const TextureLayer& L = s.settings.layers[1];
  EXPECT_EQ(L.w_textures, 3);
  ASSERT_EQ(s.textures.size(), 4u);
  EXPECT_EQ(s.textures[std::size_t(L.texture)].procedural, "grass");
  EXPECT_EQ(s.textures[std::size_t(L.texture) + 1].procedural, "brick");
  EXPECT_EQ(s.textures[std::size_t(L.texture) + 2].procedural, "wood");
  EXPECT_EQ(s.settings.layers[0].w_textures, 1);
  EXPECT_EQ(s.settings.layers[0].w_layers, 4);
  test::ScratchDir dir;
  save_scene(dir / "saved.json", s, s.settings, PaintSet{});
  const Scene back = load_scene(dir / "saved.json");
  EXPECT_EQ(back.json["texture_layers"][1]["texture"], j["texture_layers"][1]["texture"]);
  EXPECT_EQ(back.json["texture_layers"][0]["texture"], "brick");
  EXPECT_EQ(back.settings.layers[1].w_textures, 3);
  j["texture_layers"][1]["texture"] = json::array();
  EXPECT_NE(error_of(j).find("texture_layers[1].texture: expected 1 to 16 textures"),
            std::string::npos)
      << error_of(j);
}

TEST(Scene, ErrorsNameTheKey) {
  struct Case {
    std::function<void(json&)> edit;
    std::string expected;
  };
  const std::vector<Case> cases = {
      {[](json& j) { j["texture_layers"][1]["effect"] = "bumpy"; },
       "scene.json: texture_layers[1].effect: unknown effect \"bumpy\""},
      {[](json& j) {
         j["texture_layers"][0]["effect"] = json::array({"color", "x"});
       },
       "scene.json: texture_layers[0].effect[1]: unknown effect \"x\""},
      {[](json& j) {
         j["camera"] = {{"azimut", 3}};
       },
       "scene.json: camera.azimut: unknown key"},
      {[](json& j) {
         j["camera"] = {{"fov", "wide"}};
       },
       "scene.json: camera.fov: expected a number, got a string"},
      {[](json& j) { j["volume"] = "no-such-volume.nrrd"; },
       "scene.json: volume: file \"./no-such-volume.nrrd\" not found"},
      {[](json& j) {
         j["transfer_function"][0]["rgba"] = {1, 2, 0, 0};
       },
       "scene.json: transfer_function[0].rgba[1]: 2 is outside [0, 1]"},
      {[](json& j) { j.erase("transfer_function"); },
       "scene.json: missing key \"transfer_function\""},
      {[](json& j) {
         j["texture_layers"][0]["range"] = {150, -300};
       },
       "scene.json: texture_layers[0].range: expected [lo, hi] with lo <= hi"},
      {[](json& j) {
         j["texture_layers"][1]["w_range"] = {1, 0.9};
       },
       "scene.json: texture_layers[1].w_range: expected [lo, hi] with lo <= hi"},
      {[](json& j) {
         j["texture_layers"][0]["solid"] = {{"kind", "wood"}, {"w0", 0.9}, {"w1", 0.5}};
       },
       "scene.json: texture_layers[0].solid: w0 (0.900000) is not below w1 (0.500000)"},
      {[](json& j) { j["texture_layers"][0]["texture"] = "velvet"; },
       "scene.json: texture_layers[0].texture: unknown texture \"velvet\""},
      {[](json& j) {
         j["size"] = {0, 10};
       },
       "scene.json: size[0]: 0 is outside [1, 8192]"},
      {[](json& j) { j["filter"] = "cubic"; }, "scene.json: filter: expected \"seam_aware\""},
      {[](json& j) { j["displacement_mode"] = "cached"; },
       "scene.json: displacement_mode: expected \"per_sample\" or \"baked\", got \"cached\""},
      {[](json& j) { j["debug"] = "rgb"; },
       "scene.json: debug: expected \"none\", \"uvw\" or \"checker\", got \"rgb\""},
      {[](json& j) { j["texture_layers"][0]["wrap"] = "mirror"; },
       "scene.json: texture_layers[0].wrap: expected \"repeat\" or \"clamp\", got \"mirror\""},
      {[](json& j) { j["displacement_mode"] = 1; },
       "scene.json: displacement_mode: expected a string"},
      {[](json& j) { j.erase("uvw"); },
       "scene.json: texture_layers: texture layers need a \"uvw\" volume"},
      {[](json& j) {
         j["uvw"] = {{"analytic", "hand"}};
       },
       "scene.json: uvw.analytic: no analytic uvw"},
      {[](json& j) { j["paint_size"] = 10; }, "scene.json: paint_size: 10 is outside [64, 4096]"},
      {[](json& j) { j["orientation"] = "LLS"; },
       "scene.json: orientation: expected \"patient\", \"stored\" or three letters"},
      // The report beside a parametrization, given as a scene.
      {[](json& j) {
         j = {{"input", "head.nrrd"},
              {"output", "head.uvw.nrrd"},
              {"options", json::object()},
              {"layers", json::array()},
              {"cut", json::object()}};
       },
       "scene.json: is the report of strata parametrize, not a scene"},
  };
  for (const auto& c : cases) {
    json j = minimal();
    c.edit(j);
    const std::string e = error_of(j);
    EXPECT_EQ(e.rfind(c.expected, 0), 0u)
        << "got: " << e << "\nexpected to start with: " << c.expected;
    EXPECT_EQ(e.find('\n'), std::string::npos) << e;
  }
}

// A folder as the volume is a DICOM series' (read_volume reads it); the path is kept as given.
TEST(Scene, AFolderIsAVolume) {
  const std::filesystem::path dir = std::filesystem::path(STRATA_SOURCE_DIR) / "examples";
  json j = minimal();
  j["volume"] = dir.string();
  const Scene s = parse_scene(j, "scene.json", ".");
  EXPECT_EQ(s.volume.path, dir);
}

TEST(Scene, ExampleCylinderSceneParses) {
  const Scene s =
      load_scene(std::filesystem::path(STRATA_SOURCE_DIR) / "examples/render-cylinder.json");
  ASSERT_EQ(s.settings.layers.size(), 2u);
  EXPECT_TRUE(s.settings.layers[0].effects & effect_bit(Effect::displacement));
  EXPECT_TRUE(s.uvw && s.uvw->analytic);
}

TEST(RenderCli, RendersASceneToPng) {
  test::ScratchDir dir;
  test::write_file(dir / "s.json", minimal().dump());
  const auto r =
      test::run_cli("render " + quoted(dir / "s.json") + " -o " + quoted(dir / "out.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Image img = load_image(dir / "out.png");
  EXPECT_EQ(img.width, 48);
  EXPECT_EQ(img.height, 40);
}

TEST(RenderCli, ABakedDisplacementSaysItsBakeAndIsSavedWithTheScene) {
  // A turntable bakes once (the camera is not baked); --save-scene keeps the mode, and the
  // saved scene renders the same bytes.
  test::ScratchDir dir;
  json j = minimal();
  j["texture_layers"][0]["effect"] = json::array({"color", "displacement"});
  j["displacement_mode"] = "baked";
  test::write_file(dir / "s.json", j.dump());
  auto r = test::run_cli("render " + quoted(dir / "s.json") + " --turntable 2 -o " +
                         quoted(dir / "a.png") + " --save-scene " + quoted(dir / "saved.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("2 frames of 48x40"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(displacement bake: "), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("bakes"), std::string::npos) << r.out;
  EXPECT_EQ(load_scene(dir / "saved.json").settings.displacement_mode, DisplacementMode::baked);
  r = test::run_cli("render " + quoted(dir / "saved.json") + " --turntable 2 -o " +
                    quoted(dir / "b.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(test::read_file(dir / "a-001.png"), test::read_file(dir / "b-001.png"));
  // Per-sample says no bake, and its frame differs.
  j["displacement_mode"] = "per_sample";
  test::write_file(dir / "p.json", j.dump());
  r = test::run_cli("render " + quoted(dir / "p.json") + " --turntable 2 -o " +
                    quoted(dir / "p.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.find("displacement bake"), std::string::npos) << r.out;
  EXPECT_NE(test::read_file(dir / "p-001.png"), test::read_file(dir / "a-001.png"));
}

/// Pixels of `img` that are not the background `bg` (within 8 per channel), and its distinct
/// colours.
std::pair<int, std::size_t> coverage(const Image& img, const std::array<int, 3>& bg) {
  int n = 0;
  std::set<std::uint32_t> colours;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const std::uint8_t* p = img.at(x, y);
      bool other = false;
      for (int c = 0; c < 3; ++c) other = other || std::abs(int(p[c]) - bg[std::size_t(c)]) > 8;
      n += other ? 1 : 0;
      colours.insert(std::uint32_t(p[0]) << 16 | std::uint32_t(p[1]) << 8 | p[2]);
    }
  return {n, colours.size()};
}

TEST(RenderCli, ParametrizeWritesASceneThatShowsTheObject) {
  // strata parametrize --scene: the scene renders straight away.  An onion with a bright cube
  // beside it that --largest drops: the scene's volume keeps the scan's values on the object
  // and blanks the cube (isovalue specs), or holds the cleaned masks (other specs).
  test::ScratchDir dir;
  ASSERT_EQ(test::run_cli("phantom onion --size 40 -o " + quoted(dir / "onion.nrrd")).exit_code, 0);
  Volume v = read_volume(dir / "onion.nrrd");
  auto& g = std::get<Grid<float>>(v.grid);
  for (std::int64_t k = 1; k < 5; ++k)
    for (std::int64_t j = 1; j < 5; ++j)
      for (std::int64_t i = 1; i < 5; ++i) g(i, j, k) = 3000;
  write_volume(dir / "scan.nrrd", v);
  auto r = test::run_cli("parametrize " + quoted(dir / "scan.nrrd") +
                         " --outer iso:500 --largest --layer iso:1500 -o " +
                         quoted(dir / "onion.uvw.nrrd") + " --scene " + quoted(dir / "s.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find("strata render " + (dir / "s.json").string()), std::string::npos) << r.out;
  // The phantom's file does not say where the patient is: how to turn the picture upright.
  EXPECT_NE(r.out.find("does not say where the patient is"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("\"orientation\""), std::string::npos) << r.out;
  {
    Volume placed = v;
    placed.geom().anatomical = true;  // "space: left-posterior-superior": the camera faces it
    write_volume(dir / "lps.nrrd", placed);
    const auto rp =
        test::run_cli("parametrize " + quoted(dir / "lps.nrrd") + " --outer iso:500 --largest -o " +
                      quoted(dir / "lps.uvw.nrrd") + " --scene " + quoted(dir / "lps.json"));
    ASSERT_EQ(rp.exit_code, 0) << rp.err;
    EXPECT_EQ(rp.out.find("does not say where the patient is"), std::string::npos) << rp.out;
  }
  const Scene sc = load_scene(dir / "s.json");
  EXPECT_EQ(sc.json["volume"], "s.scan.nrrd");
  EXPECT_EQ(sc.json["uvw"], "onion.uvw.nrrd");
  ASSERT_EQ(sc.settings.layers.size(), 2u);
  // Steps at the specs' isovalues, 2 % of the value range either side, at most a quarter of
  // the gap between them.
  const auto [lo, hi] = std::minmax_element(g.data.begin(), g.data.end());
  const float ramp = std::min(0.02f * (*hi - *lo), 0.25f * (1500 - 500));
  ASSERT_EQ(sc.settings.tf.points.size(), 4u);
  const float steps[] = {500 - ramp, 500 + ramp, 1500 - ramp, 1500 + ramp};
  for (std::size_t i = 0; i < 4; ++i)
    EXPECT_FLOAT_EQ(sc.settings.tf.points[i].value, steps[i]) << i;
  EXPECT_FLOAT_EQ(sc.settings.tf.points[3].rgba[3], 1);
  EXPECT_LT(sc.settings.tf.points[1].rgba[3], 0.1f);  // the outer layer a haze
  const auto shown = std::get<Grid<float>>(read_volume(dir / "s.scan.nrrd").grid);
  EXPECT_EQ(shown(2, 2, 2), 0) << "the dropped cube shows";
  EXPECT_EQ(shown(20, 20, 20), g(20, 20, 20));
  EXPECT_EQ(shown(20, 20, 6), g(20, 20, 6));
  r = test::run_cli("render " + quoted(dir / "s.json") + " -o " + quoted(dir / "a.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Image textured = load_image(dir / "a.png");
  EXPECT_GT(coverage(textured, {20, 20, 26}).first, 512 * 512 / 10);
  // The textures show: the same scene without its texture layers differs on much of the object.
  json plain = json::parse(test::read_file(dir / "s.json"));
  plain.erase("texture_layers");
  test::write_file(dir / "plain.json", plain.dump());
  r = test::run_cli("render " + quoted(dir / "plain.json") + " -o " + quoted(dir / "p.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const Image untextured = load_image(dir / "p.png");
  int differ = 0;
  for (std::size_t i = 0; i + 3 < textured.rgba.size(); i += 4)
    for (std::size_t c = 0; c < 3; ++c)
      if (std::abs(int(textured.rgba[i + c]) - int(untextured.rgba[i + c])) > 8) {
        ++differ;
        break;
      }
  EXPECT_GT(differ, 512 * 512 / 20);
  // A range spec: the cleaned masks at 1000 (outer) and 2000 (layer) behind the scene.
  r = test::run_cli("parametrize " + quoted(dir / "scan.nrrd") +
                    " --outer range:500:100000 --largest --layer iso:1500 -o " +
                    quoted(dir / "m.uvw.nrrd") + " --scene " + quoted(dir / "m.json"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto masks = std::get<Grid<float>>(read_volume(dir / "m.masks.nrrd").grid);
  EXPECT_EQ(masks(2, 2, 2), 0);
  EXPECT_EQ(masks(20, 20, 20), 2000);  // inside the layer, away from its boundary
  const Scene ms = load_scene(dir / "m.json");
  EXPECT_FLOAT_EQ(ms.settings.tf.points[0].value, 400);
  EXPECT_FLOAT_EQ(ms.settings.tf.points[3].value, 1600);
  r = test::run_cli("render " + quoted(dir / "m.json") + " -o " + quoted(dir / "m.png"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_GT(coverage(load_image(dir / "m.png"), {20, 20, 26}).first, 512 * 512 / 10);
  // A scene in a folder that does not exist: said before the work, nothing written.
  r = test::run_cli("parametrize " + quoted(dir / "scan.nrrd") + " --outer iso:500 -o " +
                    quoted(dir / "x.uvw.nrrd") + " --scene " + quoted(dir / "no" / "x.json"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("x.json: its folder"), std::string::npos) << r.err;
  EXPECT_EQ(test::line_count(r.err), 1u);
  EXPECT_FALSE(std::filesystem::exists(dir / "x.uvw.nrrd"));
  // A scene whose volume would overwrite the scan: refused, before the work.
  std::filesystem::copy_file(dir / "scan.nrrd", dir / "c.scan.nrrd");
  r = test::run_cli("parametrize " + quoted(dir / "c.scan.nrrd") + " --outer iso:500 -o " +
                    quoted(dir / "c.uvw.nrrd") + " --scene " + quoted(dir / "c.json"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("would overwrite"), std::string::npos) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "c.uvw.nrrd"));
}

TEST(StarterScene, IsovaluesOnlyWhenEveryLayerLiesAboveTheOuterOne) {
  EXPECT_EQ(iso_thresholds("iso:500", {"iso:2500@0.3", "iso:1500"}),
            (std::vector<double>{500, 1500, 2500}));
  EXPECT_EQ(iso_thresholds("iso:-142", {}), (std::vector<double>{-142}));
  EXPECT_FALSE(iso_thresholds("range:500:900", {"iso:1500"}));
  EXPECT_FALSE(iso_thresholds("iso:500", {"label:2"}));
  EXPECT_FALSE(iso_thresholds("iso:500", {"iso:400"}));                   // below the outer one
  EXPECT_FALSE(iso_thresholds("iso:500", {"iso:1500", "iso:1500@0.5"}));  // two at one value
  EXPECT_DOUBLE_EQ(starter_ramp({500, 1500}, 0, 3000), 60);
  EXPECT_DOUBLE_EQ(starter_ramp({500, 600}, 0, 3000), 25);  // a quarter of the gap
}

TEST(StarterScene, EveryLayerCountGivesASceneThatLoadsAndSavesAgain) {
  // Up to 5 surfaces (4 layers of interest): at most max_layers texture layers; the transfer
  // function in increasing order; saved (strata view, render --save-scene) and loaded again.
  test::ScratchDir dir;
  test::write_file(dir / "v.nrrd", "");
  test::write_file(dir / "u.nrrd", "");
  for (std::size_t n = 1; n <= 5; ++n) {
    StarterScene st;
    st.scene = dir / "s.json";
    st.volume = dir / "v.nrrd";
    st.uvw = dir / "u.nrrd";
    for (std::size_t i = 0; i < n; ++i) st.thresholds.push_back(500.0 + 1000.0 * double(i));
    st.ramp = 100;
    const json j = json::parse(starter_scene_json(st).dump());
    EXPECT_EQ(j["volume"], "v.nrrd");
    const Scene sc = parse_scene(j, "s.json", dir.path());
    EXPECT_EQ(sc.settings.layers.size(), std::min<std::size_t>(n, max_layers)) << n;
    ASSERT_EQ(sc.settings.tf.points.size(), 2 * n);
    for (std::size_t i = 1; i < sc.settings.tf.points.size(); ++i)
      EXPECT_LT(sc.settings.tf.points[i - 1].value, sc.settings.tf.points[i].value) << n;
    EXPECT_FLOAT_EQ(sc.settings.tf.points.back().rgba[3], 1) << n;  // the innermost opaque
    if (n == 1) {
      EXPECT_EQ(sc.textures[0].procedural, "checker");
    }
    save_scene(dir / "saved.json", sc, sc.settings, PaintSet{});
    EXPECT_EQ(load_scene(dir / "saved.json").settings.layers.size(), sc.settings.layers.size());
  }
}

TEST(RenderCli, PhantomSizeOverrideTurntableAndUvwFile) {
  test::ScratchDir dir;
  const auto r =
      test::run_cli("render --phantom cylinder --phantom-size 32 --size 40x32 --turntable 2 -o " +
                    quoted(dir / "t.png") + " --save-uvw " + quoted(dir / "u.nrrd"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* f : {"t-000.png", "t-001.png"}) {
    const Image img = load_image(dir / f);
    EXPECT_EQ(img.width, 40);
    EXPECT_EQ(img.height, 32);
  }
  EXPECT_NE(test::read_file(dir / "t-000.png"), test::read_file(dir / "t-001.png"));
  // The saved uvw renders with a phantom file from `strata phantom` (the examples/ workflow).
  ASSERT_EQ(test::run_cli("phantom cylinder --size 32 -o " + quoted(dir / "c.nrrd")).exit_code, 0);
  json j = minimal();
  j["volume"] = "c.nrrd";
  j["uvw"] = "u.nrrd";
  test::write_file(dir / "s.json", j.dump());
  const auto r2 =
      test::run_cli("render " + quoted(dir / "s.json") + " -o " + quoted(dir / "f.png"));
  EXPECT_EQ(r2.exit_code, 0) << r2.err;
}

TEST(RenderCli, BadScenesExit2WithOneLine) {
  test::ScratchDir dir;
  json j = minimal();
  j["texture_layers"][1]["effect"] = "bumpy";
  test::write_file(dir / "scene.json", j.dump());
  test::write_file(dir / "broken.json", "{\"volume\": ");
  test::write_file(dir / "badtex.json", [] {
    json k = minimal();
    k["texture_layers"][0]["texture"] = "missing.png";
    return k.dump();
  }());
  struct Case {
    std::string args, expected;
  };
  const std::vector<Case> cases = {
      {quoted(dir / "scene.json"), "texture_layers[1].effect: unknown effect \"bumpy\""},
      {quoted(dir / "broken.json"), "broken.json: invalid JSON"},
      {quoted(dir / "badtex.json"), "texture_layers[0].texture: file"},
      {quoted(dir / "none.json"), "none.json: cannot open scene file"},
      {"--phantom sphere --size 12by3", "--size: expected WxH"},
      {"--phantom blob", "--phantom: unknown kind \"blob\""},
  };
  // Only PNG is written, and an output that cannot be written is said before the rendering.
  for (const std::string out : {"o.jpg", "o", "missing/o.png"}) {
    const auto r =
        test::run_cli("render --phantom sphere --phantom-size 16 -o " + quoted(dir / out));
    EXPECT_EQ(r.exit_code, 2) << out << ": " << r.err;
    EXPECT_NE(r.err.find(out.find('/') == std::string::npos ? "NAME.png" : "does not exist"),
              std::string::npos)
        << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / out)) << out;
  }
  for (const auto& c : cases) {
    const auto r = test::run_cli("render " + c.args + " -o " + quoted(dir / "o.png"));
    EXPECT_EQ(r.exit_code, 2) << c.args << ": " << r.err;
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << c.args << ": " << r.err;
    EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 1) << r.err;
    EXPECT_FALSE(std::filesystem::exists(dir / "o.png"));
  }
}

TEST(RenderCli, BadTextureImageExits2) {
  test::ScratchDir dir;
  test::write_file(dir / "junk.png", "garbage");
  json j = minimal();
  j["texture_layers"][0]["texture"] = "junk.png";
  test::write_file(dir / "s.json", j.dump());
  const auto r = test::run_cli("render " + quoted(dir / "s.json") + " -o " + quoted(dir / "o.png"));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("junk.png: cannot read image: not a PNG, JPEG"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("(the scene's texture_layers[0].texture)"), std::string::npos) << r.err;
  EXPECT_EQ(test::line_count(r.err), 1u) << r.err;
  // The same file as another layer's detail texture: that key is named.
  j = minimal();
  j["texture_layers"][0]["detail"] = {{"texture", "junk.png"}};
  test::write_file(dir / "d.json", j.dump());
  const auto d = test::run_cli("render " + quoted(dir / "d.json") + " -o " + quoted(dir / "o.png"));
  EXPECT_EQ(d.exit_code, 2);
  EXPECT_NE(d.err.find("(the scene's texture_layers[0].detail.texture)"), std::string::npos)
      << d.err;
  EXPECT_FALSE(std::filesystem::exists(dir / "o.png"));
}

namespace {

/// The voxels of `v` (float) and of its parametrization stored in another axis order, as a
/// scanner might: their world positions kept, the direction a signed permutation.
void write_scrambled(const Grid<float>& v, const UvwVolume& uvw, const AxisOrder& order,
                     const std::filesystem::path& volume_path,
                     const std::filesystem::path& uvw_path) {
  Grid<float> sv;
  sv.data = reordered(v.geom, v.data, order);
  sv.geom = reordered(v.geom, order);
  write_volume(volume_path, sv);
  UvwVolume su;
  su.data = reordered(uvw.geom, uvw.data, order);
  su.geom = reordered(uvw.geom, order);
  write_uvw(uvw_path, su);
}

}  // namespace

TEST(RenderCli, AScanStoredInAnotherAxisOrderIsShownAsThePatientStands) {
  // The ray caster works in the grid's index space; strata render first turns the grid to the
  // patient's axes (orient_for_display), so a scan stored sagittally or mirrored (a NIfTI in
  // radiological order) shows as the same scan stored LPS does: pixel for pixel.  The hand is
  // asymmetric (fingers one side, wrist the other), so a wrong turn shows.
  test::ScratchDir dir;
  ASSERT_EQ(test::run_cli("phantom hand --size 40 -o " + quoted(dir / "hand.nrrd")).exit_code, 0);
  auto r = test::run_cli("parametrize " + quoted(dir / "hand.nrrd") + " --outer iso:500 -o " +
                         quoted(dir / "hand.uvw.nrrd"));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  Volume v = read_volume(dir / "hand.nrrd");
  Grid<float> hand = std::get<Grid<float>>(v.grid);
  const UvwVolume uvw = read_uvw(dir / "hand.uvw.nrrd");
  ASSERT_EQ(hand.geom.direction, identity3());
  json scene = json::parse(R"({
    "size": [96, 96],
    "camera": {"azimuth": 20, "elevation": 25},
    "transfer_function": [{"value": 400, "rgba": [1, 1, 1, 0]}, {"value": 600, "rgba": [1, 1, 1, 1]}],
    "texture_layers": [{"range": [400, 5000], "texture": "checker", "effect": ["color"]}]
  })");
  const auto render = [&](const std::string& name, const std::string& ext = ".nrrd") {
    scene["volume"] = name + ext;
    scene["uvw"] = name + ".uvw.nrrd";
    test::write_file(dir / (name + ".json"), scene.dump());
    const auto rr = test::run_cli("render " + quoted(dir / (name + ".json")) + " -o " +
                                  quoted(dir / (name + ".png")));
    EXPECT_EQ(rr.exit_code, 0) << rr.err;
    return load_image(dir / (name + ".png"));
  };
  const Image upright = render("hand");
  // Stored with its axes (z, x, y) reversed in two: what orient_for_display undoes.
  const AxisOrder sagittal{{2, 0, 1}, {true, false, true}};
  write_scrambled(hand, uvw, sagittal, dir / "sag.nrrd", dir / "sag.uvw.nrrd");
  EXPECT_NE(read_volume(dir / "sag.nrrd").geom().direction, identity3());
  const Image sag = render("sag");
  // Mirrored: one axis reversed (determinant -1).
  write_scrambled(hand, uvw, AxisOrder{{0, 1, 2}, {true, false, false}}, dir / "mir.nrrd",
                  dir / "mir.uvw.nrrd");
  const Image mir = render("mir");
  // A NIfTI in its usual storage order (RAS: x and y the other way round from LPS).
  write_scrambled(hand, uvw, AxisOrder{{0, 1, 2}, {true, true, false}}, dir / "ras.nii.gz",
                  dir / "ras.uvw.nrrd");
  EXPECT_EQ(read_volume(dir / "ras.nii.gz").geom().direction[0], -1);
  const Image ras = render("ras", ".nii.gz");
  EXPECT_EQ(sag.rgba, upright.rgba);
  EXPECT_EQ(mir.rgba, upright.rgba);
  EXPECT_EQ(ras.rgba, upright.rgba);
  // The same voxels with the direction forgotten (as the renderer saw them before): another
  // picture, so the equalities above are the turn's doing.
  Grid<float> lost = std::get<Grid<float>>(read_volume(dir / "sag.nrrd").grid);
  lost.geom.direction = identity3();
  write_volume(dir / "lost.nrrd", lost);
  UvwVolume lost_uvw = read_uvw(dir / "sag.uvw.nrrd");
  lost_uvw.geom.direction = identity3();
  write_uvw(dir / "lost.uvw.nrrd", lost_uvw);
  const Image wrong = render("lost");
  std::size_t differ = 0;
  for (std::size_t i = 0; i < wrong.rgba.size(); ++i)
    differ += std::abs(int(wrong.rgba[i]) - int(upright.rgba[i])) > 16 ? 1 : 0;
  EXPECT_GT(differ, wrong.rgba.size() / 20);
  // "orientation": "stored" draws the sagittal file as stored: the forgotten direction's picture.
  scene["orientation"] = "stored";
  EXPECT_EQ(render("sag").rgba, wrong.rgba);
  // A file that does not say where its axes point (the forgotten direction, headsq's case): the
  // scene's three letters say it, and the patient stands again.
  const std::string code = orientation_code(read_volume(dir / "sag.nrrd").geom().direction);
  ASSERT_EQ(direction_of_code(code), read_volume(dir / "sag.nrrd").geom().direction);
  scene["orientation"] = code;
  EXPECT_EQ(render("lost").rgba, upright.rgba) << code;
  scene["orientation"] = "LPQ";
  test::write_file(dir / "lost.json", scene.dump());
  const auto bad =
      test::run_cli("render " + quoted(dir / "lost.json") + " -o " + quoted(dir / "bad.png"));
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_NE(bad.err.find("orientation: expected \"patient\", \"stored\" or three letters"),
            std::string::npos)
      << bad.err;
}

TEST(RenderCli, AUvwOfTheVolumesDimsPlacedElsewhereIsUsedWithAWarning) {
  // A parametrization of another scan or crop with the same dims (the brain-skull masks: Brain
  // and BrainSkull lie 2 voxels apart) is taken voxel for voxel, as before, but said.
  test::ScratchDir dir;
  ASSERT_EQ(test::run_cli("phantom sphere --size 24 -o " + quoted(dir / "s.nrrd")).exit_code, 0);
  ASSERT_EQ(test::run_cli("parametrize " + quoted(dir / "s.nrrd") + " --outer iso:500 -o " +
                          quoted(dir / "s.uvw.nrrd"))
                .exit_code,
            0);
  // Placed: both files moved together say nothing new; the uvw alone moved by 3 voxels does.
  Grid<float> v = std::get<Grid<float>>(read_volume(dir / "s.nrrd").grid);
  v.geom.origin = {10, -20, 5};
  v.geom.spacing = {0.8, 0.8, 1.5};
  write_volume(dir / "p.nrrd", v);
  UvwVolume uvw = read_uvw(dir / "s.uvw.nrrd");
  uvw.geom = v.geom;
  write_uvw(dir / "p.uvw.nrrd", uvw);
  uvw.geom.origin[2] += 3 * 1.5;
  write_uvw(dir / "moved.uvw.nrrd", uvw);
  const auto render = [&](const std::string& uvw_name) {
    json scene = json::parse(R"({"size": [32, 32],
      "transfer_function": [{"value": 400, "rgba": [1, 1, 1, 0]}, {"value": 600, "rgba": [1, 1, 1, 1]}],
      "texture_layers": [{"range": [400, 5000], "texture": "checker", "effect": ["color"]}]})");
    scene["volume"] = "p.nrrd";
    scene["uvw"] = uvw_name;
    test::write_file(dir / "scene.json", scene.dump());
    return test::run_cli("render " + quoted(dir / "scene.json") + " -o " + quoted(dir / "out.png"));
  };
  const auto same = render("p.uvw.nrrd");
  EXPECT_EQ(same.exit_code, 0) << same.err;
  EXPECT_EQ(same.err.find("warning"), std::string::npos) << same.err;
  const auto moved = render("moved.uvw.nrrd");
  EXPECT_EQ(moved.exit_code, 0) << moved.err;
  EXPECT_NE(moved.err.find("warning: " + (dir / "scene.json").string() + ": uvw " +
                           (dir / "moved.uvw.nrrd").string() + ": its grid lies up to 4.5 mm"),
            std::string::npos)
      << moved.err;
  EXPECT_NE(moved.err.find("(3 voxels)"), std::string::npos) << moved.err;
  EXPECT_TRUE(std::filesystem::exists(dir / "out.png"));
}

TEST(StarterScene, TheHazeShowsWhatIsBeneathAThinShellAsAThickOne) {
  // A ray straight through the outer shell keeps about 70 % of what lies beneath, whatever the
  // shell's thickness (the tooth's 2 voxels of enamel, the scalp's 8), within the clamps.
  for (const double t : {2.0, 4.0, 8.0, 16.0}) {
    const double a = starter_haze_alpha(t);
    EXPECT_NEAR(std::pow(1 - a, t), 0.7, 1e-9) << t;
  }
  EXPECT_DOUBLE_EQ(starter_haze_alpha(0), starter_haze_alpha(1));  // no layer: one voxel
  EXPECT_DOUBLE_EQ(starter_haze_alpha(1000), 0.02);
  // The checker lies on the outer shell, above the outermost layer's w.
  EXPECT_DOUBLE_EQ(starter_checker_w0(0.5), 0.95);
  EXPECT_GT(starter_checker_w0(0.9516), 0.9516);
  EXPECT_LT(starter_checker_w0(0.9516), 1);
}

TEST(StarterScene, TheCameraFramesTheObjectAllRoundAndFacesAKnownFront) {
  // A small object off the volume's centre: the camera looks at its centre and every corner of
  // its box stays inside the picture whatever the azimuth (a turntable, the viewer's orbit).
  Geometry g;
  g.dims = {100, 80, 60};
  g.spacing = {1, 1, 2};
  const auto box = display_box(g, {10, 40, 30}, {29, 59, 44});
  // Model space: the box centred at 0, longest side 1 (x: 100 mm of 120 for z).
  EXPECT_NEAR(box[0][0], (10.0 / 100 - 0.5) * 100 / 120, 1e-6);
  EXPECT_NEAR(box[1][2], (45.0 / 60 - 0.5) * 1.0, 1e-6);
  for (const bool anatomical : {false, true}) {
    const Camera c = framing_camera(box, anatomical);
    for (std::size_t a = 0; a < 3; ++a)
      EXPECT_NEAR(c.target[a], 0.5f * (box[0][a] + box[1][a]), 1e-6);
    EXPECT_LT(c.distance, Camera{}.distance / 2) << "a small object is seen from close by";
    for (int step = 0; step < 72; ++step) {
      Camera turned = c;
      turned.azimuth_deg += 5.0f * float(step);
      const CameraBasis b = camera_basis(turned);
      const float t = std::tan(0.5f * turned.fov_deg * 3.14159265f / 180) * 1.0001f;
      for (int k = 0; k < 8; ++k) {
        float rel[3], x = 0, y = 0, z = 0;
        for (std::size_t a = 0; a < 3; ++a) {
          rel[a] = box[std::size_t(k >> a & 1)][a] - b.eye[a];
          x += rel[a] * b.right[a];
          y += rel[a] * b.up[a];
          z += rel[a] * b.forward[a];
        }
        ASSERT_GT(z, 0);
        EXPECT_LE(std::abs(x) / z, t) << step << " " << k;
        EXPECT_LE(std::abs(y) / z, t) << step << " " << k;
      }
    }
    // LPS: the patient's front is -y; the default's angles where the front is unknown.
    const CameraBasis b = camera_basis(c);
    if (anatomical)
      EXPECT_LT(b.eye[1] - c.target[1], -0.5f * c.distance);
    else
      EXPECT_EQ(c.azimuth_deg, Camera{}.azimuth_deg);
  }
  // A grid stored sagittally: its box is turned as the renderer turns the grid.
  Geometry sag = g;
  sag.direction = {0, 0, -1, 1, 0, 0, 0, -1, 0};
  const auto turned = display_box(sag, {0, 0, 0}, {99, 79, 29});
  // Shown x is the third axis reversed (60 voxels of 2 mm, the lower half), y the first, z the
  // second reversed.
  EXPECT_NEAR(turned[0][0], 0.0, 1e-6);
  EXPECT_NEAR(turned[1][0], 0.5, 1e-6);
  EXPECT_NEAR(turned[1][1] - turned[0][1], 100.0 / 120, 1e-6);
}

/// Pixels of `img` that differ from the (black) background, and how many of them lie on the
/// picture's border.
struct Coverage {
  int x0 = 1 << 30, x1 = -1, y0 = 1 << 30, y1 = -1, on_border = 0;
};
Coverage coverage(const Image& img) {
  Coverage c;
  for (int y = 0; y < img.height; ++y)
    for (int x = 0; x < img.width; ++x) {
      const auto* p = img.at(x, y);
      if (p[0] + p[1] + p[2] < 30) continue;
      c.x0 = std::min(c.x0, x);
      c.x1 = std::max(c.x1, x);
      c.y0 = std::min(c.y0, y);
      c.y1 = std::max(c.y1, y);
      c.on_border += x == 0 || y == 0 || x == img.width - 1 || y == img.height - 1 ? 1 : 0;
    }
  return c;
}

// A hand-written scene that gives no camera distance or target: the camera looks at what the
// transfer function shows and frames it all round, tightly (the old fixed distance of 2.2 showed
// a small object small and off-centre, and cropped a large one).  What the scene gives is kept.
TEST(Scene, ACameraWithoutDistanceOrTargetFramesWhatIsVisibleAllRound) {
  // A block of 20 x 12 x 30 voxels off the centre of a 64^3 volume (values 0 and 1000), and a
  // faint haze below the transfer function's threshold, which must not count.
  Grid<float> v;
  v.geom.dims = {64, 64, 64};
  v.data.assign(64 * 64 * 64, 100.0f);
  for (int z = 20; z < 50; ++z)
    for (int y = 8; y < 20; ++y)
      for (int x = 40; x < 60; ++x) v(x, y, z) = 1000;
  json j = minimal();
  j.erase("texture_layers");
  j.erase("uvw");
  j["size"] = {96, 64};
  j["background"] = {0, 0, 0, 1};
  j["light"] = {{"ambient", 0.6}};
  Renderer r;
  r.set_volume(v);
  for (const bool ortho : {false, true}) {
    j["camera"] = {{"ortho", ortho}, {"elevation", 25}};
    Scene s = parse_scene(j, "scene.json", ".");
    EXPECT_TRUE(s.frame_distance && s.frame_target);
    frame_camera(s, v);
    // The block's centre, in model space (the box centred at 0, side 1).
    EXPECT_NEAR(s.settings.camera.target[0], 50.0f / 64 - 0.5f, 0.03f);
    EXPECT_NEAR(s.settings.camera.target[1], 14.0f / 64 - 0.5f, 0.03f);
    EXPECT_NEAR(s.settings.camera.target[2], 35.0f / 64 - 0.5f, 0.03f);
    int widest = 0, tallest = 0;
    for (int step = 0; step < 12; ++step) {
      RenderSettings turned = s.settings;
      turned.camera.azimuth_deg += 30.0f * float(step);
      const Coverage c = coverage(r.render(turned).color);
      ASSERT_GE(c.x1, 0) << "the block is out of the picture at step " << step;
      EXPECT_EQ(c.on_border, 0) << "cropped at azimuth step " << step << (ortho ? " (ortho)" : "");
      widest = std::max(widest, c.x1 - c.x0 + 1);
      tallest = std::max(tallest, c.y1 - c.y0 + 1);
    }
    // Tight: at some azimuth the block spans most of the picture's width or height.
    EXPECT_TRUE(widest > 96 * 6 / 10 || tallest > 64 * 7 / 10) << widest << " x " << tallest;
  }
  // Given values stay.
  j["camera"] = {{"distance", 3.5}, {"target", {0.1, 0.0, 0.0}}};
  Scene given = parse_scene(j, "scene.json", ".");
  frame_camera(given, v);
  EXPECT_FLOAT_EQ(given.settings.camera.distance, 3.5f);
  EXPECT_FLOAT_EQ(given.settings.camera.target[0], 0.1f);
  // Only the distance given: the target is still the block's.
  j["camera"] = {{"distance", 3.5}};
  Scene half = parse_scene(j, "scene.json", ".");
  frame_camera(half, v);
  EXPECT_FLOAT_EQ(half.settings.camera.distance, 3.5f);
  EXPECT_NEAR(half.settings.camera.target[0], 50.0f / 64 - 0.5f, 0.03f);
}

}  // namespace
}  // namespace strata::render
