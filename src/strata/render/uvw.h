#pragma once
// The parametrization volume the renderer textures with: per voxel float u, v, w in [0, 1] and
// valid in {0, 1} (the layout of strata::ParamVolume, step 5's output).
#include <array>
#include <filesystem>
#include <vector>

#include "strata/volume/grid.h"

namespace strata {
struct ParamVolume;
}

namespace strata::render {

struct UvwVolume {
  Geometry geom;
  std::vector<std::array<float, 4>> data;  ///< u, v, w, valid; x fastest, like Grid
  const std::array<float, 4>& operator()(std::int64_t i, std::int64_t j, std::int64_t k) const {
    return data[geom.linear(i, j, k)];
  }
};

/// Writes the parametrization file of `strata parametrize` (param_io.h: gzip NRRD, 4 float
/// components u, v, w, valid); temporary file then rename.
void write_uvw(const std::filesystem::path& path, const UvwVolume& uvw);
/// The pipeline's parametrization (parametrize.h) as the renderer takes it.
UvwVolume to_uvw(const ParamVolume& p);
/// Reads a parametrization file (`strata parametrize`'s or write_uvw's); InputError otherwise.
UvwVolume read_uvw(const std::filesystem::path& path);

}  // namespace strata::render
