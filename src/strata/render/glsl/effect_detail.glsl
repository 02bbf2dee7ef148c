// Detail texturing: a second texture at a finer scale modulates the color around 1.
void effect_detail(int L, LayerCoords c, inout Surface m) {
  vec4 D = u_layer_detail[L];
  vec4 d = textureLod(u_textures, vec3(c.uv * D.x, float(u_layer_tex[L].w)), c.lod + log2(D.x));
  m.diffuse *= mix(1.0, 2.0 * luminance(d.rgb), D.y);
}
