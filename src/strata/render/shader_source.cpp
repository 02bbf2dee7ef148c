#include "strata/render/shader_source.h"

#include <stdexcept>

namespace strata::render {

std::string_view glsl_snippet(std::string_view name) {
  for (const auto& s : glsl_snippets())
    if (s.name == name) return s.text;
  throw std::runtime_error("no embedded GLSL snippet \"" + std::string(name) + "\"");
}

ShaderSources assemble_raycaster(const ShaderFeatures& f) {
  const std::string version = "#version 450 core\n";
  ShaderSources out;
  out.vertex = version + std::string(glsl_snippet("fullscreen_vs"));
  struct Optional {
    bool on;
    const char* define;
    const char* snippet;
  };
  const Optional effects[] = {
      {f.color, "EFFECT_COLOR", "effect_color"},
      {f.solid, "EFFECT_SOLID", "effect_solid"},
      {f.detail, "EFFECT_DETAIL", "effect_detail"},
      {f.bump, "EFFECT_BUMP", "effect_bump"},
      {f.displacement, "EFFECT_DISPLACEMENT", "effect_displacement"},
      {f.tam, "EFFECT_TAM", "effect_tam"},
      {f.alpha, "EFFECT_ALPHA", "effect_alpha"},
      {f.paint, "EFFECT_PAINT", "effect_paint"},
  };
  std::string frag = version;
  if (f.texturing) frag += "#define TEXTURING 1\n";
  if (f.uvw) frag += "#define HAS_UVW 1\n";
  if (f.debug) frag += "#define DEBUG_VIEW 1\n";
  if (f.picking) frag += "#define PICKING 1\n";
  if (f.illumination) frag += "#define ILLUMINATION 1\n";
  if (f.displaced_only) frag += "#define DISPLACED_ONLY 1\n";
  for (const auto& e : effects)
    if (e.on) frag += std::string("#define ") + e.define + " 1\n";
  const char* kinds[] = {nullptr, "SOLID_BRICK", "SOLID_WOOD", "SOLID_MARBLE"};
  for (unsigned k = 1; k < 4; ++k)
    if (f.solid && (f.solid_kinds >> k & 1u)) frag += std::string("#define ") + kinds[k] + " 1\n";
  for (const char* name : {"common", "sampling", "classification", "texture_coords"})
    frag += std::string(glsl_snippet(name)) + "\n";
  for (const auto& e : effects)
    if (e.on) frag += std::string(glsl_snippet(e.snippet)) + "\n";
  if (f.texturing) frag += std::string(glsl_snippet("texture_layers")) + "\n";
  frag += std::string(glsl_snippet("shading")) + "\n";
  if (f.illumination) frag += std::string(glsl_snippet("illumination")) + "\n";
  frag += std::string(glsl_snippet("raycast")) + "\n";
  out.fragment = std::move(frag);
  return out;
}

ShaderSources assemble_displacement_bake() {
  const std::string version = "#version 450 core\n";
  ShaderSources out;
  out.vertex = version + std::string(glsl_snippet("fullscreen_vs"));
  std::string frag = version + "#define HAS_UVW 1\n#define EFFECT_DISPLACEMENT 1\n";
  for (const char* name :
       {"common", "sampling", "texture_coords", "effect_displacement", "bake_displacement"})
    frag += std::string(glsl_snippet(name)) + "\n";
  out.fragment = std::move(frag);
  return out;
}

}  // namespace strata::render
