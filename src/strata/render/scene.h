#pragma once
// Scene files: JSON describing what to render (volume, uvw, camera, transfer function, texture
// transfer function with effects, light, background, output size).  Every error is an InputError
// "<scene file>: <key path>: <reason>", e.g.
//   scene.json: texture_layers[1].effect: unknown effect "bumpy"
// Unknown keys are errors too, so that a typo does not silently fall back to a default.
// The format is documented in docs/render.md.
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "strata/render/image.h"
#include "strata/render/settings.h"
#include "strata/render/uvw.h"
#include "strata/volume/phantom.h"

namespace strata::render {

struct VolumeSource {
  std::filesystem::path path;          ///< a volume file, or empty for a phantom
  std::optional<PhantomKind> phantom;  ///< generated in memory
  int size = 64;                       ///< phantom size
};

struct UvwSource {
  std::filesystem::path path;           ///< a uvw NRRD (write_uvw), or empty
  std::optional<PhantomKind> analytic;  ///< analytic_uvw of this phantom kind
  int size = 0;                         ///< analytic: 0 = the volume's size
};

/// A texture of the 2D array: a built-in procedural name or an image file.
struct TextureSource {
  std::string procedural;
  std::filesystem::path path;
  bool operator==(const TextureSource&) const = default;
};

struct Scene {
  VolumeSource volume;
  std::optional<UvwSource> uvw;
  std::vector<TextureSource> textures;  ///< TextureLayer::texture indexes this
  int texture_size = 256;
  RenderSettings settings;
};

/// Parses a scene; `name` prefixes errors, relative paths are resolved against `base_dir`.
Scene parse_scene(const nlohmann::json& j, const std::string& name,
                  const std::filesystem::path& base_dir);
/// Reads and parses a scene file.
Scene load_scene(const std::filesystem::path& path);

/// The scene's data in memory: the volume as float, the uvw volume, the textures.
struct SceneData {
  Grid<float> volume;
  std::optional<UvwVolume> uvw;
  std::vector<Image> textures;
};
SceneData load_scene_data(const Scene& scene);

/// A built-in scene for a phantom: its analytic uvw (sphere, onion, cylinder), a brick texture
/// with color and bump mapping on the outer layer.
Scene phantom_scene(PhantomKind kind, int size);

}  // namespace strata::render
