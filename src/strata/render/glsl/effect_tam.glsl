// Tonal art maps (Fig. 2g, Praun et al. 2001; algorithms.md §5.3): six hatching tones, light to
// dark, chosen per sample by the Phong intensity with hat weights over the 7 tones (white + 6).
void effect_tam(LayerCoords c, inout Surface m) {
  m.tam = true;
  m.tam_uv = c.uv;
  m.tam_lod = c.lod + log2(u_tam_size / u_tex_size);
}

vec3 tam_color(Surface m, float shade) {
  float x = (1.0 - clamp(shade, 0.0, 1.0)) * 6.0;
  float hatch = clamp(1.0 - x, 0.0, 1.0);
  for (int k = 1; k <= 6; ++k) {
    float w = clamp(1.0 - abs(x - float(k)), 0.0, 1.0);
    if (w > 0.0) hatch += w * textureLod(u_tam, vec3(m.tam_uv, float(k - 1)), m.tam_lod).r;
  }
  return m.diffuse * hatch;
}
