#include "strata/render/image.h"

#include <stb_image.h>
#include <stb_image_write.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <memory>

#include "strata/util/atomic_file.h"
#include "strata/util/error.h"

namespace strata::render {

Image load_image(const std::filesystem::path& path) {
  int w = 0, h = 0, n = 0;
  std::unique_ptr<stbi_uc, void (*)(void*)> data(stbi_load(path.c_str(), &w, &h, &n, 4),
                                                 stbi_image_free);
  if (!data) {
    // stb_image's reasons are terse ("outofdata"): say what they mean, keep them for reference.
    const std::string why = stbi_failure_reason() ? stbi_failure_reason() : "unknown";
    std::string what = "corrupt or of a kind stb_image does not read";
    if (why == "can't fopen")
      what = "cannot open the file";
    else if (why == "unknown image type")
      what = "not a PNG, JPEG, BMP, TGA, GIF, PSD, HDR, PIC or PNM image, or a corrupt one";
    else if (why == "outofdata")
      what = "the file ends before the image does (truncated or corrupt)";
    throw InputError(path.string(), "cannot read image: " + what + " (stb_image: " + why + ")");
  }
  Image img{w, h, {}};
  img.rgba.assign(data.get(), data.get() + std::size_t(w) * std::size_t(h) * 4);
  return img;
}

void write_png(const std::filesystem::path& path, const Image& img) {
  write_atomically(path, [&](const std::filesystem::path& tmp) {
    errno = 0;
    if (!stbi_write_png(tmp.c_str(), img.width, img.height, 4, img.rgba.data(), img.width * 4))
      throw InputError(path.string(), std::string("cannot write PNG: ") +
                                          (errno ? std::strerror(errno) : "out of memory?"));
  });
}

Image resize(const Image& img, int width, int height) {
  if (img.width == width && img.height == height) return img;
  Image out{width, height, std::vector<std::uint8_t>(std::size_t(width) * std::size_t(height) * 4)};
  for (int y = 0; y < height; ++y)
    for (int x = 0; x < width; ++x) {
      const float sx = std::clamp((float(x) + 0.5f) * float(img.width) / float(width) - 0.5f, 0.0f,
                                  float(img.width - 1));
      const float sy = std::clamp((float(y) + 0.5f) * float(img.height) / float(height) - 0.5f,
                                  0.0f, float(img.height - 1));
      const int x0 = int(sx), y0 = int(sy);
      const int x1 = std::min(x0 + 1, img.width - 1), y1 = std::min(y0 + 1, img.height - 1);
      const float fx = sx - float(x0), fy = sy - float(y0);
      for (int c = 0; c < 4; ++c) {
        const float v = (1 - fy) * ((1 - fx) * img.at(x0, y0)[c] + fx * img.at(x1, y0)[c]) +
                        fy * ((1 - fx) * img.at(x0, y1)[c] + fx * img.at(x1, y1)[c]);
        out.at(x, y)[c] = std::uint8_t(std::lround(v));
      }
    }
  return out;
}

}  // namespace strata::render
