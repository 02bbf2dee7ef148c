// Bump mapping (Fig. 2c, algorithms.md §9.2): the height h(u(x), v(x)) is the texture's
// luminance; its 3D gradient is h_u grad(u) + h_v grad(v) (chain rule, so the uv stretch is
// accounted for), and the normal is tilted against its tangential part.  Strength 1 means a
// height of one voxel of the longest axis.
void effect_bump(int L, LayerCoords c, inout Surface m) {
  if (dot(m.normal, m.normal) == 0.0) return;
  float e = exp2(max(c.lod, 0.0)) / u_tex_size;
  float hu = luminance(layer_texel(c, c.uv + vec2(e, 0)).rgb) -
             luminance(layer_texel(c, c.uv - vec2(e, 0)).rgb);
  float hv = luminance(layer_texel(c, c.uv + vec2(0, e)).rgb) -
             luminance(layer_texel(c, c.uv - vec2(0, e)).rgb);
  float voxel = 1.0 / float(max(u_dims.x, max(u_dims.y, u_dims.z)));
  vec3 gh = (hu * c.gut + hv * c.gvt) / (2.0 * e) * (u_layer_fx[L].x * voxel);
  vec3 n = m.normal;
  m.normal = normalize(n - (gh - dot(gh, n) * n));
}
