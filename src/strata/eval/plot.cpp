#include "strata/eval/plot.h"

#include <algorithm>
#include <cmath>

namespace strata::eval {

namespace {

void blend(render::Image& img, int x, int y, const Rgb& c, double alpha) {
  if (x < 0 || y < 0 || x >= img.width || y >= img.height) return;
  std::uint8_t* p = img.at(x, y);
  for (int k = 0; k < 3; ++k)
    p[k] = std::uint8_t(std::lround((1 - alpha) * double(p[k]) + alpha * double(c[k])));
}

void line(render::Image& img, double xa, double ya, double xb, double yb, const Rgb& c) {
  const int steps = int(std::ceil(std::max(std::abs(xb - xa), std::abs(yb - ya)))) + 1;
  for (int s = 0; s <= steps; ++s) {
    const double t = double(s) / double(steps);
    const int x = int(std::lround(xa + t * (xb - xa))), y = int(std::lround(ya + t * (yb - ya)));
    for (int dy = 0; dy <= 1; ++dy)
      for (int dx = 0; dx <= 1; ++dx) blend(img, x + dx, y + dy, c, 1.0);
  }
}

}  // namespace

Rgb rainbow(double t) {
  t = std::clamp(std::isfinite(t) ? t : 0.0, 0.0, 1.0);
  // Hue from 0 (red) to 240 degrees (blue).
  const double h = t * 4.0;
  const int seg = std::min(3, int(h));
  const double f = h - seg;
  double r = 0, g = 0, b = 0;
  switch (seg) {
    case 0:
      r = 1, g = f;
      break;
    case 1:
      r = 1 - f, g = 1;
      break;
    case 2:
      g = 1, b = f;
      break;
    default:
      g = 1 - f, b = 1;
      break;
  }
  return {std::uint8_t(std::lround(255 * r)), std::uint8_t(std::lround(255 * g)),
          std::uint8_t(std::lround(255 * b))};
}

render::Image line_plot(const std::vector<Series>& series, double x0, double x1, double y0,
                        double y1, int width, int height) {
  render::Image img{width, height, std::vector<std::uint8_t>(std::size_t(width) * height * 4, 255)};
  const int m = 20;
  const double pw = width - 2 * m, ph = height - 2 * m;
  auto px = [&](double x) { return m + (x - x0) / (x1 - x0) * pw; };
  auto py = [&](double y) { return height - m - (y - y0) / (y1 - y0) * ph; };
  for (int g = 0; g <= 10; ++g) {
    const Rgb grid = g == 0 || g == 10 ? Rgb{0, 0, 0} : Rgb{225, 225, 225};
    line(img, m + g * pw / 10, m, m + g * pw / 10, height - m, grid);
    line(img, m, m + g * ph / 10, width - m, m + g * ph / 10, grid);
  }
  for (const auto& s : series) {
    if (!s.err.empty())
      for (std::size_t i = 0; i + 1 < s.x.size(); ++i)
        for (int x = int(px(s.x[i])); x <= int(px(s.x[i + 1])); ++x) {
          const double t = (x - px(s.x[i])) / std::max(1e-9, px(s.x[i + 1]) - px(s.x[i]));
          const double yc = s.y[i] + t * (s.y[i + 1] - s.y[i]);
          const double e = s.err[i] + t * (s.err[i + 1] - s.err[i]);
          for (int y = int(py(yc + e)); y <= int(py(yc - e)); ++y)
            if (y > m && y < height - m) blend(img, x, y, s.color, 0.15);
        }
    for (std::size_t i = 0; i + 1 < s.x.size(); ++i)
      line(img, px(s.x[i]), py(s.y[i]), px(s.x[i + 1]), py(s.y[i + 1]), s.color);
  }
  return img;
}

render::Image slice_image(const std::vector<float>& field, const Index3& dims, int axis,
                          std::int64_t index, int scale) {
  const int a = axis == 0 ? 1 : 0, b = axis == 2 ? 1 : 2;
  const int w = int(dims[a]) * scale, h = int(dims[b]) * scale;
  render::Image img{w, h, std::vector<std::uint8_t>(std::size_t(w) * h * 4, 255)};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      Index3 q;
      q[axis] = index;
      q[a] = x / scale;
      q[b] = dims[b] - 1 - y / scale;
      const float v = field[std::size_t(q[0] + dims[0] * (q[1] + dims[1] * q[2]))];
      const Rgb c = std::isfinite(v) ? rainbow(v) : Rgb{0, 0, 0};
      std::uint8_t* p = img.at(x, y);
      p[0] = c[0], p[1] = c[1], p[2] = c[2], p[3] = 255;
    }
  return img;
}

}  // namespace strata::eval
