#pragma once
// Built-in textures, procedural and deterministic (the same bytes on every machine), so that
// scenes, tests and the demo need no image files: checker, brick, grass, wood, marble, leaf, and
// a 6-tone hatching tonal art map (Praun et al. 2001, algorithms.md §5).
#include <array>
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

/// Mean darkness (1 - mean luminance / 255) of an image, for checking the tones.
double mean_darkness(const Image& img);

}  // namespace strata::render
