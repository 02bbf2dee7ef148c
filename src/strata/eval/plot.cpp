#include "strata/eval/plot.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

#include "strata/render/annotation.h"
#include "strata/util/error.h"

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

/// `s` in `c` at `size` pixels per em, its box's point (ax, ay) (0 left/top, 1 right/bottom) at
/// (x, y); `vertical`: turned a quarter counter-clockwise, reading upwards.
void draw_text(render::Image& img, const std::string& s, int size, double x, double y, double ax,
               double ay, const Rgb& c, bool vertical = false) {
  if (s.empty()) return;
  const render::TextBitmap t = render::rasterize_text(s, size);
  const int w = vertical ? t.height : t.width, h = vertical ? t.width : t.height;
  const int x0 = int(std::lround(x - ax * w)), y0 = int(std::lround(y - ay * h));
  for (int j = 0; j < h; ++j)
    for (int i = 0; i < w; ++i) {
      const std::uint8_t a = vertical ? t.at(t.width - 1 - j, i) : t.at(i, j);
      if (a) blend(img, x0 + i, y0 + j, c, a / 255.0);
    }
}

}  // namespace

void caption_image(render::Image& img, const std::string& text) {
  try {
    draw_text(img, text, 14, 6, 5, 0, 0, Rgb{20, 20, 20});
  } catch (const InputError&) {
    // No label font: the picture without its words (index.md names it).
  }
}

double nice_ceiling(double v) {
  if (!(v > 0) || !std::isfinite(v)) return 1;
  const double p = std::pow(10.0, std::floor(std::log10(v)));
  for (const double m : {1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0})
    if (m * p >= v * (1 - 1e-9)) return m * p;
  return 10 * p;
}

namespace {

std::string tick(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", std::abs(v) < 1e-12 ? 0.0 : v);
  return buf;
}

}  // namespace

PlotArea plot_area(const PlotText& text, int width, int height) {
  return {text.y.empty() ? 52 : 70, width - 16, text.title.empty() ? 16 : 36,
          height - (text.x.empty() ? 30 : 50)};
}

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
                        double y1, const PlotText& text, int width, int height) {
  render::Image img{width, height, std::vector<std::uint8_t>(std::size_t(width) * height * 4, 255)};
  const PlotArea a = plot_area(text, width, height);
  const double pw = a.right - a.left, ph = a.bottom - a.top;
  auto px = [&](double x) { return a.left + (x - x0) / (x1 - x0) * pw; };
  auto py = [&](double y) { return a.bottom - (y - y0) / (y1 - y0) * ph; };
  for (int g = 0; g <= 10; ++g) {
    const Rgb grid = g == 0 || g == 10 ? Rgb{0, 0, 0} : Rgb{225, 225, 225};
    line(img, a.left + g * pw / 10, a.top, a.left + g * pw / 10, a.bottom, grid);
    line(img, a.left, a.top + g * ph / 10, a.right, a.top + g * ph / 10, grid);
  }
  for (const auto& s : series) {
    if (!s.err.empty())
      for (std::size_t i = 0; i + 1 < s.x.size(); ++i)
        for (int x = int(px(s.x[i])); x <= int(px(s.x[i + 1])); ++x) {
          const double t = (x - px(s.x[i])) / std::max(1e-9, px(s.x[i + 1]) - px(s.x[i]));
          const double yc = s.y[i] + t * (s.y[i + 1] - s.y[i]);
          const double e = s.err[i] + t * (s.err[i + 1] - s.err[i]);
          for (int y = int(py(yc + e)); y <= int(py(yc - e)); ++y)
            if (y > a.top && y < a.bottom) blend(img, x, y, s.color, 0.15);
        }
    for (std::size_t i = 0; i + 1 < s.x.size(); ++i)
      line(img, px(s.x[i]), py(s.y[i]), px(s.x[i + 1]), py(s.y[i + 1]), s.color);
  }
  try {
    const Rgb ink{40, 40, 40};
    for (int g = 0; g <= 10; g += 2) {
      draw_text(img, tick(x0 + (x1 - x0) * g / 10), 13, px(x0 + (x1 - x0) * g / 10), a.bottom + 5,
                0.5, 0, ink);
      draw_text(img, tick(y0 + (y1 - y0) * g / 10), 13, a.left - 6, py(y0 + (y1 - y0) * g / 10), 1,
                0.5, ink);
    }
    draw_text(img, text.x, 15, (a.left + a.right) / 2.0, height - 6, 0.5, 1, ink);
    draw_text(img, text.y, 15, 6, (a.top + a.bottom) / 2.0, 0, 0.5, ink, true);
    draw_text(img, text.title, 16, (a.left + a.right) / 2.0, 8, 0.5, 0, ink);
    // The legend: a short line in the series' colour and its name, on white, in the corner
    // of the plot that the curves cross least (top right when there is a tie).
    std::vector<render::TextBitmap> names;
    int box_w = 0, box_h = 4;
    for (const auto& s : series) {
      if (s.name.empty()) continue;
      names.push_back(render::rasterize_text(s.name, 13));
      box_w = std::max(box_w, names.back().width + 40);
      box_h += names.back().height + 6;
    }
    if (!names.empty()) {
      struct Corner {
        int x, y;
      };
      const Corner corners[] = {{int(a.right) - 6 - box_w, int(a.top) + 4},
                                {int(a.left) + 6, int(a.top) + 4},
                                {int(a.right) - 6 - box_w, int(a.bottom) - 4 - box_h},
                                {int(a.left) + 6, int(a.bottom) - 4 - box_h}};
      auto crossings = [&](const Corner& c) {
        int n = 0;
        for (const auto& s : series)
          for (std::size_t i = 0; i + 1 < s.x.size(); ++i)
            for (int k = 0; k < 16; ++k) {  // points along each segment, in pixels
              const double t = k / 16.0;
              const double x = px(s.x[i] + t * (s.x[i + 1] - s.x[i]));
              const double y = py(s.y[i] + t * (s.y[i + 1] - s.y[i]));
              n += x >= c.x && x <= c.x + box_w && y >= c.y && y <= c.y + box_h ? 1 : 0;
            }
        return n;
      };
      const Corner* best = &corners[0];
      for (const Corner& c : corners)
        if (crossings(c) < crossings(*best)) best = &c;
      for (int y = best->y; y <= best->y + box_h; ++y)
        for (int x = best->x; x <= best->x + box_w; ++x) blend(img, x, y, {255, 255, 255}, 0.9);
      int row = best->y + 4;
      std::size_t k = 0;
      for (const auto& s : series) {
        if (s.name.empty()) continue;
        const render::TextBitmap& t = names[k++];
        const double mid = row + t.height / 2.0 - 1;
        line(img, best->x + 6, mid, best->x + 28, mid, s.color);
        draw_text(img, s.name, 13, best->x + 34, row, 0, 0, ink);
        row += t.height + 6;
      }
    }
  } catch (const InputError&) {
    // No label font (fonts-dejavu-core missing, or $STRATA_FONT wrong): the plot without words.
  }
  return img;
}

render::Image slice_image(const std::vector<float>& field, const Index3& dims,
                          const std::array<double, 3>& spacing, int axis, std::int64_t index,
                          const std::string& quantity, int long_side) {
  const int a = axis == 0 ? 1 : 0, b = axis == 2 ? 1 : 2;
  const double ea = double(dims[a]) * spacing[a], eb = double(dims[b]) * spacing[b];
  const double px = std::max(ea, eb) / double(std::max(1, long_side));  // physical size of a pixel
  const int w = std::max(1, int(std::lround(ea / px))), h = std::max(1, int(std::lround(eb / px)));
  constexpr int bar = 34;  // the colour bar and its words below the slice
  render::Image img{w, h + bar, std::vector<std::uint8_t>(std::size_t(w) * (h + bar) * 4, 255)};
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x) {
      Index3 q;
      q[axis] = index;
      q[a] = std::min<std::int64_t>(dims[a] - 1, std::int64_t((x + 0.5) * px / spacing[a]));
      q[b] = dims[b] - 1 -
             std::min<std::int64_t>(dims[b] - 1, std::int64_t((y + 0.5) * px / spacing[b]));
      const float v = field[std::size_t(q[0] + dims[0] * (q[1] + dims[1] * q[2]))];
      const Rgb c = std::isfinite(v) ? rainbow(v) : Rgb{0, 0, 0};
      std::uint8_t* p = img.at(x, y);
      p[0] = c[0], p[1] = c[1], p[2] = c[2], p[3] = 255;
    }
  // The bar: 0 to 1 over the middle of the width.
  const int x0 = w / 6, x1 = w - w / 6, y0 = h + 4, y1 = h + 14;
  for (int y = y0; y < y1; ++y)
    for (int x = x0; x < x1; ++x) {
      const Rgb c = rainbow(double(x - x0) / double(std::max(1, x1 - x0 - 1)));
      std::uint8_t* p = img.at(x, y);
      p[0] = c[0], p[1] = c[1], p[2] = c[2];
    }
  try {
    const Rgb ink{20, 20, 20};
    draw_text(img, quantity + " = 0", 12, x0, y1 + 2, 0.5, 0, ink);
    draw_text(img, "1", 12, x1, y1 + 2, 0.5, 0, ink);
  } catch (const InputError&) {
    // No label font: the bar without its words (the report's caption gives the map).
  }
  return img;
}

}  // namespace strata::eval

namespace strata::eval {

render::Image checker_render(const std::vector<Vec3>& points,
                             const std::vector<std::array<double, 2>>& uv,
                             const std::vector<std::array<std::int32_t, 3>>& triangles,
                             const std::vector<bool>& draw, double azimuth_deg,
                             double elevation_deg, int size, int checks) {
  render::Image img{size, size, std::vector<std::uint8_t>(std::size_t(size) * size * 4, 255)};
  if (points.empty()) return img;
  const double az = azimuth_deg * std::numbers::pi / 180,
               el = elevation_deg * std::numbers::pi / 180;
  // View basis: looking along -eye, z up.
  const Vec3 eye{std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el)};
  Vec3 right{-std::sin(az), std::cos(az), 0};
  const Vec3 up{eye[1] * right[2] - eye[2] * right[1], eye[2] * right[0] - eye[0] * right[2],
                eye[0] * right[1] - eye[1] * right[0]};
  std::vector<Vec3> q(points.size());
  double lo[2] = {1e300, 1e300}, hi[2] = {-1e300, -1e300};
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Vec3& p = points[i];
    q[i] = {p[0] * right[0] + p[1] * right[1] + p[2] * right[2],
            p[0] * up[0] + p[1] * up[1] + p[2] * up[2],
            p[0] * eye[0] + p[1] * eye[1] + p[2] * eye[2]};
    for (int a = 0; a < 2; ++a) lo[a] = std::min(lo[a], q[i][a]), hi[a] = std::max(hi[a], q[i][a]);
  }
  const double scale = 0.92 * size / std::max({hi[0] - lo[0], hi[1] - lo[1], 1e-9});
  for (auto& p : q) {
    p[0] = 0.5 * size + (p[0] - 0.5 * (lo[0] + hi[0])) * scale;
    p[1] = 0.5 * size - (p[1] - 0.5 * (lo[1] + hi[1])) * scale;
  }
  // Flipped triangles (signed uv area against the map's overall orientation, as sander_stretch
  // counts them) are drawn red, so that the folds show where they are.
  auto uv_area = [&](const std::array<std::int32_t, 3>& f) {
    const auto &a = uv[f[0]], &b = uv[f[1]], &c = uv[f[2]];
    return (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
  };
  double total = 0;
  for (std::size_t t = 0; t < triangles.size(); ++t)
    if (draw[t]) total += uv_area(triangles[t]);
  const double orientation = total < 0 ? -1.0 : 1.0;
  std::vector<double> depth(std::size_t(size) * size, -1e300);
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    const auto& f = triangles[t];
    const bool flipped = draw[t] && orientation * uv_area(f) <= 0;
    const Vec3 &a = q[f[0]], &b = q[f[1]], &c = q[f[2]];
    // Facing: the world normal against the view direction.
    const Vec3 &A = points[f[0]], &B = points[f[1]], &C = points[f[2]];
    const Vec3 e1{B[0] - A[0], B[1] - A[1], B[2] - A[2]}, e2{C[0] - A[0], C[1] - A[1], C[2] - A[2]};
    const Vec3 n{e1[1] * e2[2] - e1[2] * e2[1], e1[2] * e2[0] - e1[0] * e2[2],
                 e1[0] * e2[1] - e1[1] * e2[0]};
    const double nn = std::sqrt(n[0] * n[0] + n[1] * n[1] + n[2] * n[2]);
    if (nn <= 0) continue;
    const double shade = 0.35 + 0.65 * std::abs(n[0] * eye[0] + n[1] * eye[1] + n[2] * eye[2]) / nn;
    const double det = (b[0] - a[0]) * (c[1] - a[1]) - (c[0] - a[0]) * (b[1] - a[1]);
    if (std::abs(det) < 1e-12) continue;
    const int x0 = std::max(0, int(std::floor(std::min({a[0], b[0], c[0]}))));
    const int x1 = std::min(size - 1, int(std::ceil(std::max({a[0], b[0], c[0]}))));
    const int y0 = std::max(0, int(std::floor(std::min({a[1], b[1], c[1]}))));
    const int y1 = std::min(size - 1, int(std::ceil(std::max({a[1], b[1], c[1]}))));
    for (int y = y0; y <= y1; ++y)
      for (int x = x0; x <= x1; ++x) {
        const double px = x + 0.5, py = y + 0.5;
        const double l1 = ((b[0] - px) * (c[1] - py) - (c[0] - px) * (b[1] - py)) / det;
        const double l2 = ((c[0] - px) * (a[1] - py) - (a[0] - px) * (c[1] - py)) / det;
        const double l3 = 1 - l1 - l2;
        if (l1 < 0 || l2 < 0 || l3 < 0) continue;
        const double z = l1 * a[2] + l2 * b[2] + l3 * c[2];
        double& d = depth[std::size_t(y) * size + x];
        if (z <= d) continue;
        d = z;
        double g = 0.6;
        Rgb col{160, 160, 160};
        if (flipped) {
          col = Rgb{210, 30, 30};
          g = 1.0;
        } else if (draw[t]) {
          const double u = l1 * uv[f[0]][0] + l2 * uv[f[1]][0] + l3 * uv[f[2]][0];
          const double v = l1 * uv[f[0]][1] + l2 * uv[f[1]][1] + l3 * uv[f[2]][1];
          const bool odd = (int(std::floor(u * checks)) + int(std::floor(v * checks))) & 1;
          col = odd ? Rgb{40, 60, 150} : Rgb{240, 230, 200};
          g = 1.0;
        }
        std::uint8_t* p = img.at(x, y);
        for (int k = 0; k < 3; ++k) p[k] = std::uint8_t(std::lround(col[k] * shade * g));
      }
  }
  return img;
}

}  // namespace strata::eval
