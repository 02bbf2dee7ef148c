// The texture transfer function ([UBAT] §4): intensity ranges (and w ranges) select a layer of
// the 2D texture array; the layer's effects (one snippet each, compiled in only when a layer of
// the scene uses them) modify the surface fed to the shading snippet.
void texture_layers(Sample s, Uvw q, inout Surface m) {
#ifdef DEBUG_VIEW
  if (!q.valid) return;
  if (u_debug == 1) {  // Fig. 12: <u,v,w> as <r,g,b>
    m.diffuse = q.uvw;
    m.lit = false;
    return;
  }
  if (u_debug == 2) {  // Fig. 4, Fig. 16: checkerboard in uv, 16 x 8 squares
    ivec2 k = ivec2(floor(q.uvw.xy * vec2(16.0, 8.0)));
    m.diffuse = ((k.x + k.y) & 1) == 0 ? vec3(0.95) : vec3(0.2, 0.3, 0.8);
    return;
  }
#else
  if (!q.valid) return;
#endif
  int L = select_layer(s.value, q.uvw.z);
  if (L < 0) return;
#if defined(EFFECT_DISPLACEMENT) && defined(DISPLACED_ONLY)
  // The one layer is the displaced one, and displace() computed these coordinates and fetched
  // this texel for this sample (same layer, uvw and t; it runs wherever select_layer can return
  // the layer): one lookup less per visible sample.  Not decided at run time: llvmpipe would
  // run both sides of the branch.
  LayerCoords c = g_height_coords;
  vec4 tex = g_height_texel;
#else
  LayerCoords c = layer_coords(L, q, s);
  vec4 tex = layer_texel(c, c.uv);
#endif
  int fx = u_layer_tex[L].y;
#ifdef EFFECT_COLOR
  if ((fx & FX_COLOR) != 0) effect_color(L, c, tex, q, s, m);
#endif
#ifdef EFFECT_SOLID
  if (u_layer_solid[L].x > 0.5) effect_solid(L, q, s, m);
#endif
#ifdef EFFECT_DETAIL
  if (u_layer_tex[L].w >= 0) effect_detail(L, c, m);
#endif
#ifdef EFFECT_BUMP
  if ((fx & FX_BUMP) != 0) effect_bump(L, c, m);
#endif
#ifdef EFFECT_TAM
  if ((fx & FX_TAM) != 0) effect_tam(c, m);
#endif
#ifdef EFFECT_ALPHA
  if ((fx & FX_ALPHA) != 0) effect_alpha(L, tex, m);
#endif
#ifdef EFFECT_PAINT
  if (u_layer_paint[L] >= 0) effect_paint(L, q, m);
#endif
}
