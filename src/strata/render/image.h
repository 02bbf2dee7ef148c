#pragma once
// 8-bit RGBA images (textures in, frames out), read and written through stb_image.
#include <cstdint>
#include <filesystem>
#include <vector>

namespace strata::render {

/// Row 0 is the top row; 4 bytes per pixel.
struct Image {
  int width = 0, height = 0;
  std::vector<std::uint8_t> rgba;
  std::uint8_t* at(int x, int y) {
    return &rgba[4 * (std::size_t(y) * std::size_t(width) + std::size_t(x))];
  }
  const std::uint8_t* at(int x, int y) const {
    return &rgba[4 * (std::size_t(y) * std::size_t(width) + std::size_t(x))];
  }
};

/// Float RGBA image (the first-hit uvw attachment), row 0 at the top.
struct FloatImage {
  int width = 0, height = 0;
  std::vector<float> rgba;
  const float* at(int x, int y) const {
    return &rgba[4 * (std::size_t(y) * std::size_t(width) + std::size_t(x))];
  }
};

/// PNG, JPEG, BMP, TGA...; InputError(path, reason) when the file cannot be read or decoded.
Image load_image(const std::filesystem::path& path);
/// Writes a PNG through a temporary file and a rename.
void write_png(const std::filesystem::path& path, const Image& img);
/// Bilinear resampling (textures of one array share a size).
Image resize(const Image& img, int width, int height);

}  // namespace strata::render
