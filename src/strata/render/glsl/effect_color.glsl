// Color mapping (Fig. 2b): the texture replaces the diffuse color fed into Phong.
void effect_color(int L, LayerCoords c, vec4 tex, Uvw q, Sample s, inout Surface m) {
  m.diffuse = tex.rgb;
}
