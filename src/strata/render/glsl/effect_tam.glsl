// Tonal art maps (Fig. 2g, Praun et al. 2001; algorithms.md §5.3): six hatching tones, light to
// dark, chosen per sample by the Phong intensity with hat weights over the 7 tones (white + 6).
void effect_tam(LayerCoords c, inout Surface m) {
  m.tam = true;
  m.tam_uv = c.uv;
  m.tam_lod = c.lod + log2(u_tam_size / u_tex_size);
}

vec3 tam_color(Surface m, float shade) {
  // Only two tones have non-zero weight: fetch just those (tone 0 is the white paper).
  float x = (1.0 - clamp(shade, 0.0, 1.0)) * 6.0;
  int k0 = min(int(floor(x)), 5);
  float f = x - float(k0);
  float a = k0 == 0 ? 1.0 : textureLod(u_tam, vec3(m.tam_uv, float(k0 - 1)), m.tam_lod).r;
  float b = textureLod(u_tam, vec3(m.tam_uv, float(k0)), m.tam_lod).r;
  return m.diffuse * mix(a, b, f);
}
