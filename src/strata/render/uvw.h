#pragma once
// The parametrization volume the renderer textures with: per voxel float u, v, w in [0, 1] and
// valid in {0, 1} (the layout of strata::ParamVolume, step 5's output).
#include <array>
#include <filesystem>
#include <vector>

#include "strata/volume/grid.h"

namespace strata::render {

struct UvwVolume {
  Geometry geom;
  std::vector<std::array<float, 4>> data;  ///< u, v, w, valid; x fastest, like Grid
  const std::array<float, 4>& operator()(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return data[geom.linear(i, j, k)];
  }
};

/// Writes a 4-component float NRRD (raw, little endian, "kinds: vector domain domain domain"),
/// readable by ParaView and teem; temporary file then rename.
void write_uvw(const std::filesystem::path& path, const UvwVolume& uvw);
/// Reads what write_uvw writes; InputError naming the file otherwise.
UvwVolume read_uvw(const std::filesystem::path& path);

}  // namespace strata::render
