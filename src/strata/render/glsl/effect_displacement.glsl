// Displacement mapping (Fig. 2e, [UBAT] §4, algorithms.md §9.3): the texture's luminance moves
// the data along grad(w) by up to u_layer_fx.y (model units) times w, so thin inner layers with
// small w keep their shape.  The data is fetched at x - d (pushing the surface out by d) — one
// extra 2D and two extra 3D fetches; the texture stays attached to uvw(x).
// The first layer with displacement, or -1.
int displacement_layer() {
  int L = -1;
  for (int k = 0; k < u_layer_count; ++k)
    if (L < 0 && (u_layer_tex[k].y & FX_DISPLACEMENT) != 0) L = k;
  return L;
}

// The texture coordinates and height texel of the last displace() call: with a single texture
// layer (DISPLACED_ONLY) they are what texture_layers() would compute and fetch for the same
// sample (the same layer, uvw and t).
LayerCoords g_height_coords;
vec4 g_height_texel = vec4(0);

// L: displacement_layer(), computed once per ray by the caller (raycast.glsl).
void displace(Uvw q, int L, inout Sample s) {
  if (L < 0) return;
  if (!q.valid || q.uvw.z < u_layer_range[L].z || q.uvw.z > u_layer_range[L].w) return;
  LayerCoords c = layer_coords(L, q, s);
  g_height_coords = c;
  g_height_texel = layer_texel(c, c.uv);
  if (dot(q.gw, q.gw) == 0.0) return;
  float h = luminance(g_height_texel.rgb) * 2.0 - 1.0;
  vec3 d = u_layer_fx[L].y * q.uvw.z * h * normalize(q.gw);
  float vd = sample_value(to_tc(s.p - d));
  // Only where the layer is, before or after the shift: other layers keep their data.
  if (in_value_range(L, vd) || in_value_range(L, s.value)) {
    s.value = vd;
    s.tc = to_tc(s.p - d);
  }
}
