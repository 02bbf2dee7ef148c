// Strata as a library: the onion phantom's three nested spheres, parametrized through the five
// steps with the middle sphere as a layer of interest, its uvw written as a NRRD, and the outer
// sphere drawn with a checker by the headless ray caster.  Prints the layer's w and the
// parametrization's flipped fraction.
#include <filesystem>
#include <iostream>

#include "strata/param/pipeline.h"
#include "strata/render/image.h"
#include "strata/render/renderer.h"
#include "strata/render/textures.h"
#include "strata/render/uvw.h"
#include "strata/util/error.h"
#include "strata/volume/classify.h"
#include "strata/volume/phantom.h"
#include "strata/volume/topology.h"

namespace fs = std::filesystem;

int main(int argc, char** argv) try {
  if (argc != 2) {
    std::cerr << "usage: onion_example OUT_DIR\n";
    return 2;
  }
  const fs::path out = argv[1];
  fs::create_directories(out);

  // The phantom's intensities: 1000 in the outer shell, 2000 in the middle one, 3000 inside.
  strata::Phantom ph = strata::make_phantom(strata::PhantomKind::onion, {.size = 48});
  const strata::Volume v{ph.volume};
  const strata::MaskOptions clean{.largest = true, .fill_cavities = true};
  strata::Mask outer =
      strata::clean_mask(strata::classify(v, strata::parse_spec("iso:500")), clean);
  strata::require_genus0(strata::analyze_topology(outer), "onion");
  std::vector<strata::LayerOfInterest> layers;
  layers.push_back({"iso:1500",
                    strata::clean_mask(strata::classify(v, strata::parse_spec("iso:1500")), clean),
                    {}});

  const strata::PipelineResult r = strata::parametrize_volume(outer, layers);
  const strata::render::UvwVolume uvw = strata::render::to_uvw(r.param);
  strata::render::write_uvw(out / "onion.uvw.nrrd", uvw);

  strata::render::Renderer renderer;
  renderer.set_volume(ph.volume);
  renderer.set_uvw(uvw);
  renderer.set_textures({*strata::render::procedural_texture("checker", 256)});
  strata::render::RenderSettings s;
  s.width = s.height = 256;
  s.tf.points = {{400, {0.9f, 0.85f, 0.8f, 0}}, {600, {0.9f, 0.85f, 0.8f, 1}}};
  strata::render::TextureLayer skin;
  skin.value_lo = 400;
  skin.value_hi = 1e9f;
  skin.scale_u = skin.scale_v = 4;
  s.layers.push_back(skin);
  strata::render::write_png(out / "onion.png", renderer.render(s, /*picking=*/false).color);

  std::cout << "layer " << r.param.layers.at(0).name << ": w " << r.param.layers.at(0).w
            << ", flipped " << 100 * r.param.quality.flipped_fraction << " %\n";
  return 0;
} catch (const strata::InputError& e) {
  std::cerr << "onion_example: " << e.what() << "\n";
  return 2;
}
