#pragma once
// Text for labels (Fig. 14), rasterized with FreeType into a coverage bitmap that paint.cpp maps
// onto a layer's <u,v> at the picked point.
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace strata::render {

/// One line of text: 8-bit coverage, row 0 at the top, tight around the ink plus one pixel.
struct TextBitmap {
  int width = 0, height = 0;
  std::vector<std::uint8_t> coverage;
  std::uint8_t at(int x, int y) const {
    return coverage[std::size_t(y) * std::size_t(width) + std::size_t(x)];
  }
};

/// The label font: $STRATA_FONT if set, else DejaVu Sans (Debian's fonts-dejavu-core).
/// InputError naming the path and the package when it is missing.
std::filesystem::path label_font();

/// `text` (UTF-8, one line) at `pixel_height` pixels per em; InputError for an empty text or a
/// font FreeType cannot open.
TextBitmap rasterize_text(const std::string& text, int pixel_height);

}  // namespace strata::render
