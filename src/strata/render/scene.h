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
#include "strata/render/paint.h"
#include "strata/render/settings.h"
#include "strata/render/uvw.h"
#include "strata/volume/phantom.h"

namespace strata::render {

struct VolumeSource {
  std::filesystem::path path;          ///< a volume file or a DICOM folder; empty: a phantom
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
  /// Key "paint_size": texels per side of each layer's paint overlay (cutaways, brush, labels;
  /// paint.h).  Small labels are as sharp as the texels the surface shows them on: 2048 gives
  /// 16 times the texels of the default 512, for 16 times the memory (16 MiB per overlay
  /// image).  Saved paint images fix it (their size).
  int paint_size = 512;
  RenderSettings settings;
  /// Paint operations in screen space of this scene's camera and size, applied in order on top
  /// of paint_images (key "paint"; paint.h).
  std::vector<PaintOp> paint;
  struct PaintImage {
    int layer = 0;
    std::filesystem::path path;
  };
  /// Saved overlays (key "paint_images"; write_layer_paint's format).
  std::vector<PaintImage> paint_images;
  /// Key "orientation": "patient" (default) turns the volume to the patient's axes before it is
  /// drawn (orient_for_display); "stored" draws the storage order, as scenes did before; three
  /// letters ("LPI") say where the stored axes point, for a file that does not (headsq's third
  /// axis runs towards the feet), and are used instead of the file's directions.
  bool patient_orientation = true;
  /// The camera's distance (its "ortho_height" when orthographic) and its "target" were not
  /// given: frame_camera fills them in from the volume shown.
  bool frame_distance = true, frame_target = true;
  std::optional<Mat3> stored_axes;
  nlohmann::json json;             ///< the parsed document, rewritten by save_scene
  std::filesystem::path base_dir;  ///< what its relative paths are relative to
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
  PaintSet paint;  ///< paint_images read (the "paint" operations need a renderer: apply_paint)
  /// What the files do not say outright: a uvw of the volume's dims whose own grid lies elsewhere
  /// (a parametrization of another scan or crop; its voxels are still taken as the volume's).
  std::vector<std::string> warnings;
};
SceneData load_scene_data(const Scene& scene);

/// Turns the volume and its uvw to the patient's axes: both reordered by the volume's
/// nearest_world_axes (volume/orientation.h, no resampling).  The ray caster's model space is
/// the grid's index space, so this puts the patient's superior up and the patient's left where
/// a viewer expects it (a NIfTI in radiological order is not mirrored, a sagittal series does
/// not lie on its side).  Nothing moves for a volume whose direction is the identity (raw data,
/// the phantoms).  load_scene_data keeps the files' order (--save-uvw writes the uvw as read).
/// `axes`: the direction to turn by instead of the volume's (a scene's three-letter
/// "orientation"); the geometry that comes out keeps every voxel's world position either way.
void orient_for_display(Grid<float>& volume, UvwVolume* uvw, const Mat3* axes = nullptr);
/// As `scene`'s "orientation" says: nothing for "stored", its three letters' axes if given, else
/// the volume's own (what strata render and strata view draw).
inline void orient_for_display(SceneData& d, const Scene& scene) {
  if (scene.patient_orientation)
    orient_for_display(d.volume, d.uvw ? &*d.uvw : nullptr,
                       scene.stored_axes ? &*scene.stored_axes : nullptr);
}

/// Fills in what the scene's camera leaves out, from `shown` (the volume as drawn, after
/// orient_for_display): the target at the centre of what the transfer function makes visible
/// (the voxels at or above the hit threshold, in cells of at most 32 per side), the distance
/// (or orthographic height) at which all of it stays in the picture, with a 4 % margin, at
/// every azimuth of the camera's elevation, so that a turntable or the viewer's orbit does
/// not crop it.  Nothing when the camera gives both, or when nothing is visible.  Paint
/// positions refer to the camera framed.
void frame_camera(Scene& scene, const Grid<float>& shown);

/// A built-in scene for a phantom: its analytic uvw (sphere, onion, cylinder), a brick texture
/// with color and bump mapping on the outer layer.
Scene phantom_scene(PhantomKind kind, int size);

/// Writes the scene to `path` with `settings` (camera, light, transfer function, the layers'
/// textures and effects as edited) and `paint` baked into one PNG per painted layer next to it
/// (NAME.paint<L>.png).  Without `ops` the "paint" operations are dropped, since they are in the
/// images now (strata render --save-scene).  With `ops` (the viewer's) `paint` is what lies
/// under them and the operations are written as "paint", each with its view when it has one,
/// so that reopening the scene can undo them and a text editor can change them.  Paths of the
/// original are rewritten when `path` is in another folder.  Every file is written to a
/// temporary name and renamed.
void save_scene(const std::filesystem::path& path, const Scene& scene,
                const RenderSettings& settings, const PaintSet& paint,
                const std::vector<PaintOp>* ops = nullptr);

}  // namespace strata::render
