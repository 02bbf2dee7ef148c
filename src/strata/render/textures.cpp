#include "strata/render/textures.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <numbers>

#include "strata/render/cpu_sampler.h"

namespace strata::render {

namespace {

constexpr double kPi = std::numbers::pi;

double lattice(int x, int y, int period, std::uint32_t seed) {
  const auto px = std::uint32_t((x % period + period) % period),
             py = std::uint32_t((y % period + period) % period);
  return double(hash32(px + hash32(py + hash32(seed))) >> 8) / 16777216.0;
}

/// Tileable value noise on a `period`-cell lattice over the unit square; (x, y) in [0, 1).
double noise(double x, double y, int period, std::uint32_t seed) {
  const double fx = x * period, fy = y * period;
  const int ix = int(std::floor(fx)), iy = int(std::floor(fy));
  double tx = fx - ix, ty = fy - iy;
  tx = tx * tx * (3 - 2 * tx);
  ty = ty * ty * (3 - 2 * ty);
  const double a = lattice(ix, iy, period, seed), b = lattice(ix + 1, iy, period, seed),
               c = lattice(ix, iy + 1, period, seed), d = lattice(ix + 1, iy + 1, period, seed);
  return (1 - ty) * ((1 - tx) * a + tx * b) + ty * ((1 - tx) * c + tx * d);
}

double fbm(double x, double y, int period, std::uint32_t seed) {
  double s = 0, amp = 0.5;
  for (int o = 0; o < 4; ++o, period *= 2, amp *= 0.5) s += amp * noise(x, y, period, seed + o);
  return s / 0.9375;
}

using Rgb = std::array<double, 3>;

Rgb lerp(const Rgb& a, const Rgb& b, double t) {
  return {a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t, a[2] + (b[2] - a[2]) * t};
}

Image paint(int size, const std::function<Rgb(double, double)>& f) {
  Image img{size, size, std::vector<std::uint8_t>(std::size_t(size) * std::size_t(size) * 4)};
  for (int y = 0; y < size; ++y)
    for (int x = 0; x < size; ++x) {
      const Rgb c = f((x + 0.5) / size, (y + 0.5) / size);
      auto* p = img.at(x, y);
      for (int k = 0; k < 3; ++k)
        p[k] = std::uint8_t(std::lround(std::clamp(c[k], 0.0, 1.0) * 255));
      p[3] = 255;
    }
  return img;
}

Rgb checker(double x, double y) {
  const int k = int(x * 8) + int(y * 8);
  return k % 2 ? Rgb{0.15, 0.2, 0.6} : Rgb{0.95, 0.95, 0.9};
}

Rgb brick(double x, double y) {
  const double by = y * 8, bx = x * 4 + (int(by) % 2 ? 0.5 : 0.0);
  const double fx = bx - std::floor(bx), fy = by - std::floor(by);
  if (fx < 0.05 || fy < 0.12) return {0.78, 0.76, 0.7};
  const double n = fbm(x, y, 16, 11);
  return lerp({0.55, 0.18, 0.1}, {0.75, 0.32, 0.2}, n);
}

Rgb grass(double x, double y) {
  // Blades: noise stretched along v, over a mottled green.
  const double blades = noise(x, y * 0.125, 64, 21) * 0.6 + fbm(x, y, 8, 22) * 0.4;
  return lerp({0.12, 0.3, 0.06}, {0.45, 0.75, 0.2}, blades);
}

Rgb wood(double x, double y) {
  const double r = 6 * std::sin(kPi * x) + 0.8 * fbm(x, y, 4, 31) + y * 0.0;
  const double ring = r - std::floor(r);
  return lerp({0.75, 0.53, 0.3}, {0.45, 0.27, 0.12}, std::clamp((ring - 0.3) / 0.4, 0.0, 1.0));
}

Rgb marble(double x, double y) {
  const double v = 0.5 + 0.5 * std::sin(2 * kPi * (x + y) * 2 + 6 * fbm(x, y, 4, 41));
  return lerp({0.32, 0.33, 0.38}, {0.94, 0.93, 0.9}, std::pow(v, 0.6));
}

Rgb leaf(double x, double y) {
  // 4 x 4 leaves: an ellipse per cell with a midrib and side veins.
  const double cx = x * 4 - std::floor(x * 4) - 0.5, cy = y * 4 - std::floor(y * 4) - 0.5;
  const double e = (cx * cx) / 0.16 + (cy * cy) / 0.05;
  if (e > 1) return {0.35, 0.22, 0.1};
  const double vein =
      std::min(std::abs(cy), std::abs(std::fmod(std::abs(cx) * 6 + cy * 4, 1.0) - 0.5) * 0.3);
  const Rgb base = lerp({0.2, 0.45, 0.08}, {0.4, 0.65, 0.15}, fbm(x, y, 16, 51));
  return vein < 0.015 ? Rgb{0.7, 0.8, 0.4} : base;
}

}  // namespace

std::vector<std::string_view> procedural_texture_names() {
  return {"checker", "brick", "grass", "wood", "marble", "leaf"};
}

std::optional<Image> procedural_texture(std::string_view name, int size) {
  if (name == "checker") return paint(size, checker);
  if (name == "brick") return paint(size, brick);
  if (name == "grass") return paint(size, grass);
  if (name == "wood") return paint(size, wood);
  if (name == "marble") return paint(size, marble);
  if (name == "leaf") return paint(size, leaf);
  return std::nullopt;
}

double mean_darkness(const Image& img) {
  double s = 0;
  for (std::size_t i = 0; i < img.rgba.size(); i += 4)
    s += 0.299 * img.rgba[i] + 0.587 * img.rgba[i + 1] + 0.114 * img.rgba[i + 2];
  return 1.0 - s / (255.0 * double(img.rgba.size() / 4));
}

std::array<Image, 6> hatching_tam(int size) {
  // One ink buffer accumulates strokes; each tone is a snapshot once its target darkness is
  // reached, so darker tones contain every stroke of the lighter ones (tone nesting).
  std::vector<float> ink(std::size_t(size) * std::size_t(size), 0.0f);
  auto darkness = [&] {
    double s = 0;
    for (float v : ink) s += v;
    return s / double(ink.size());
  };
  auto stroke = [&](std::uint32_t k, bool cross) {
    const double x0 = double(hash32(k * 4 + 0) >> 8) / 16777216.0 * size;
    const double y0 = double(hash32(k * 4 + 1) >> 8) / 16777216.0 * size;
    const double len = (0.25 + 0.35 * double(hash32(k * 4 + 2) >> 8) / 16777216.0) * size;
    const double jitter = (double(hash32(k * 4 + 3) >> 8) / 16777216.0 - 0.5) * 0.12;
    const double dx = cross ? -std::sin(jitter) : std::cos(jitter),
                 dy = cross ? std::cos(jitter) : std::sin(jitter);
    for (double s = 0; s < len; s += 0.5) {
      const int x = int(std::floor(x0 + dx * s)), y = int(std::floor(y0 + dy * s));
      const std::size_t i = std::size_t((y % size + size) % size) * std::size_t(size) +
                            std::size_t((x % size + size) % size);
      ink[i] = std::max(ink[i], 0.9f);
    }
  };
  std::array<Image, 6> tam;
  std::uint32_t k = 1;
  for (int t = 0; t < 6; ++t) {
    const double target = 0.1 + 0.14 * t;  // 0.1 .. 0.8
    while (darkness() < target) {
      const bool cross = t >= 3 && k % 2 == 0;
      stroke(k++, cross);
    }
    tam[t] = Image{size, size, std::vector<std::uint8_t>(ink.size() * 4)};
    for (std::size_t i = 0; i < ink.size(); ++i) {
      const auto g = std::uint8_t(std::lround((1.0f - ink[i]) * 255));
      tam[t].rgba[4 * i] = tam[t].rgba[4 * i + 1] = tam[t].rgba[4 * i + 2] = g;
      tam[t].rgba[4 * i + 3] = 255;
    }
  }
  return tam;
}

std::vector<double> lattice_values(int n, std::uint32_t octave) {
  std::vector<double> v(std::size_t(n) * std::size_t(n) * std::size_t(n));
  for (int z = 0; z < n; ++z)
    for (int y = 0; y < n; ++y)
      for (int x = 0; x < n; ++x)
        v[std::size_t(x + n * (y + n * z))] =
            double(hash32(std::uint32_t(x) +
                          hash32(std::uint32_t(y) + hash32(std::uint32_t(z) + hash32(octave)))) >>
                   16) /
            65536.0;
  return v;
}

std::vector<std::uint16_t> noise_lattice_texels() {
  const std::vector<double> lattice = lattice_values(noise_lattice_size, 0);
  std::vector<std::uint16_t> v(lattice.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = std::uint16_t(lattice[i] * 65536.0);
  return v;
}

std::vector<std::uint16_t> fbm_texels() {
  constexpr int n = fbm_texture_size;
  std::vector<double> f(std::size_t(n) * n * n, 0.0);
  double amp = 0.5;
  for (int k = 0, cell = 8; k < 4; ++k, cell /= 2, amp *= 0.5) {
    const int m = n / cell;  // octave k's lattice: m^3 points, `cell` texels apart
    const std::vector<double> lattice = lattice_values(m, std::uint32_t(k + 1));
    std::vector<double> fade(std::size_t(cell), 0.0);
    for (int r = 0; r < cell; ++r) {
      const double t = double(r) / cell;
      fade[std::size_t(r)] = t * t * (3.0 - 2.0 * t);
    }
    auto at = [&](int x, int y, int z) {
      return lattice[std::size_t(x % m + m * (y % m + m * (z % m)))];
    };
    for (int z = 0; z < n; ++z)
      for (int y = 0; y < n; ++y)
        for (int x = 0; x < n; ++x) {
          const int i = x / cell, j = y / cell, l = z / cell;
          const double fx = fade[std::size_t(x % cell)], fy = fade[std::size_t(y % cell)],
                       fz = fade[std::size_t(z % cell)];
          double c[2][2];
          for (int b = 0; b < 2; ++b)
            for (int a = 0; a < 2; ++a)
              c[b][a] = at(i, j + a, l + b) * (1 - fx) + at(i + 1, j + a, l + b) * fx;
          f[std::size_t(x + n * (y + n * z))] +=
              amp * ((c[0][0] * (1 - fy) + c[0][1] * fy) * (1 - fz) +
                     (c[1][0] * (1 - fy) + c[1][1] * fy) * fz);
        }
  }
  std::vector<std::uint16_t> v(f.size());
  for (std::size_t i = 0; i < v.size(); ++i) v[i] = std::uint16_t(std::lround(f[i] * 65535.0));
  return v;
}

}  // namespace strata::render
