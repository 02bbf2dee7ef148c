// Texture coordinates of a texture layer: the layer chosen by intensity (and w), the transformed
// uv and the mip level.  Used by the effect snippets and by texture_layers.glsl.

float luminance(vec3 c) { return dot(c, vec3(0.299, 0.587, 0.114)); }

bool in_value_range(int L, float value) {
  return value >= u_layer_range[L].x && value <= u_layer_range[L].y;
}

int select_layer(float value, float w) {
  for (int L = 0; L < u_layer_count; ++L)
    if (in_value_range(L, value) && w >= u_layer_range[L].z && w <= u_layer_range[L].w) return L;
  return -1;
}

struct LayerCoords {
  vec2 uv;    // transformed texture coordinate
  float layer;
  float lod;
  vec3 gut, gvt;  // model-space gradients of the transformed u and v
};

// Texture coordinate transform (scale, rotation, offset; w density picks the array layer) and
// the mip level from the explicit uv gradients (algorithms.md §5.3: derivatives across rays are
// unreliable in a ray caster, the seam-aware gradient is not).
LayerCoords layer_coords(int L, Uvw q, Sample s) {
  vec4 X = u_layer_xform[L], X2 = u_layer_xform2[L];
  vec2 suv = q.uvw.xy * X.xy;
  LayerCoords c;
  c.uv = vec2(X.z * suv.x - X.w * suv.y, X.w * suv.x + X.z * suv.y) + X2.xy;
  c.gut = X.z * X.x * q.gu - X.w * X.y * q.gv;
  c.gvt = X.w * X.x * q.gu + X.z * X.y * q.gv;
  if (X2.z < 0.5) c.uv = clamp(c.uv, vec2(0.5 / u_tex_size), vec2(1.0 - 0.5 / u_tex_size));
  int wl = int(X2.w);  // w_textures, at least 1
  c.layer = float(u_layer_tex[L].x + min(int(q.uvw.z * float(wl)), wl - 1));
  float pix = (u_ortho != 0 ? 2.0 * u_ortho_half : 2.0 * s.t * u_tan_half_fov) / u_viewport.y;
  float rate = max(length(c.gut), length(c.gvt)) * pix * u_tex_size;
  c.lod = log2(max(rate, 1e-6));
  return c;
}

vec4 layer_texel(LayerCoords c, vec2 uv) { return textureLod(u_textures, vec3(uv, c.layer), c.lod); }

