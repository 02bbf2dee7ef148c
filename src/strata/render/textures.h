#pragma once
// Built-in textures, procedural and deterministic (the same bytes on every machine), so that
// scenes, tests and the demo need no image files: checker, brick, grass, wood, marble, leaf, and
// a 6-tone hatching tonal art map (Praun et al. 2001, algorithms.md §5).
#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "strata/render/image.h"

namespace strata::render {

/// Names accepted by procedural_texture, in a fixed order.
std::vector<std::string_view> procedural_texture_names();

/// A size x size tileable texture, or nullopt for an unknown name.
std::optional<Image> procedural_texture(std::string_view name, int size);

/// The tonal art map: 6 grey images, tone 1 (lightest) to 6 (darkest), white paper and black
/// strokes.  Tone nesting holds: every stroke of tone t is in tone t + 1 (its ink is a superset).
/// Tones 4-6 add a crossing stroke direction.  Tileable (strokes wrap around).
std::array<Image, 6> hatching_tam(int size);

/// The solid textures' noise (effect_solid.glsl), as 16-bit texels of wrapping cubes filtered
/// trilinearly.  lattice_values: value noise in [0, 1) at the points of a wrapping n^3
/// lattice, `octave` seeding it.
std::vector<double> lattice_values(int n, std::uint32_t octave);

/// noise3's lattice: lattice_values(64, 0) as 16-bit texels (value * 65536).
constexpr int noise_lattice_size = 64;
std::vector<std::uint16_t> noise_lattice_texels();

/// fbm3 baked: texel (x, y, z) of the 128^3 cube holds sum over octaves k = 0..3 of
/// 2^-(k+1) noise_k(2^k p), p = (x, y, z) / 8, where noise_k interpolates
/// lattice_values(16 * 2^k, k + 1) with smoothstep fades (8 texels per cell of the first
/// octave, 1 per cell of the last).  Each octave's lattice wraps every 16 * 2^k of its cells, so
/// the sum wraps every 16 cells of the first, i.e. with the cube.  One trilinear fetch then
/// replaces four octave fetches; between texels the octaves are linear, not smoothstep,
/// interpolated, which only the finest octave shows.
constexpr int fbm_texture_size = 128;
std::vector<std::uint16_t> fbm_texels();

/// Mean darkness (1 - mean luminance / 255) of an image, for checking the tones.
double mean_darkness(const Image& img);

}  // namespace strata::render
