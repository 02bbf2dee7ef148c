// Bump mapping (Fig. 2c, algorithms.md §9.2): the height h(u(x), v(x)) is the texture's
// luminance; its 3D gradient is h_u grad(u) + h_v grad(v) (chain rule, so the uv stretch is
// accounted for), and the normal is tilted against its tangential part.  Strength 1 means a
// height of one voxel of the longest axis.
layout(binding = 9) uniform sampler2DArray u_height_gradients;  // renderer.cpp

void effect_bump(int L, LayerCoords c, inout Surface m) {
  if (dot(m.normal, m.normal) == 0.0) return;
  // The texels' central differences of h, times 2 (make_height_gradients): dh/du = g / 2 * size.
  vec2 d = textureLod(u_height_gradients, vec3(c.uv, c.layer), c.lod).rg * (0.5 * u_tex_size);
  float voxel = 1.0 / float(max(u_dims.x, max(u_dims.y, u_dims.z)));
  vec3 gh = (d.x * c.gut + d.y * c.gvt) * (u_layer_fx[L].x * voxel);
  vec3 n = m.normal;
  m.normal = normalize(n - (gh - dot(gh, n) * n));
}
